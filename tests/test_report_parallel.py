"""A report's analyses shared between two processes: the same results, in order, as one process gives."""

from __future__ import annotations

import os
import time

import pytest
from synthetic import result_set

from colony_abm.report import parallel
from colony_abm.report.build import build_report, sections
from colony_abm.report.recipe import Recipe
from colony_abm.report.render import render_all
from colony_abm.runtime import sidecar

pytestmark = pytest.mark.skipif(not sidecar.spare_core(), reason="needs os.fork and a second CPU")


def _square(x: int) -> int:
    return x * x


def _pid_after(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def _fails_on_three(x: int) -> int:
    if x == 3:
        raise ValueError(f"task {x} failed")
    return x


def test_every_result_comes_back_in_the_tasks_order():
    assert parallel.share(list(range(9)), _square) == [x * x for x in range(9)]
    assert parallel.share([], _square) == [] and parallel.share([4], _square) == [16]


def test_both_processes_take_tasks():
    pids = parallel.share([0.2] * 4, _pid_after)
    assert os.getpid() in pids and len(set(pids)) == 2


def test_a_task_that_raises_raises_here_wherever_it_was_taken():
    for _ in range(3):  # whichever process takes task 3, its error is raised here
        with pytest.raises(ValueError, match="task 3 failed"):
            parallel.share([1, 2, 3, 4, 5], _fails_on_three)


def test_a_report_built_on_two_processes_is_the_one_built_in_turn(tmp_path):
    data = result_set(runs=8, with_timeseries=True)
    recipe = Recipe(title="same", analyses=("phase", "failure"))
    render_all(recipe.title, sections(data, recipe), tmp_path / "in_turn")
    build_report(data, tmp_path / "shared", recipe)
    names = sorted(p.name for p in (tmp_path / "in_turn").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "shared").iterdir()) and len(names) > 3
    for name in names:
        assert (tmp_path / "in_turn" / name).read_bytes() == (tmp_path / "shared" / name).read_bytes(), name
