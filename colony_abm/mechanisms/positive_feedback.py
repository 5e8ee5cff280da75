"""Positive feedback: the traditional global game the paper argues against.

    pi+(n, theta) = -c_a + kappa + theta + gamma * n,   gamma > 0

(after Kanakia, Touri and Correll 2016; Morris and Shin 2001): foraging is
more attractive the more robots forage. Lemma 1 for this utility: idling is
strictly dominant for theta < c_a - kappa - gamma (N - 1) and foraging for
theta > c_a - kappa; between lie multiple equilibria, and the global game
selects one by private noise.

Threshold strategy (:class:`PositiveFeedback`). Each robot sees a private
signal x_i = theta + sigma * eps_i, eps_i ~ N(0, 1), and does not see n.
In the Bayesian Nash equilibrium every robot uses one threshold x*: forage
iff x_i >= x*. At the threshold the marginal robot, by the Laplacian
property of global games (improper uniform prior on theta, vanishing
noise), believes the number of *other* robots with a signal above its own
is uniform on 0..N-1 and that theta equals its signal; indifference gives

    E[pi+(n, x*)] = -c_a + kappa + x* + gamma * (N - 1) / 2 = 0
    x* = c_a - kappa - gamma (N - 1) / 2.

The framework draws the randomness, so the mechanism integrates the private
noise out: an idle robot starts with probability P(x_i >= x*) =
Phi((theta - x*) / sigma) (a step at x* when sigma = 0). Fewer robots
present (the human recruits) raise x*: the threshold of Remark 5.

Best response (:class:`PositiveFeedbackBestResponse`). A robot that sees the
broadcast n forages iff pi+(n, x_i) > 0, i.e. with probability
Phi((theta + gamma n - (c_a - kappa)) / sigma). Removing foragers lowers n and
so everyone's incentive: the route to the cascading failure the paper predicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.mechanisms.contract import Decentralised

ITERATIONS = 200  # the best response's fixed-point iteration, at most
TAIL = 16  # rows left iterating, fewer than which a column goes on row by row (cheaper than NumPy's calls)


def normal_cdf(x: float) -> float:
    """Phi(x), the standard normal distribution function."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _step_or_cdf(margin: float, sigma: float) -> float:
    if sigma <= 0.0:
        return 1.0 if margin > 0.0 else 0.0
    return normal_cdf(margin / sigma)


def _steps_or_cdfs(margin: np.ndarray, sigma: float | np.ndarray) -> np.ndarray:
    """:func:`_step_or_cdf` for a column (sigma a number or a column), equal value for value."""
    from colony_abm.mechanisms import libm

    margin = np.asarray(margin, dtype=np.float64)
    sigma_b = np.broadcast_to(np.asarray(sigma, dtype=np.float64), margin.shape)
    noisy = sigma_b > 0.0
    out = np.where(margin > 0.0, 1.0, 0.0)
    out[noisy] = 0.5 * libm.erfc(-(margin[noisy] / sigma_b[noisy]) / math.sqrt(2.0))
    return out


@dataclass(frozen=True)
class _PositiveGame(Decentralised):
    cost: float = 1.0
    kappa: float = 0.25
    gamma: float = 0.05
    sigma: float = 0.05

    feedback: ClassVar[str] = "positive"
    calibration_parameter: ClassVar[str] = "kappa"  # the bias: when it responds, not how
    calibration_range: ClassVar[tuple[float, float]] = (-0.75, 0.95)

    def marginal_utility(self, n: float, theta: float, cost: float | None = None) -> float:
        """pi+(n, theta) = -c_a + kappa + theta + gamma n."""
        c = self.cost if cost is None else cost
        return -c + self.kappa + theta + self.gamma * n

    def bounds(self, n_present: float = math.inf, cost: float | None = None) -> tuple[float, float]:
        """(idle dominant below, forage dominant above); recruiting raises the first (Remark 5)."""
        c = self.cost if cost is None else cost
        low = -math.inf if math.isinf(n_present) else c - self.kappa - self.gamma * (n_present - 1)
        return low, c - self.kappa

    def notes(self) -> list[str]:
        out = []
        if self.gamma <= 0:
            out.append(f"gamma = {self.gamma:g} <= 0: this is no longer positive feedback")
        if self.sigma <= 0:
            out.append("sigma = 0: the threshold strategy is a step; "
                       "the global-game selection argument needs noise")
        return out


@dataclass(frozen=True)
class PositiveFeedback(_PositiveGame):
    """Positive feedback, threshold strategy of the global game's Bayesian Nash equilibrium."""

    name: ClassVar[str] = "positive_feedback"

    def threshold(self, n_present: int, cost: float | None = None) -> float:
        """x* = c_a - kappa - gamma (N - 1) / 2 (see the module docstring)."""
        c = self.cost if cost is None else cost
        return c - self.kappa - self.gamma * (n_present - 1) / 2.0

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        """P(private signal >= x*); the broadcast n is not used."""
        return _step_or_cdf(theta - self.threshold(n_present, cost), self.sigma)

    def probability_columns(self, n: np.ndarray, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`probability` for whole columns, equal value for value; the fields may be arrays
        broadcasting with them (a stack of mechanisms, one per lane)."""
        threshold = self.cost - self.kappa - self.gamma * (np.asarray(n_present, dtype=np.float64) - 1) / 2.0
        shape = np.broadcast_shapes(np.shape(n), np.shape(theta), np.shape(threshold))
        return _steps_or_cdfs(np.broadcast_to(np.asarray(theta, dtype=np.float64) - threshold, shape), self.sigma)

    def equilibrium(self, theta: float, n_present: int) -> float:
        """Expected foragers when every robot plays the threshold strategy."""
        return n_present * self.probability(0, theta, n_present)

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, equal value for value."""
        present = np.asarray(n_present, dtype=np.float64)
        return present * self.probability_columns(np.zeros(present.shape), theta, present)


@dataclass(frozen=True)
class PositiveFeedbackBestResponse(_PositiveGame):
    """Positive feedback, each robot's best response to the broadcast n under private noise."""

    name: ClassVar[str] = "positive_feedback_best_response"

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        """P(pi+(n, x_i) > 0) = Phi((theta + gamma n - (c_a - kappa)) / sigma)."""
        return _step_or_cdf(self.marginal_utility(n, theta, cost), self.sigma)

    def probability_columns(self, n: np.ndarray, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`probability` for whole columns, equal value for value; the fields may be arrays
        broadcasting with them (a stack of mechanisms, one per lane)."""
        theta, n = np.asarray(theta, dtype=np.float64), np.asarray(n, dtype=np.float64)
        gain = -self.cost + self.kappa + theta + self.gamma * n
        shape = np.broadcast_shapes(gain.shape, np.shape(n_present))
        return _steps_or_cdfs(np.broadcast_to(gain, shape), self.sigma)

    def equilibrium(self, theta: float, n_present: int) -> float:
        """The largest self-consistent count k = N P(pi+(k, theta) > 0), found by iteration from N."""
        return self._iterate(float(n_present), theta, n_present, ITERATIONS)

    def _iterate(self, k: float, theta: float, n_present: float, budget: int) -> float:
        """At most ``budget`` steps k <- N P(pi+(max(k - 1, 0), theta) > 0), from k, until a step moves < 1e-9."""
        for _ in range(budget):
            nxt = n_present * self.probability(max(k - 1.0, 0.0), theta, int(n_present))
            if abs(nxt - k) < 1e-9:
                break
            k = nxt
        return k

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, equal value for value: every row's iteration at once, a
        row leaving when its own would stop; the last few rows (a slow tail) go on one by one."""
        theta = np.asarray(theta, dtype=np.float64)
        present = np.asarray(n_present, dtype=np.float64)
        k = present.copy()
        rows = np.arange(k.size)
        for step in range(ITERATIONS):
            if rows.size <= TAIL:
                for i in rows.tolist():
                    k[i] = self._iterate(float(k[i]), float(theta[i]), float(present[i]), ITERATIONS - step)
                break
            nxt = present[rows] * self.probability_columns(np.maximum(k[rows] - 1.0, 0.0), theta[rows], present[rows])
            moving = ~(np.abs(nxt - k[rows]) < 1e-9)
            k[rows[moving]] = nxt[moving]
            rows = rows[moving]
        return k
