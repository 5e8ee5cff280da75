"""`colony-abm batch`: bad input is one line and exit 2 before any run starts."""

from __future__ import annotations

import subprocess
import sys

import pytest

from colony_abm.commands.main import main

GOOD = ('seed = 1\nreplicates = 1\n[set]\n"time.horizon" = 30.0\n"time.steps" = 31\n'
        '"recruit.time" = 10.0\n')


def batch(tmp_path, text: str, *extra: str) -> subprocess.CompletedProcess:
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return subprocess.run([sys.executable, "-m", "colony_abm.commands.main", "batch", str(path), "--out",
                           str(tmp_path / "out"), *extra], capture_output=True, text=True, check=False,
                          timeout=120)


@pytest.mark.parametrize(("text", "extra", "message"), [
    (GOOD + '[factors]\n"arena.radus" = [20.0]\n', (), "arena.radus: unknown key"),
    (GOOD + '[factors]\n"robots.count" = []\n', (), "has no levels, so the grid is empty"),
    (GOOD + '[design]\nkind = "sobol"\ncount = 0\n[factors]\n"arena.radius" = {low = 20.0, high = 40.0}\n',
     (), "design.count: must be >= 1, got 0"),
    (GOOD + '[design]\nkind = "lhs"\ncount = 2.5\n[factors]\n"arena.radius" = {low = 20.0, high = 40.0}\n',
     (), "design.count: must be an integer, got float 2.5"),
    (GOOD + '[factors]\n"mechanism.name" = ["no_such_mechanism"]\n', (), "unknown mechanism"),
    (GOOD, ("--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"),
     "cannot reach the Dask scheduler at tcp://127.0.0.1:9"),
    (GOOD, ("--workers", "0"), "--workers: must be a positive integer"),
    ("replicates = [", (), "not valid TOML"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_runs(tmp_path, capsys, text, extra, message):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    assert main(["batch", str(path), "--out", str(tmp_path / "out"), *extra]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("colony-abm: error:") and message in lines[0]
    assert not (tmp_path / "out").exists()


def test_the_command_itself_says_bad_input_in_one_line_and_exits_2(tmp_path):
    proc = batch(tmp_path, GOOD + '[factors]\n"arena.radus" = [20.0]\n')
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("colony-abm: error: ") and proc.stderr.count("\n") == 1
    assert "arena.radus: unknown key" in proc.stderr and not (tmp_path / "out").exists()


def test_a_good_experiment_runs_quietly_off_a_terminal(tmp_path):
    proc = batch(tmp_path, GOOD + '[factors]\n"robots.count" = [6, 8]\n', "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    # off a terminal no bar is redrawn; a job shorter than a progress line's interval writes no line
    assert "\r" not in proc.stderr
    assert all(" runs (" in line and "ETA" in line for line in proc.stderr.splitlines())
    assert "2 of 2 runs recorded" in proc.stdout
    assert (tmp_path / "out" / "manifest.json").is_file()


def test_on_a_terminal_a_progress_bar_shows_the_rate_and_the_eta(tmp_path):
    import fcntl
    import os
    import pty
    import struct
    import termios

    path = tmp_path / "exp.toml"
    path.write_text(GOOD + '[factors]\n"robots.count" = [6, 8, 10]\n')
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    proc = subprocess.Popen([sys.executable, "-m", "colony_abm.commands.main", "batch", str(path), "--out",
                             str(tmp_path / "out"), "--workers", "1"], stdin=slave, stdout=slave,
                            stderr=slave)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the terminal closed: the command is done
            break
        if not chunk:
            break
        seen += chunk
    assert proc.wait(timeout=120) == 0
    os.close(master)
    text = seen.decode(errors="replace")
    assert "3/3" in text and "run/s" in text and "<00:00" in text  # count, rate, remaining time
