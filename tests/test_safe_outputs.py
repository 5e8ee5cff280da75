"""Outputs written safely: staged and renamed into place, never through a symlink, never half-written.

The disk-full tests mount a small tmpfs (root only; skipped elsewhere) and
fill it for real; a second test simulates ENOSPC where mounting is not
allowed.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import uuid

import pandas as pd
import pytest
from contract import refused

from colony_abm.batch import open_store, run_experiment
from colony_abm.commands.main import main
from colony_abm.runtime import safe_io

QUICK = ["--set", "time.horizon=60.0", "--set", "time.steps=61"]
EXPERIMENT = ('name = "full"\nseed = 3\nreplicates = 10\n[set]\n"time.horizon" = 120.0\n"time.steps" = 121\n'
              '[factors]\n"recruit.count" = [0, 3]\n[output]\ntimeseries = "all"\n')


@pytest.fixture
def tmpfs(tmp_path):
    """A mount of ``size`` bytes (call it), unmounted afterwards."""
    mounted = []

    def mount(size: int):
        where = tmp_path / f"disk-{uuid.uuid4().hex[:6]}"
        where.mkdir()
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                              capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], check=False)


def resize(where, size: int) -> None:
    subprocess.run(["mount", "-o", f"remount,size={size}", str(where)], check=True)


def errors(err: str) -> str:
    """stderr without the mechanism's notes (``note: ...``), which a run prints first."""
    return "".join(line for line in err.splitlines(keepends=True) if not line.startswith("note: "))


def leftovers(folder) -> list[str]:
    return [str(p) for p in folder.rglob("*") if safe_io.TMP_MARK in p.name or p.name.endswith(".tmp")]


def test_run_onto_an_earlier_run_is_refused_and_force_replaces_it_whole(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper", *QUICK, "--out", str(out)]) == 0
    (out / "stale_figure.png").write_bytes(b"from an earlier run")
    capsys.readouterr()
    refused(["run", "paper", *QUICK, "--out", str(out)], capsys, tmp_path)
    assert main(["run", "paper", *QUICK, "--out", str(out), "--no-figures", "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["events.parquet", "run.json", "timeseries.parquet"]
    assert not leftovers(tmp_path)


@pytest.mark.system  # a real full disk (a tmpfs)
def test_a_full_disk_during_run_leaves_nothing_and_a_rerun_with_room_is_identical(tmpfs, tmp_path, capsys):
    disk = tmpfs(300_000)  # the run's tables fit, its figures do not
    out = disk / "run"
    assert main(["run", "paper", "--out", str(out)]) == 2
    err = errors(capsys.readouterr().err)
    assert err.count("\n") == 1 and "no space left on the device" in err and "Traceback" not in err
    assert list(disk.iterdir()) == []  # no truncated table, no temporary folder
    resize(disk, 4_000_000)
    assert main(["run", "paper", "--out", str(out)]) == 0
    assert main(["run", "paper", "--out", str(tmp_path / "roomy")]) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(out / "timeseries.parquet"),
                                  pd.read_parquet(tmp_path / "roomy" / "timeseries.parquet"))


def test_a_simulated_enospc_during_run_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    from colony_abm.runs import figures

    def full(fig, path):
        path.write_bytes(b"half a png")
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(figures, "save", full)
    assert main(["run", "paper", *QUICK, "--out", str(tmp_path / "run")]) == 2
    err = errors(capsys.readouterr().err)
    assert err.count("\n") == 1 and "no space left on the device" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.system  # a real full disk (a tmpfs)
def test_a_full_disk_during_batch_is_exit_3_and_resume_with_room_is_identical(tmpfs, tmp_path, capsys):
    path = tmp_path / "full.toml"
    path.write_text(EXPERIMENT)
    expected = run_experiment(path, tmp_path / "roomy", executor="serial")
    disk = tmpfs(150_000)  # a few parts fit
    out = disk / "store"
    status = main(["batch", str(path), "--out", str(out), "--workers", "1", "--part-size", "2"])
    err = capsys.readouterr().err
    assert status == 3 and err.count("\n") == 1 and "no space left on the device" in err, err
    assert "--resume completes it" in err
    assert not leftovers(out)
    for part in out.glob("*/part-*.parquet"):
        pd.read_parquet(part)  # whole, or not there
    done = len(open_store(out).summary())
    print(f"disk full after {done} of {len(expected)} runs: {err.strip()}")
    assert 0 < done < len(expected)
    resize(disk, 64_000_000)
    assert main(["batch", str(path), "--out", str(out), "--workers", "1", "--resume"]) == 0
    pd.testing.assert_frame_equal(open_store(out).summary(), expected)
    pd.testing.assert_frame_equal(open_store(out).timeseries(), open_store(tmp_path / "roomy").timeseries())


def test_a_planted_manifest_tmp_symlink_is_not_written_through(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(EXPERIMENT.replace("replicates = 10", "replicates = 1"))
    out = tmp_path / "store"
    run_experiment(path, out, executor="serial")
    target = tmp_path / "victim.txt"
    target.write_text("keep me")
    (out / "manifest.json.tmp").symlink_to(target)
    (out / "summary" / "part-000099.parquet.tmp").write_bytes(b"stale")
    assert main(["batch", str(path), "--out", str(out), "--workers", "1", "--resume"]) == 0
    assert target.read_text() == "keep me"
    assert not leftovers(out) and json.loads((out / "manifest.json").read_text())["done"] == 2


def test_report_replaces_its_folder_and_never_writes_through_a_symlink(tmp_path, capsys):
    path = tmp_path / "exp.toml"
    path.write_text(EXPERIMENT.replace("replicates = 10", "replicates = 2"))
    out = tmp_path / "store"
    run_experiment(path, out, executor="serial")
    (out / "report").mkdir()
    target = tmp_path / "victim.html"
    target.write_text("keep me")
    (out / "report" / "report.html").symlink_to(target)
    assert main(["report", str(out)]) == 0
    assert target.read_text() == "keep me"
    assert not (out / "report" / "report.html").is_symlink() and (out / "report" / "report.md").is_file()
    capsys.readouterr()
    (tmp_path / "linked").symlink_to(out / "report", target_is_directory=True)
    refused(["report", str(out), "--out", str(tmp_path / "linked")], capsys, tmp_path)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    refused(["report", str(out), "--out", str(tmp_path / "other")], capsys, tmp_path)


def test_stale_temporaries_of_a_killed_process_are_cleaned_on_the_next_start(tmp_path):
    out = tmp_path / "run"
    dead = 2**22 + 12345  # above the default pid_max: no such process
    stale = tmp_path / f".run{safe_io.TMP_MARK}{dead}"
    stale.mkdir()
    (stale / "timeseries.parquet").write_bytes(b"half")
    assert main(["run", "paper", *QUICK, "--out", str(out), "--no-figures"]) == 0
    assert not stale.exists() and (out / "run.json").is_file()
    assert not leftovers(tmp_path)


def test_game_and_animate_write_their_file_whole(tmp_path, monkeypatch):
    from colony_abm.viz import animation

    def broken(scenario, out, **kwargs):
        out.write_bytes(b"GIF89a half")
        raise OSError(errno.ENOSPC, "No space left on device", str(out))

    monkeypatch.setattr(animation, "render", broken)
    assert main(["animate", "paper", *QUICK, "--out", str(tmp_path / "a.gif"), "--frames", "3"]) == 2
    assert list(tmp_path.iterdir()) == []
    assert main(["game", "negative_feedback", "--out", str(tmp_path / "game")]) == 0
    assert [p.name for p in (tmp_path / "game").iterdir()] == ["marginal_utility.png"]
    assert os.path.getsize(tmp_path / "game" / "marginal_utility.png") > 1000
