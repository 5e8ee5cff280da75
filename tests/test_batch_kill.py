"""Kill and resume: a batch killed with SIGKILL at any point resumes to the uninterrupted table."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from colony_abm.batch import load_experiment, open_store, run_experiment

pytestmark = pytest.mark.system  # a batch in another process killed at several points, then resumed

EXPERIMENT = """
name = "killable"
seed = 9
replicates = 25
[set]
"time.horizon" = 600.0
"time.steps" = 601
"recruit.time" = 300.0
[factors]
"recruit.count" = [0, 2, 4, 6]
"recruit.choice" = ["random", "foragers_first"]
"""


def recorded(out) -> int:
    """Runs the manifest says are committed (0 before it exists)."""
    path = out / "manifest.json"
    return json.loads(path.read_text())["done"] if path.is_file() else 0


def start(path, out, resume: bool) -> subprocess.Popen:
    command = [sys.executable, "-m", "colony_abm.commands.main", "batch", str(path), "--out", str(out),
               "--workers", "2", "--part-size", "5"] + (["--resume"] if resume else [])
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)  # its own process group: the parent and its workers


def kill_when(proc: subprocess.Popen, ready, timeout: float = 120.0) -> None:
    """SIGKILL the whole process group as soon as ``ready()`` holds."""
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"the batch ended before the kill point: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "kill point never reached"
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 10
    while _group_alive(proc.pid):  # the workers and the forkserver die with the parent
        assert time.monotonic() < deadline, "processes of the killed batch are still running"
        time.sleep(0.05)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_sigkill_at_several_points_then_resume_gives_the_uninterrupted_table(tmp_path):
    path = tmp_path / "killable.toml"
    path.write_text(EXPERIMENT)
    exp = load_experiment(path)
    total = len(exp)
    expected = run_experiment(path, tmp_path / "uninterrupted", executor="serial")
    out = tmp_path / "out"
    points = [lambda: (out / "manifest.json").is_file(),  # the store exists, no part yet
              lambda: recorded(out) >= total // 2,  # mid-way
              lambda: recorded(out) >= total * 8 // 10]  # near the end
    at_kill = []
    for i, ready in enumerate(points):
        kill_when(start(path, out, resume=i > 0), ready)
        done = len(open_store(out).summary())
        at_kill.append(done)
        assert done < total, "killed too late to test anything"
    print("runs recorded at the kills:", at_kill, "of", total)
    assert at_kill[0] <= at_kill[1] <= at_kill[2] and at_kill[1] >= total // 2
    final = start(path, out, resume=True)
    assert final.wait(timeout=300) == 0, final.stderr.read()
    table = open_store(out).summary()
    assert table["key"].is_unique and len(table) == total
    pd.testing.assert_frame_equal(table, expected)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["done"] == total and manifest["failed"] == 0
    assert not list(out.glob("*/*.tmp"))
