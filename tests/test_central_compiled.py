"""The multi-task authority's epoch compiled: SciPy's assignment, NumPy's |z|, the program, the kernel's plan."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import linear_sum_assignment

from colony_abm.core.clock import advance
from colony_abm.core.model import ColonyModel
from colony_abm.mechanisms import cabs, lsap
from colony_abm.mechanisms.multitask import compiled_central
from colony_abm.mechanisms.multitask.centralised import TasksCentralised, solve_task_assignment
from colony_abm.mechanisms.multitask.equilibrium import solve
from colony_abm.runs.simulation import collect

CENTRAL = {"mechanism.name": "tasks_centralised"}


def scipy_columns(matrix: np.ndarray) -> np.ndarray | None:
    """SciPy's column for each row, None where it raises."""
    try:
        return linear_sum_assignment(matrix)[1]
    except ValueError:
        return None


def compiled_columns(matrix: np.ndarray) -> np.ndarray | None:
    columns = np.empty(matrix.shape[0], dtype=np.int64)
    return columns if lsap.assign(matrix, columns) else None


def random_matrix(rng: np.random.Generator, kind: int) -> np.ndarray:
    rows = int(rng.integers(1, 9))
    shape = (rows, int(rng.integers(rows, 12)))
    if kind == 0:  # distinct costs
        return rng.uniform(0.0, 10.0, shape)
    if kind == 1:  # many ties
        return rng.integers(0, 3, shape).astype(np.float64)
    if kind == 2:  # ties in the last bits, no zero entry: 2^52 + small integers
        return 2.0**52 + rng.integers(0, 4, shape).astype(np.float64)
    matrix = rng.integers(0, 3, shape).astype(np.float64)  # forbidden entries: often infeasible
    matrix[rng.random(shape) < 0.6] = math.inf
    return matrix


def test_the_compiled_assignment_is_scipys_column_for_column_ties_and_infeasible_matrices_included():
    rng = np.random.default_rng(1)
    infeasible = 0
    for trial in range(4000):
        matrix = random_matrix(rng, trial % 4)
        ours, theirs = compiled_columns(matrix), scipy_columns(matrix)
        assert (ours is None) == (theirs is None), matrix
        if theirs is None:
            infeasible += 1
        else:
            assert np.array_equal(ours, theirs), matrix
    assert infeasible > 100  # the infeasible case was met


def test_the_compiled_assignment_of_a_constant_matrix_is_the_identity_and_a_nan_is_refused():
    columns = compiled_columns(np.ones((4, 6)))
    assert columns is not None and columns.tolist() == [0, 1, 2, 3]  # SciPy's too (its issue 11602)
    assert compiled_columns(np.array([[1.0, math.nan]])) is None
    assert compiled_columns(np.array([[1.0, -math.inf]])) is None
    assert compiled_columns(np.zeros((0, 3))) is not None


def test_numpy_s_complex_absolute_has_a_compiled_form_here_value_for_value():
    form = cabs.numpy_form()
    assert form in (cabs.FUSED, cabs.UNFUSED)
    rng = np.random.default_rng(2)
    for z in (rng.uniform(-30, 30, 5000) + 1j * rng.uniform(-30, 30, 5000),
              (rng.integers(-5, 6, 5000) + 1j * rng.integers(-5, 6, 5000)).astype(np.complex128)):
        assert [cabs.absolute(v, form) for v in z.tolist()] == np.abs(z).tolist()
    # and it is not the C library's hypot (Python's abs), which differs in the last bit now and then
    z = rng.uniform(-30, 30, 2000) + 1j * rng.uniform(-30, 30, 2000)
    assert np.abs(z).tolist() != [abs(v) for v in z.tolist()]


def random_instance(rng: np.random.Generator, trial: int):
    """Robots, sites per task, costs and demands; a third on a small integer grid (robots on sites, ties)."""
    n, k_count = int(rng.integers(1, 13)), int(rng.integers(1, 4))
    if trial % 3 == 0:
        robots = (rng.integers(-2, 3, n) + 1j * rng.integers(-2, 3, n)).astype(np.complex128)
        sites = tuple((rng.integers(-2, 3, m) + 1j * rng.integers(-2, 3, m)).astype(np.complex128)
                      for m in rng.integers(0, 5, k_count))
    else:
        robots = rng.uniform(-30, 30, n) + 1j * rng.uniform(-30, 30, n)
        sites = tuple(rng.uniform(-30, 30, m) + 1j * rng.uniform(-30, 30, m) for m in rng.integers(0, 8, k_count))
    cost = np.tile(rng.choice([0.5, 1.0, 1.3], k_count), (n, 1)) if trial % 2 else rng.uniform(0.1, 2, (n, k_count))
    demand = rng.integers(0, n + 1, k_count)
    while demand.sum() > n:
        demand[rng.integers(k_count)] -= 1
        demand = np.maximum(demand, 0)
    return robots, sites, cost, demand


def compiled_plan(robots, sites, cost, demand):
    d = np.array([v if sites[k].size else 0 for k, v in enumerate(demand)], dtype=np.int64)
    starts = np.cumsum([0] + [s.size for s in sites]).astype(np.int64)
    out = [np.empty(robots.size, dtype=np.int64) for _ in range(3)]
    sent = compiled_central.plan(robots, np.concatenate(sites), starts, np.asarray(cost, dtype=np.float64), d,
                                 cabs.numpy_form(), *out)
    return tuple(o[:sent] for o in out)


def test_the_compiled_program_sends_the_robots_solve_task_assignment_sends():
    rng = np.random.default_rng(5)
    nobody = 0
    for trial in range(3000):
        robots, sites, cost, demand = random_instance(rng, trial)
        theirs = solve_task_assignment(robots, sites, cost, demand)
        ours = compiled_plan(robots, sites, cost, demand)
        assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True)), (robots, sites, demand)
        nobody += ours[0].size == 0
    assert nobody > 100  # empty epochs (no demand, or tasks without sites) send nobody in both


def test_the_compiled_demands_are_the_mechanism_s_cut_to_the_idle_robots():
    mech = TasksCentralised()
    rng = np.random.default_rng(7)
    cut = 0
    for _ in range(2000):
        active = rng.integers(0, 6, 2).astype(np.float64)
        idle = int(rng.integers(0, 8))
        theta = rng.uniform(-0.2, 1.2, 2)
        present = int(active.sum()) + idle
        counts = solve(mech.games, active, theta, present).counts
        d = np.empty(2, dtype=np.int64)
        compiled_central.demands(counts, active, idle, d)
        assert d.tolist() == mech.demands(theta, active, present, idle).tolist()
        cut += int(np.maximum(0, np.ceil(counts - 1e-9) - active).sum()) > idle
    assert cut > 100  # the least-wanted robots were dropped


def _kernel_calls(model: ColonyModel, monkeypatch) -> list[int]:
    """Run ``model``; the kernel's return reasons."""
    reasons: list[int] = []
    real = advance.run

    def counted(*args):
        s, why = real(*args)
        reasons.append(why)
        return s, why

    monkeypatch.setattr(advance, "run", counted)
    model.run()
    monkeypatch.setattr(advance, "run", real)
    return reasons


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_kernel_plans_the_authority_s_epochs_as_python_does_without_returning(seed, monkeypatch):
    kernel = ColonyModel("paper_two_tasks", seed=seed, **CENTRAL)
    planned = _kernel_calls(kernel, monkeypatch)
    monkeypatch.setattr(cabs, "numpy_form", lambda: -1)  # no compiled |z|: Python plans every epoch that sends
    python = ColonyModel("paper_two_tasks", seed=seed, **CENTRAL)
    asked = _kernel_calls(python, monkeypatch)
    fast, slow = collect(kernel), collect(python)
    pd.testing.assert_frame_equal(fast.timeseries, slow.timeseries, check_exact=True)
    pd.testing.assert_frame_equal(fast.events, slow.events, check_exact=True)
    assert (slow.events["kind"] == "survey_start").sum() > 0
    # every epoch in order: 0 s where nobody was sent, a time where a program was solved (NaN: in the kernel;
    # Python plans the epochs at a step it decides anyway, a surveyor's stop say)
    assert [x == 0.0 for x in kernel.solve_seconds] == [x == 0.0 for x in python.solve_seconds]
    in_kernel = [x for x in kernel.solve_seconds if math.isnan(x)]
    assert all(x > 0.0 for x in python.solve_seconds if x != 0.0)
    assert len(in_kernel) > 0.8 * sum(x != 0.0 for x in kernel.solve_seconds) > 20
    assert kernel.next_epoch == python.next_epoch
    assert planned.count(advance.DECIDE) + len(in_kernel) == asked.count(advance.DECIDE)
