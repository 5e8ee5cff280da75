"""The positive-feedback multi-task game: each robot's best response to the broadcast counts under private noise.

Task k's marginal utility rises with the robots on it:

    pi+_k(n_k, theta_k) = -c_k + kappa_k + theta_k + gamma_k n_k,   gamma_k > 0.

A robot observes each task's urgency with its own noise, x_k = theta_k + sigma_k eps_k
(eps_k independent standard normals), and starts the task of largest
pi+_k(n_k, x_k) if that is positive, else stays idle. With a_k = pi+_k(n_k, theta_k),
task k wins with probability

    P_k = integral over z with a_k + sigma_k z > 0 of phi(z) prod_{j != k} Phi((a_k + sigma_k z - a_j) / sigma_j) dz,

a one-dimensional integral without a closed form for K > 1 (a multinomial
probit), computed by adaptive quadrature (``scipy.integrate.quad``); a task
with sigma_k = 0 is a point (ties split equally). With one task it is
``positive_feedback_best_response``, value for value: Phi(a / sigma). Removing
a task's robots lowers its n_k and so its pull: the cascade route, per task.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.fields import spec
from colony_abm.mechanisms.multitask.contract import MultiTaskDecentralised, distinct_names
from colony_abm.mechanisms.positive_feedback import PositiveFeedbackBestResponse, normal_cdf


@dataclass(frozen=True)
class PositiveTask:
    """One task of the positive-feedback game."""

    name: str = spec("task", doc="the task's name (distinct within the mechanism)")
    cost: float = spec(1.0, doc="c_k, the cost of working on the task")
    kappa: float = spec(0.25, doc="kappa_k, the task's bias")
    gamma: float = spec(0.05, doc="gamma_k, the gain per robot on the task (> 0: positive feedback)")
    sigma: float = spec(0.05, ge=0.0, doc="sigma_k >= 0, the noise of a robot's view of theta_k")

    @property
    def single(self) -> PositiveFeedbackBestResponse:
        """The task's own single-task best response."""
        return PositiveFeedbackBestResponse(cost=self.cost, kappa=self.kappa, gamma=self.gamma, sigma=self.sigma)


LIMIT = 40.0
DEFAULT_TASKS = (PositiveTask("forage"), PositiveTask("survey", gamma=0.03))


@dataclass(frozen=True)
class TasksPositiveFeedback(MultiTaskDecentralised):
    """Positive feedback over K tasks: the best task for the robot's noisy view, if better than idling."""

    tasks: tuple[PositiveTask, ...] = spec(DEFAULT_TASKS, doc="the tasks, each with name, cost, kappa, "
                                                              "gamma, sigma")

    name: ClassVar[str] = "tasks_positive_feedback"
    feedback: ClassVar[str] = "positive"

    def __post_init__(self) -> None:
        distinct_names([t.name for t in self.tasks], "mechanism.params.tasks")

    def marginal_utilities(self, n: np.ndarray, theta: np.ndarray, cost: np.ndarray | None = None) -> np.ndarray:
        """pi+_k(n_k, theta_k) for every task (K,)."""
        costs = self.default_costs() if cost is None else cost
        return np.array([t.single.marginal_utility(float(x), float(th), float(c))
                         for t, x, th, c in zip(self.tasks, n, theta, costs, strict=True)])

    def probabilities(self, n: np.ndarray, theta: np.ndarray, n_present: int,
                      cost: np.ndarray | None = None) -> np.ndarray:
        """(K + 1,): idle, then the chance that each task is the robot's best response."""
        costs = self.default_costs() if cost is None else cost
        if self.task_count == 1:
            p = self.tasks[0].single.probability(float(n[0]), float(theta[0]), n_present, float(costs[0]))
            return np.array([1.0 - p, p])
        tasks = best_response_chances(self.marginal_utilities(n, theta, costs),
                                      np.array([t.sigma for t in self.tasks]))
        return np.concatenate([[max(0.0, 1.0 - float(tasks.sum()))], tasks])

    def equilibrium(self, theta: np.ndarray, n_present: int) -> np.ndarray:
        """Self-consistent counts m = N P(m - 1), by iteration from N / K on each task (for K = 1: from N)."""
        m = np.full(self.task_count, n_present / self.task_count)
        for _ in range(200):
            nxt = n_present * self.probabilities(np.maximum(m - 1.0, 0.0), theta, n_present)[1:]
            if float(np.max(np.abs(nxt - m))) < 1e-9:
                break  # the last iterate before the step below 1e-9, as the single-task iteration keeps
            m = nxt
        return m

    def notes(self) -> list[str]:
        return [f"task {t.name}: {line}" for t in self.tasks for line in t.single.notes()]


def best_response_chances(a: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """P(a_k + sigma_k eps_k > 0 and > a_j + sigma_j eps_j for every j): the chance each task is chosen."""
    out = np.zeros(a.size)
    with np.errstate(over="ignore"):  # a tiny sigma sends a ratio to inf, which Phi takes to 0 or 1
        for k in range(a.size):
            out[k] = _point(k, a, sigma) if sigma[k] <= 0.0 else _noisy(k, a, sigma)
    return out


def _below(value: float, j: int, a: np.ndarray, sigma: np.ndarray) -> float:
    """P(U_j < value) for U_j = a_j + sigma_j eps_j (a point when sigma_j = 0)."""
    if sigma[j] <= 0.0:
        return 1.0 if a[j] < value else 0.0
    return normal_cdf((value - a[j]) / sigma[j])


def _noisy(k: int, a: np.ndarray, sigma: np.ndarray) -> float:
    # the integrand in Python floats (the same IEEE operations as on NumPy scalars, a fraction of the time)
    a_k, sigma_k, scale, root2 = float(a[k]), float(sigma[k]), math.sqrt(2.0 * math.pi), math.sqrt(2.0)
    others = [(float(a[j]), float(sigma[j])) for j in range(a.size) if j != k]

    def density(z: float) -> float:
        u = a_k + sigma_k * z
        return math.exp(-0.5 * z * z) / scale * math.prod(
            (1.0 if a_j < u else 0.0) if sigma_j <= 0.0 else normal_cdf((u - a_j) / sigma_j)
            for a_j, sigma_j in others)

    def two_tasks(z: float) -> float:  # one other noisy task: its one factor written out (1 * x is x)
        u = a_k + sigma_k * z
        return math.exp(-0.5 * z * z) / scale * (0.5 * math.erfc(-((u - others[0][0]) / others[0][1]) / root2))

    integrand = two_tasks if len(others) == 1 and others[0][1] > 0.0 else density

    start, end = max(-a[k] / sigma[k], -LIMIT), LIMIT  # beyond 40 standard deviations phi is below 1e-347
    if start >= end:
        return 0.0
    # where the integrand turns: the bell's middle, and where task k's utility meets another's mean
    turns = [-8.0, 0.0, 8.0, *((a[j] - a[k]) / sigma[k] for j in range(a.size) if j != k)]
    points = sorted({p for p in turns if start < p < end})
    edges = [start]
    for point in [*points, end]:  # pieces narrower than 1e-9 standard deviations hold nothing quad can see
        if point - edges[-1] > 1e-9:
            edges.append(point)
    edges[-1] = end
    from scipy.integrate import quad  # at first use: a run that never integrates never loads scipy.integrate

    total = sum(quad(integrand, lo, hi, epsabs=1e-13, epsrel=1e-11, limit=200)[0]
                for lo, hi in itertools.pairwise(edges))
    return min(1.0, max(0.0, total))


def _point(k: int, a: np.ndarray, sigma: np.ndarray) -> float:
    if a[k] <= 0.0:
        return 0.0
    chance, tied = 1.0, 1
    for j in range(a.size):
        if j == k:
            continue
        if sigma[j] <= 0.0:
            if a[j] > a[k]:
                return 0.0
            tied += int(a[j] == a[k])
        else:
            chance *= _below(a[k], j, a, sigma)
    return chance / tied
