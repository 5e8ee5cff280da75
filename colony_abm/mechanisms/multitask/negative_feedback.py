"""The multi-task negative-feedback game as a decision rule: each idle robot draws idle or a task.

Task k has its own cost c_k, kappa_k, lambda_k and urgency theta_k; its
marginal utility falls with the robots on it (n_k) and rises with theta_k:

    pi_k(n_k, theta_k) = -c_k + kappa_k + lambda_k exp(-(n_k + 1)) + theta_k.

An idle robot stays idle or starts task k with the probabilities of the
game's mixed equilibrium (:mod:`colony_abm.mechanisms.multitask.equilibrium`):
closed form while idle robots are plenty (each task then follows the
single-task rule p_k = (n*_k - n_k) / M), water-filling at a common level
u > 0, found numerically, when they are too few for every task's n*.
With one task it is ``negative_feedback``, value for value.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.fields import spec
from colony_abm.mechanisms.multitask.contract import MultiTaskDecentralised, distinct_names
from colony_abm.mechanisms.multitask.equilibrium import TaskEquilibrium, solve
from colony_abm.mechanisms.negative_feedback import NegativeFeedback


@dataclass(frozen=True)
class NegativeTask:
    """One task of the negative-feedback game: its name and its utility's parameters."""

    name: str = spec("task", doc="the task's name (distinct within the mechanism)")
    cost: float = spec(1.0, doc="c_k, the cost of working on the task")
    kappa: float = spec(0.25, doc="kappa_k, the task's bias")
    lam: float = spec(5.5, gt=0.0, key="lambda", doc="lambda_k > 0, the task's feedback strength")

    @property
    def game(self) -> NegativeFeedback:
        """The task's own single-task game (its utility, n*, Lemma 1 bounds)."""
        return _game(self.cost, self.kappa, self.lam)


@functools.lru_cache(maxsize=256)
def _game(cost: float, kappa: float, lam: float) -> NegativeFeedback:
    return NegativeFeedback(cost=cost, kappa=kappa, lam=lam)


DEFAULT_TASKS = (NegativeTask("forage", 1.0, 0.25, 5.5), NegativeTask("survey", 1.0, 0.25, 3.0))


@dataclass(frozen=True)
class TasksNegativeFeedback(MultiTaskDecentralised):
    """Negative feedback over K tasks: the mixed equilibrium of idle and the tasks (closed form or water-filling)."""

    tasks: tuple[NegativeTask, ...] = spec(DEFAULT_TASKS, doc="the tasks, each with name, cost, kappa, lambda")

    name: ClassVar[str] = "tasks_negative_feedback"
    feedback: ClassVar[str] = "negative"

    def __post_init__(self) -> None:
        distinct_names([t.name for t in self.tasks], "mechanism.params.tasks")

    @property
    def games(self) -> tuple[NegativeFeedback, ...]:
        """Each task's single-task game, in order."""
        return tuple(t.game for t in self.tasks)

    def marginal_utilities(self, n: np.ndarray, theta: np.ndarray, cost: np.ndarray | None = None) -> np.ndarray:
        """pi_k(n_k, theta_k) for every task (K,)."""
        costs = self.default_costs() if cost is None else cost
        return np.array([g.marginal_utility(float(x), float(t), float(c))
                         for g, x, t, c in zip(self.games, n, theta, costs, strict=True)])

    def solve(self, n: np.ndarray, theta: np.ndarray, n_present: float,
              cost: np.ndarray | None = None) -> TaskEquilibrium:
        """The game's equilibrium at counts ``n`` and urgencies ``theta`` (support, probabilities, counts)."""
        return solve(self.games, n, theta, n_present, cost)

    def probabilities(self, n: np.ndarray, theta: np.ndarray, n_present: int,
                      cost: np.ndarray | None = None) -> np.ndarray:
        """(K + 1,): idle, then each task, at the mixed equilibrium."""
        return self.solve(n, theta, n_present, cost).probabilities

    def equilibrium(self, theta: np.ndarray, n_present: int) -> np.ndarray:
        """The expected robots on each task at the equilibrium from nobody active, capped at the robots present.

        For one task: n*(theta) clipped to [0, N], as ``negative_feedback``.
        """
        counts = self.solve(np.zeros(self.task_count), theta, n_present).counts
        return np.minimum(float(n_present), np.maximum(0.0, counts))

    def notes(self) -> list[str]:
        """Each task's own notes (the paper's assumptions), prefixed with its name."""
        return [f"task {t.name}: {line}" for t in self.tasks for line in t.game.notes()]

