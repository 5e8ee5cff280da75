"""Process hygiene: a batch's workers and forkserver die with their parent; a stopped batch keeps its work.

The parent alone is killed (not its process group, as a supervisor or the
OOM killer would): within 5 s no process it started may be left, and
``--resume`` must then give the uninterrupted table.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time

import pandas as pd
import psutil
import pytest
from test_batch_kill import EXPERIMENT, recorded

from colony_abm.batch import load_experiment, open_store, run_experiment
from colony_abm.batch.runner import execute

pytestmark = pytest.mark.system  # real signals to a batch in another process, then resume

ORPHAN_SECONDS = 5.0


def start(path, out, *extra: str) -> subprocess.Popen:
    command = [sys.executable, "-m", "colony_abm.commands.main", "batch", str(path), "--out", str(out),
               "--workers", "2", "--part-size", "5", *extra]
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)


def family(proc: subprocess.Popen) -> list[psutil.Process]:
    """The batch's processes other than the parent: forkserver, workers, resource tracker."""
    return psutil.Process(proc.pid).children(recursive=True)


def wait_until(proc: subprocess.Popen, ready, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"the batch ended before the kill point: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "kill point never reached"
        time.sleep(0.005)


def survivors(children: list[psutil.Process], within: float) -> list[psutil.Process]:
    """The children still running ``within`` seconds after the parent died."""
    _, alive = psutil.wait_procs(children, timeout=within)
    return [p for p in alive if p.status() != psutil.STATUS_ZOMBIE]


def test_sigkill_of_the_parent_alone_leaves_no_process_and_resume_gives_the_uninterrupted_table(tmp_path):
    path = tmp_path / "killable.toml"
    path.write_text(EXPERIMENT)
    total = len(load_experiment(path))
    expected = run_experiment(path, tmp_path / "uninterrupted", executor="serial")
    out = tmp_path / "out"
    points = [lambda: (out / "manifest.json").is_file() and len(family(proc)) >= 3,  # workers up, no part
              lambda: recorded(out) >= total // 2,
              lambda: recorded(out) >= total * 8 // 10]
    for i, ready in enumerate(points):
        proc = start(path, out, *(["--resume"] if i else []))
        wait_until(proc, ready)
        children = family(proc)
        assert len(children) >= 3, [c.cmdline() for c in children]  # forkserver and two workers at least
        proc.send_signal(signal.SIGKILL)  # the parent only
        proc.wait(timeout=30)
        left = survivors(children, ORPHAN_SECONDS)
        print(f"kill {i + 1}: {recorded(out)} of {total} runs recorded, {len(children)} processes of the "
              f"batch besides the parent, {len(left)} alive {ORPHAN_SECONDS:g} s after")
        for p in left:
            p.kill()
        assert not left, f"alive {ORPHAN_SECONDS} s after the parent died: {[p.cmdline()[-1][:60] for p in left]}"
    final = start(path, out, "--resume")
    assert final.wait(timeout=300) == 0, final.stderr.read()
    pd.testing.assert_frame_equal(open_store(out).summary(), expected)


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_or_sigint_stops_with_one_line_and_its_status_and_resume_completes(tmp_path, signum, status):
    path = tmp_path / "killable.toml"
    path.write_text(EXPERIMENT)
    out = tmp_path / "out"
    proc = start(path, out)
    wait_until(proc, lambda: recorded(out) >= 10)
    children = family(proc)
    proc.send_signal(signum)
    assert proc.wait(timeout=30) == status
    err = proc.stderr.read().decode()
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"batch interrupted ({signum.name})" in err and "--resume completes it" in err
    assert not survivors(children, ORPHAN_SECONDS)
    assert recorded(out) >= 10 and not list(out.glob("*/*.tmp"))
    final = start(path, out, "--resume")
    assert final.wait(timeout=300) == 0, final.stderr.read()
    assert len(open_store(out).summary()) == len(load_experiment(path))


def interrupt_after_work(cpu_seconds: float, timeout: float = 120.0) -> None:
    """Send SIGINT to this process once its children have computed ``cpu_seconds`` in all."""
    me, deadline = psutil.Process(), time.monotonic() + timeout
    while time.monotonic() < deadline:
        busy = 0.0
        for child in me.children(recursive=True):
            with contextlib.suppress(psutil.NoSuchProcess):
                busy += child.cpu_times().user
        if busy >= cpu_seconds:
            break
        time.sleep(0.05)
    os.kill(os.getpid(), signal.SIGINT)


def test_an_interrupt_keeps_the_finished_runs_of_the_chunks_in_flight(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(EXPERIMENT.replace("replicates = 25", "replicates = 2000"))  # minutes of work
    exp = load_experiment(path)
    half = len(exp) // 2  # one chunk per worker: without the chunks' partial results nothing is kept
    timer = threading.Thread(target=interrupt_after_work, args=(8.0,), daemon=True)  # start-up and runs
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        execute(exp, tmp_path / "out", executor="pool", workers=2, chunk_size=half, part_size=10_000)
    timer.join()
    kept = open_store(tmp_path / "out").summary()
    assert 0 < len(kept) < len(exp)
    assert kept["key"].is_unique

