"""A forked helper process beside a command (colony_abm.runtime.sidecar)."""

from __future__ import annotations

import os

import pytest

from colony_abm.errors import ScenarioError
from colony_abm.runtime import sidecar

_WARMED: list[int] = []


def _warm() -> None:
    _WARMED.append(os.getpid())


def _where(label: str) -> tuple[str, int, list[int]]:
    return label, os.getpid(), list(_WARMED)


def _refuse(message: str) -> None:
    raise ScenarioError(message)


def _square(x: int) -> int:
    return x * x


def test_jobs_run_in_a_child_in_order_after_its_warm_up() -> None:
    with sidecar.Sidecar(warm=_warm, fork=True) as side:
        for label in ("a", "b", "c"):
            side.submit(_where, label)
        results = side.results()
    assert [label for label, _, _ in results] == ["a", "b", "c"]
    pids = {pid for _, pid, _ in results}
    assert pids != {os.getpid()} and len(pids) == 1
    assert all(warmed == [pid] for _, pid, warmed in results)  # warmed once, in the child
    assert _WARMED == []  # not in this process


def test_without_a_spare_core_the_jobs_run_here_with_the_same_results() -> None:
    with sidecar.Sidecar(warm=_warm, fork=False) as side:
        assert not side.forked
        side.submit(_square, 3)
        side.submit(_square, 4)
        assert side.results() == [9, 16]
        side.submit(_square, 5)
        assert side.results() == [25]
    with sidecar.Sidecar(fork=True) as side:
        side.submit(_square, 3)
        side.submit(_square, 4)
        assert side.results() == [9, 16]
        side.submit(_square, 5)
        assert side.results() == [25]


@pytest.mark.parametrize("fork", [True, False])
def test_a_jobs_exception_is_raised_by_results_as_itself(fork: bool) -> None:
    with sidecar.Sidecar(fork=fork) as side:
        side.submit(_square, 2)
        side.submit(_refuse, "--phase: 'x' is not a parameter")
        with pytest.raises(ScenarioError, match="is not a parameter"):
            side.results()


def test_closing_with_jobs_running_ends_the_child() -> None:
    side = sidecar.Sidecar(fork=True)
    side.submit(os.system, "sleep 30")
    process = side._process
    side.close()
    assert not process.is_alive()
    assert process.exitcode != 0  # terminated, not finished


def test_the_child_ignores_ctrl_c() -> None:
    import signal

    with sidecar.Sidecar(fork=True) as side:
        side.submit(_square, 6)
        assert side.results() == [36]  # the child is serving: its handler is set
        os.kill(side._process.pid, signal.SIGINT)
        side.submit(_square, 7)
        assert side.results() == [49]


def _spare_core_in_a_daemon(_: int) -> bool:
    return sidecar.spare_core()


def test_a_pools_worker_runs_its_jobs_itself() -> None:
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.map(_spare_core_in_a_daemon, [0]) == [False]
