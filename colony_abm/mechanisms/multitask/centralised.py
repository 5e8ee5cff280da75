"""The central assignment extended to tasks: one authority sends idle robots to tasks and sites, exactly.

Every ``epoch`` seconds the authority computes, from the multi-task
negative-feedback game (the same tasks' c_k, kappa_k, lambda_k), the robots
each task should have: the equilibrium counts m_k from the robots active now
(:mod:`.equilibrium`; water-filling when robots are scarce), rounded up to
t_k = ceil(m_k - 1e-9). It sends d_k = max(0, t_k - n_k) robots to task k; if
those exceed the idle robots, the least-wanted last robots are dropped one by
one (the task with the smallest m_k - n_k - (d_k - 1); ties: the later task).
Then it solves

    minimise    sum_ik,s  c_ik * |p_i - s| * x_iks       (s over task k's sites)
    subject to  sum_k,s x_iks <= 1                    each robot to at most one site
                sum_s x_iks summed over i  = d_k      each task gets its robots
                sum_i x_iks <= ceil(d_k / F_k)        spread over task k's F_k sites
                x in {0, 1}

exactly, as one linear assignment problem (``scipy.optimize.linear_sum_assignment``):
task k's sites become ceil(d_k / F_k) identical slots each; n - sum d_k
"stay idle" columns cost 0; and F_k ceil(d_k / F_k) - d_k filler rows of task k
take task k's slots at cost 0 and nothing else (+inf). The matrix is square;
every column is taken, so task k's slots hold exactly d_k robots and n - sum d_k
robots stay idle: every assignment is a feasible plan of the same cost and every
plan such an assignment, so an optimal assignment is an optimal plan. A task
with no sites gets nobody. With one task this is ``centralised`` itself (its
target, and its solver through :func:`~colony_abm.mechanisms.assignment.solve_assignment`).

A timeseries' column of targets (:meth:`TasksCentralised.equilibria`) and the
check that an epoch sends nobody (:meth:`TasksCentralised.sends_nobody`) take
the equilibrium's counts from compiled code
(:func:`colony_abm.mechanisms.multitask.compiled.closed_counts`: the operations of
:func:`.equilibrium.solve`, SciPy's Brent iteration included, so the same values bit
for bit), and from :func:`.equilibrium.solve` itself where that would raise.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from colony_abm.errors import ScenarioError
from colony_abm.fields import spec
from colony_abm.mechanisms.assignment import SOLVERS, solve_assignment
from colony_abm.mechanisms.multitask.compiled import closed_counts
from colony_abm.mechanisms.multitask.contract import (
    MultiTaskCentralised,
    TaskAssignment,
    TaskColonyView,
    distinct_names,
)
from colony_abm.mechanisms.multitask.equilibrium import solve
from colony_abm.mechanisms.multitask.negative_feedback import DEFAULT_TASKS, NegativeTask
from colony_abm.mechanisms.negative_feedback import NegativeFeedback

TaskPlan = tuple[np.ndarray, np.ndarray, np.ndarray]  # robot rows (ascending), their tasks, their sites


@dataclass(frozen=True)
class TasksCentralised(MultiTaskCentralised):
    """A central assignment program sends the cheapest idle robots to the tasks' sites, as the game wants."""

    tasks: tuple[NegativeTask, ...] = spec(DEFAULT_TASKS, doc="the tasks, each with name, cost, kappa, lambda")
    epoch: float = spec(5.0, gt=0.0, doc="seconds between decisions")
    time_limit: float = spec(10.0, gt=0.0, doc="seconds, for the MILP (one task only)")
    solver: str = spec("assignment", choices=SOLVERS, doc="assignment (exact, any K) or milp (one task)")

    name: ClassVar[str] = "tasks_centralised"

    def __post_init__(self) -> None:
        distinct_names([t.name for t in self.tasks], "mechanism.params.tasks")
        if self.solver == "milp" and len(self.tasks) > 1:
            raise ScenarioError(f"mechanism.params.solver: milp solves the one-task program only; "
                                f"{len(self.tasks)} tasks need 'assignment' (exact too)")

    @property
    def games(self) -> tuple[NegativeFeedback, ...]:
        return tuple(t.game for t in self.tasks)

    def targets(self, theta: np.ndarray, n_active: np.ndarray, n_present: int) -> np.ndarray:
        """t_k = ceil(m_k - 1e-9): the robots each task should have (m from the game at the counts now)."""
        return _rounded_up(self._counts(theta, n_active, n_present))

    def demands(self, theta: np.ndarray, n_active: np.ndarray, n_present: int, idle: int) -> np.ndarray:
        """d_k, the robots to send to each task, at most ``idle`` in all (see the module docstring)."""
        active = np.asarray(n_active, dtype=np.float64)
        counts = self._counts(theta, active, n_present)
        want = counts - active
        d = np.maximum(0, _rounded_up(counts) - active).astype(np.int64)
        while d.sum() > idle:
            slack = np.where(d > 0, want - (d - 1), np.inf)
            d[int(np.flatnonzero(slack == slack.min())[-1])] -= 1
        return d

    def equilibrium(self, theta: np.ndarray, n_present: int) -> np.ndarray:
        """The targets from nobody active, as floats (for one task: ``centralised``'s target)."""
        return self.targets(theta, np.zeros(self.task_count), n_present).astype(np.float64)

    @property
    def _params(self) -> np.ndarray:
        """(c_k, kappa_k, lambda_k) of every task, flattened, for the compiled counts."""
        return np.array([v for t in self.tasks for v in (t.cost, t.kappa, t.lam)], dtype=np.float64)

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a timeseries (T, K), value for value (compiled)."""
        theta = np.asarray(theta, dtype=np.float64).reshape(-1, self.task_count)
        present = np.array([float(int(n)) for n in np.asarray(n_present).tolist()])
        out = _targets_column(self._params, theta, present)
        for t in np.flatnonzero(np.isnan(out[:, 0])).tolist():  # where solve would raise: let it
            out[t] = self.equilibrium(theta[t], int(present[t]))
        return out

    def sends_nobody(self, theta: np.ndarray, n_active: np.ndarray, n_present: int, idle: int) -> bool:
        """Whether :meth:`assign` surely sends no one now: no idle robot, or every task at its target."""
        if idle == 0:
            return True  # the demands are cut to the idle robots
        active = np.asarray(n_active, dtype=np.float64)
        return bool(np.all(_rounded_up(self._counts(theta, active, n_present)) - active <= 0.0))

    def _counts(self, theta: np.ndarray, n_active: np.ndarray, n_present: int) -> np.ndarray:
        """The equilibrium's counts m_k at the counts now: ``solve``'s, compiled (``solve`` itself where it raises)."""
        counts = np.empty(self.task_count)
        if not closed_counts(self._params, np.asarray(n_active, dtype=np.float64),
                             np.asarray(theta, dtype=np.float64), float(n_present), counts):
            counts = solve(self.games, n_active, theta, n_present).counts
        return counts

    def assign(self, view: TaskColonyView) -> TaskAssignment:
        """Solve the program of the module docstring for this epoch."""
        d = self.demands(view.theta, view.n_active, view.n_present, int(view.idle.size))
        d = np.where([s.size > 0 for s in view.sites], d, 0)
        if d.sum() == 0:
            empty = np.zeros(0, dtype=np.int64)
            return TaskAssignment(empty, empty, np.zeros(0, dtype=np.complex128))
        start = time.perf_counter()
        if self.task_count == 1:
            rows, sites = solve_assignment(view.positions, view.sites[0], view.cost[:, 0], int(d[0]),
                                           self.time_limit, self.solver)
            tasks = np.zeros(rows.size, dtype=np.int64)
        else:
            rows, tasks, sites = solve_task_assignment(view.positions, view.sites, view.cost, d)
        seconds = time.perf_counter() - start
        targets = np.array([view.sites[k][s] for k, s in zip(tasks.tolist(), sites.tolist(), strict=True)],
                           dtype=np.complex128)
        return TaskAssignment(view.idle[rows], tasks, targets, seconds)


def _rounded_up(counts: np.ndarray) -> np.ndarray:
    return np.array([math.ceil(m - 1e-9) for m in counts.tolist()], dtype=np.int64)


def solve_task_assignment(robots: np.ndarray, sites: tuple[np.ndarray, ...], cost: np.ndarray,
                          demand: np.ndarray) -> TaskPlan:
    """The multi-task program, exactly: (robot rows ascending, the task of each, the site of each within its task).

    ``robots`` (n,) complex, ``sites[k]`` task k's sites, ``cost`` (n, K) each
    robot's cost of each task, ``demand`` (K,) the robots each task gets
    (a task with no sites, or more than n in all, is the caller's to avoid).
    """
    n = robots.size
    d = [int(v) if sites[k].size else 0 for k, v in enumerate(demand)]
    if sum(d) > n:
        raise ValueError(f"{sum(d)} robots wanted from {n} idle")
    if sum(d) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy(), empty.copy()
    caps = [math.ceil(dk / sites[k].size) if dk else 0 for k, dk in enumerate(d)]
    blocks, owner, site_of = [], [], []
    for k, (dk, cap) in enumerate(zip(d, caps, strict=True)):
        if dk == 0:
            continue
        weights = cost[:, k][:, None] * np.abs(robots[:, None] - sites[k][None, :])
        blocks.append(np.repeat(weights, cap, axis=1))  # slot s of this block belongs to site s // cap
        owner += [k] * (sites[k].size * cap)
        site_of += [s // cap for s in range(sites[k].size * cap)]
    slots, idle = len(owner), n - sum(d)
    fillers = [k for k, (dk, cap) in enumerate(zip(d, caps, strict=True)) for _ in range(sites[k].size * cap - dk)]
    matrix = np.zeros((n + len(fillers), slots + idle))
    matrix[:n, :slots] = np.hstack(blocks)
    owners = np.array(owner)
    for r, k in enumerate(fillers):
        matrix[n + r, :] = np.inf
        matrix[n + r, :slots][owners == k] = 0.0
    from scipy.optimize import linear_sum_assignment  # at first use: not on every run's import path

    rows, cols = linear_sum_assignment(matrix)
    sent = (rows < n) & (cols < slots)
    chosen = cols[sent]
    return (rows[sent].astype(np.int64), owners[chosen].astype(np.int64),
            np.array(site_of, dtype=np.int64)[chosen])


@njit(cache=True)
def _targets_column(params: np.ndarray, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
    """ceil(m_k - 1e-9) from nobody active, row by row; NaN in the rows where ``equilibrium.solve`` would raise."""
    k_count = theta.shape[1]
    out = np.empty(theta.shape)
    zero, counts = np.zeros(k_count), np.empty(k_count)
    for t in range(theta.shape[0]):
        closed = closed_counts(params, zero, theta[t], n_present[t], counts)
        for k in range(k_count):
            out[t, k] = float(math.ceil(counts[k] - 1e-9)) if closed else math.nan
    return out
