"""Ctrl-C and SIGTERM in every command: one line, the signal's exit status (130 / 143), no traceback."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import psutil
import pytest

from colony_abm.commands.main import main
from colony_abm.runtime.interrupts import Interrupted

QUICK = ["--set", "time.horizon=30.0", "--set", "time.steps=31"]


def stop(*args, **kwargs):
    raise KeyboardInterrupt


def term(*args, **kwargs):
    raise Interrupted(signal.SIGTERM)


COMMANDS = {
    "run": (["run", "paper", *QUICK, "--out", "OUT"], "colony_abm.runs.simulation.run"),
    "game": (["game", "negative_feedback", "--out", "OUT"], "colony_abm.theory.game.analyse"),
    "animate": (["animate", "paper", *QUICK, "--out", "OUT.gif", "--frames", "3"],
                "colony_abm.viz.animation.render"),
    "compare": (["compare", "--experiment", "EXP", "--replicates", "1", "--out", "OUT", "--workers", "1"],
                "colony_abm.batch.runner.execute"),
    "report": (["report", "OUT"], "colony_abm.report.load_results"),
    "presets": (["presets"], "colony_abm.config.loading.presets"),
    "viz": (["viz", "paper", "--port", "18767"], "colony_abm.viz.serving.serve"),
}


@pytest.mark.parametrize("raiser, status, name", [(stop, 130, "SIGINT"), (term, 143, "SIGTERM")])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_stop_in_any_command_is_one_line_and_its_status(command, raiser, status, name, tmp_path, capsys,
                                                          monkeypatch):
    argv, target = COMMANDS[command]
    (tmp_path / "exp.toml").write_text('replicates = 1\n[set]\n"time.steps" = 31\n"time.horizon" = 30.0\n')
    (tmp_path / "OUT").mkdir()
    if command != "report":
        (tmp_path / "OUT").rmdir()
    monkeypatch.setattr(target, raiser)
    argv = [a.replace("OUT", str(tmp_path / "OUT")).replace("EXP", str(tmp_path / "exp.toml")) for a in argv]
    assert main(argv) == status
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if not line.startswith("note: ")]
    assert lines == [f"colony-abm: interrupted ({name})"], captured.err
    assert "Traceback" not in captured.out + captured.err


@pytest.mark.system  # a real compare in its own process
def test_ctrl_c_in_a_real_compare_is_one_line_and_leaves_no_process(tmp_path):
    (tmp_path / "exp.toml").write_text('replicates = 400\n[set]\n"time.steps" = 601\n"time.horizon" = 600.0\n'
                                       '[factors]\n"recruit.count" = [0, 2, 4, 6]\n')
    proc = subprocess.Popen([sys.executable, "-m", "colony_abm.commands.main", "compare", "--experiment",
                             str(tmp_path / "exp.toml"), "--replicates", "400", "--workers", "2",
                             "--out", str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "out" / "summary").is_dir() or len(psutil.Process(proc.pid).children(True)) < 3:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    time.sleep(1.0)
    children = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 130
    err = proc.stderr.read().decode()
    assert err == "colony-abm: interrupted (SIGINT)\n", err
    _, alive = psutil.wait_procs(children, timeout=5)
    assert not alive


def test_a_signal_inside_a_deferred_block_is_raised_at_its_end():
    import os

    from colony_abm.runtime.interrupts import deferred, trapped

    reached = False
    with trapped(), pytest.raises(Interrupted) as info, deferred():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)  # the handler runs here and waits
        reached = True
    assert reached and info.value.signum == signal.SIGTERM


class _StoppedInAFinaliser:
    def __del__(self):
        raise Interrupted(signal.SIGINT)  # as a signal landing in a finaliser would


def test_a_stop_dropped_by_a_finaliser_is_kept_for_the_next_deferred_block(capsys):
    from colony_abm.runtime.interrupts import deferred, trapped

    with trapped(), pytest.raises(Interrupted), deferred():
        _StoppedInAFinaliser()  # collected at once: Python would print "Exception ignored" and drop it
    assert "Exception ignored" not in capsys.readouterr().err
