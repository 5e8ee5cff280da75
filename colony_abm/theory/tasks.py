"""The multi-task negative-feedback game as theory: dominance per task, the equilibrium, a brute-force check.

For K tasks (:class:`~colony_abm.mechanisms.multitask.negative_feedback.TasksNegativeFeedback`),
N robots and urgencies theta:

- :func:`task_bounds`: per task, the Lemma 1 bounds against idling (for an
  unbounded swarm and for N robots: the task's own single-task bounds, n up to
  N - 1 others), and the bounds in the equilibrium, against every action at the
  other tasks' urgencies. The equilibrium's counts range over 0..N (the
  deciding robots included), so task k is *dominated* (never played) at and
  below theta_k = c_k - kappa_k - lambda_k / e + max(0, max_j pi_j(N, theta_j))
  and *dominant* (every idle robot takes it) at and above
  theta_k = c_k - kappa_k - lambda_k e^-(N + 1) + max(0, max_j pi_j(0, theta_j)),
  j over the other tasks: its best case (nobody on it) is no better than
  idling or another task's worst (all N on it), or its worst case no worse
  than every other action's best. For one task: Lemma 1's lower bound, and
  Lemma 1's upper bound for N + 1 robots, the theta from which the
  single-task rule sends every idle robot (p = 1 at n = 0).
- :func:`analyse_tasks`: the bounds and the equilibrium (support,
  probabilities, expected counts, level, and whether closed form or numerical).
- :func:`brute_force`: the equilibrium searched for on a grid of mixed
  strategies, by the exploitability e(q) = max_a u_a(q) - sum_a q_a u_a(q)
  (u_0 = 0, u_k(q) = pi_k(n_k + M q_k, theta_k)); e >= 0 and e = 0 exactly at an
  equilibrium. Its utilities are computed here, in NumPy, apart from the solver's.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd

from colony_abm.errors import ScenarioError
from colony_abm.fields import REQUIRED, build_section, spec
from colony_abm.mechanisms.multitask.contract import distinct_names
from colony_abm.mechanisms.multitask.equilibrium import TaskEquilibrium
from colony_abm.mechanisms.multitask.negative_feedback import NegativeTask, TasksNegativeFeedback


@dataclass(frozen=True)
class TaskBounds:
    """Dominance of one task: Lemma 1 against idling, and in the equilibrium against every action at the others'
    urgencies (``dominated``: never played; ``dominant``: every idle robot takes it)."""

    name: str
    unbounded: tuple[float, float]
    finite: tuple[float, float]
    dominated_at_or_below: float
    dominant_at_or_above: float
    theta: float

    @property
    def dominated(self) -> bool:
        """Whether the task is dominated at its urgency (so it is never played)."""
        return self.theta <= self.dominated_at_or_below

    @property
    def dominant(self) -> bool:
        """Whether the task dominates idling and every other task at its urgency."""
        return self.theta >= self.dominant_at_or_above

    @property
    def verdict(self) -> str:
        return "dominant" if self.dominant else "dominated" if self.dominated else "neither"


def task_bounds(mechanism: TasksNegativeFeedback, theta: np.ndarray, n_present: int) -> list[TaskBounds]:
    """The bounds of every task at urgencies ``theta`` with ``n_present`` robots (see the module docstring)."""
    games = mechanism.games
    th = [float(t) for t in theta]
    worst = [g.marginal_utility(float(n_present), t) for g, t in zip(games, th, strict=True)]
    best = [g.marginal_utility(0.0, t) for g, t in zip(games, th, strict=True)]
    out = []
    for k, (task, game) in enumerate(zip(mechanism.tasks, games, strict=True)):
        others_worst = max([0.0] + [w for j, w in enumerate(worst) if j != k])
        others_best = max([0.0] + [b for j, b in enumerate(best) if j != k])
        low, high = game.bounds(n_present)
        every_robot = game.bounds(n_present + 1)[1]
        out.append(TaskBounds(task.name, game.bounds(), (low, high), low + others_worst, every_robot + others_best,
                              th[k]))
    return out


@dataclass(frozen=True)
class TaskAnalysis:
    """The analysis of a multi-task game at one state: bounds per task and the equilibrium."""

    mechanism: TasksNegativeFeedback
    n_present: int
    n: np.ndarray
    theta: np.ndarray
    bounds: list[TaskBounds]
    equilibrium: TaskEquilibrium

    def table(self) -> pd.DataFrame:
        """One row per task: parameters, state, bounds, equilibrium probability and count."""
        rows = []
        for k, (task, b) in enumerate(zip(self.mechanism.tasks, self.bounds, strict=True)):
            rows.append({"task": task.name, "cost": task.cost, "kappa": task.kappa, "lambda": task.lam,
                         "theta": b.theta, "n": float(self.n[k]),
                         "n_star_alone": task.game.expected_foragers(b.theta),
                         "idle_dominant_at_or_below": b.finite[0], "task_dominant_at_or_above": b.finite[1],
                         "dominated_at_or_below": b.dominated_at_or_below,
                         "dominant_at_or_above": b.dominant_at_or_above, "verdict": b.verdict,
                         "in_support": k in self.equilibrium.support,
                         "p": float(self.equilibrium.probabilities[k + 1]),
                         "expected_count": float(self.equilibrium.counts[k])})
        return pd.DataFrame(rows)

    def text(self) -> str:
        """The analysis as a plain-text report."""
        eq = self.equilibrium
        idle = self.n_present - float(np.sum(self.n))
        support = ", ".join(self.mechanism.task_names[k] for k in eq.support) or "none"
        lines = [f"tasks_negative_feedback: {self.mechanism.task_count} tasks, N = {self.n_present}, "
                 f"{idle:g} idle robots deciding"]
        for b in self.bounds:
            lines.append(f"task {b.name}: Lemma 1 against idling, unbounded swarm: idle dominant for theta <= "
                         f"{b.unbounded[0]:.4g}, task dominant for theta >= {b.unbounded[1]:.4g}; "
                         f"N = {self.n_present}: {b.finite[0]:.4g}, {b.finite[1]:.4g}")
            lines.append(f"task {b.name}: in the equilibrium, at the others' urgencies: dominated (never played) "
                         f"for theta <= "
                         f"{b.dominated_at_or_below:.4g}, dominant (takes every idle robot) for theta >= "
                         f"{b.dominant_at_or_above:.4g}; "
                         f"at theta = {b.theta:g}: {b.verdict}")
        lines += [f"note: {line}" for line in self.mechanism.notes()]
        lines += ["", f"equilibrium ({eq.method}): support: {support}"
                  + ("" if eq.idle_played else " (idle not played: every idle robot works)"),
                  f"level u (the marginal utility of every action played): {eq.level:.6g}",
                  f"p(idle) = {eq.probabilities[0]:.6f}"]
        lines += [f"p({name}) = {eq.probabilities[k + 1]:.6f}, expected robots {eq.counts[k]:.4f}"
                  for k, name in enumerate(self.mechanism.task_names)]
        return "\n".join(lines)


def analyse_tasks(mechanism: TasksNegativeFeedback, theta: np.ndarray, n_present: int,
                  n: np.ndarray | None = None) -> TaskAnalysis:
    """Bounds and equilibrium at urgencies ``theta`` with ``n`` robots already on each task (default none)."""
    counts = np.zeros(mechanism.task_count) if n is None else np.asarray(n, dtype=np.float64)
    th = np.asarray(theta, dtype=np.float64)
    return TaskAnalysis(mechanism, n_present, counts, th, task_bounds(mechanism, th, n_present),
                        mechanism.solve(counts, th, n_present))


@dataclass(frozen=True)
class GameTask:
    """One task of a game to analyse: its parameters and its state (urgency, robots on it)."""

    name: str = spec(REQUIRED, doc="the task's name")
    theta: float = spec(REQUIRED, doc="the task's urgency theta_k")
    cost: float = spec(1.0, doc="c_k")
    kappa: float = spec(0.25, doc="kappa_k")
    lam: float = spec(5.5, gt=0.0, key="lambda", doc="lambda_k > 0")
    active: int = spec(0, ge=0, doc="robots already on the task (n_k, a whole number)")


@dataclass(frozen=True)
class GameFile:
    """A multi-task game as a table: ``[[task]]`` entries."""

    task: tuple[GameTask, ...] = spec(REQUIRED, doc="the tasks, one [[task]] table each")


def game_from_table(data: dict, robots: int, where: str) -> TaskAnalysis:
    """The analysis of the game a ``[[task]]`` table describes; bad input is one line naming ``where`` and the field."""
    spec_ = build_section(GameFile, data, where)
    distinct_names([t.name for t in spec_.task], f"{where}task")
    mechanism = TasksNegativeFeedback(tasks=tuple(NegativeTask(t.name, t.cost, t.kappa, t.lam) for t in spec_.task))
    n = np.array([t.active for t in spec_.task])
    if n.sum() >= robots:
        raise ScenarioError(f"{where}task: the robots active ({n.sum():g}) must be fewer than --robots ({robots})")
    return analyse_tasks(mechanism, np.array([t.theta for t in spec_.task]), robots, n)


# ---------------------------------------------------------------- brute force


def simplex_grid(actions: int, steps: int) -> np.ndarray:
    """Every mixed strategy over ``actions`` actions whose probabilities are multiples of 1 / steps."""
    cuts = np.array(list(itertools.combinations(range(steps + actions - 1), actions - 1)), dtype=np.int64)
    cuts = cuts.reshape(-1, actions - 1)
    bounds = np.hstack([np.full((cuts.shape[0], 1), -1), cuts, np.full((cuts.shape[0], 1), steps + actions - 1)])
    return (np.diff(bounds, axis=1) - 1) / steps


def utilities(mechanism: TasksNegativeFeedback, q: np.ndarray, n: np.ndarray, theta: np.ndarray,
              n_present: float) -> np.ndarray:
    """u(q) (G, K + 1): idling 0, task k pi_k(n_k + M q_k, theta_k), for each strategy row of ``q``."""
    idle = n_present - float(np.sum(n))
    cost = np.array([t.cost for t in mechanism.tasks])
    kappa = np.array([t.kappa for t in mechanism.tasks])
    lam = np.array([t.lam for t in mechanism.tasks])
    count = np.asarray(n, dtype=np.float64)[None, :] + idle * q[:, 1:]
    tasks = -cost + kappa + lam * np.exp(-(count + 1.0)) + np.asarray(theta, dtype=np.float64)
    return np.hstack([np.zeros((q.shape[0], 1)), tasks])


def exploitability(mechanism: TasksNegativeFeedback, q: np.ndarray, n: np.ndarray, theta: np.ndarray,
                   n_present: float) -> np.ndarray:
    """e(q) = max_a u_a(q) - sum_a q_a u_a(q) for each row: what a robot gains by leaving q; 0 at equilibrium."""
    u = utilities(mechanism, np.atleast_2d(q), n, theta, n_present)
    return u.max(axis=1) - np.sum(np.atleast_2d(q) * u, axis=1)


@dataclass(frozen=True)
class BruteForce:
    """The grid's best strategy, its exploitability, and the grid's size and step."""

    best: np.ndarray
    exploitability: float
    points: int
    step: float


def brute_force(mechanism: TasksNegativeFeedback, n: np.ndarray, theta: np.ndarray, n_present: float,
                steps: int = 200) -> BruteForce:
    """The strategy of least exploitability among all multiples of 1 / ``steps`` (ties: the grid's first)."""
    grid = simplex_grid(mechanism.task_count + 1, steps)
    e = exploitability(mechanism, grid, n, theta, n_present)
    i = int(np.argmin(e))
    return BruteForce(grid[i], float(e[i]), grid.shape[0], 1.0 / steps)


def strong_monotonicity(mechanism: TasksNegativeFeedback, q: np.ndarray, p: np.ndarray, n: np.ndarray,
                        n_present: float) -> np.ndarray:
    """mu_k(q) (G, K): the least steepness of u_k between q_k and p_k, lambda_k M exp(-(n_k + M max(q_k, p_k) + 1)).

    u_k falls in q_k at the rate lambda_k M exp(-(n_k + M q_k + 1)), least at the
    larger end. For the equilibrium p and every strategy q,
    e(q) >= (p - q) . u(q) >= sum_k (p_k - q_k)(u_k(q_k) - u_k(p_k)) >= sum_k mu_k(q) (q_k - p_k)^2:
    how far from the equilibrium a strategy of small exploitability can be.
    """
    idle = n_present - float(np.sum(n))
    lam = np.array([t.lam for t in mechanism.tasks])
    top = np.maximum(np.atleast_2d(q)[:, 1:], np.asarray(p)[1:])
    return lam * idle * np.exp(-(np.asarray(n, dtype=np.float64) + idle * top + 1.0))
