"""No feedback (the paper's Remark 3): lambda = 0, one threshold on theta.

    pi(theta) = -c_a + kappa + theta

does not depend on n, so the game has a single switching point
theta* = c_a - kappa: below it every robot idles, above it every idle robot
starts foraging at once. A robot with its own cost has its own threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.mechanisms.contract import Decentralised


@dataclass(frozen=True)
class NoFeedback(Decentralised):
    """No feedback: forage if and only if theta > c_a - kappa."""

    cost: float = 1.0
    kappa: float = 0.5

    name: ClassVar[str] = "no_feedback"
    feedback: ClassVar[str] = "none"
    calibration_parameter: ClassVar[str] = "kappa"  # the bias: when it responds, not how
    calibration_range: ClassVar[tuple[float, float]] = (-0.75, 0.95)

    def marginal_utility(self, n: float, theta: float, cost: float | None = None) -> float:
        """pi(theta) = -c_a + kappa + theta, the same for every n."""
        c = self.cost if cost is None else cost
        return -c + self.kappa + theta

    def bounds(self, n_present: float = math.inf, cost: float | None = None) -> tuple[float, float]:
        """Both Lemma 1 bounds meet at theta* = c_a - kappa (Remark 3)."""
        c = self.cost if cost is None else cost
        return c - self.kappa, c - self.kappa

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        """1 above the threshold theta*, 0 at or below it."""
        return 1.0 if self.marginal_utility(n, theta, cost) > 0.0 else 0.0

    def probability_columns(self, n: np.ndarray, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`probability` for whole columns; the fields may be arrays broadcasting with them."""
        gain = -self.cost + self.kappa + np.asarray(theta, dtype=np.float64)
        shape = np.broadcast_shapes(gain.shape, np.shape(n), np.shape(n_present))
        return np.broadcast_to(np.where(gain > 0.0, 1.0, 0.0), shape).copy()

    def equilibrium(self, theta: float, n_present: int) -> float:
        """All robots above the threshold, none below."""
        return float(n_present) * self.probability(0, theta, n_present)

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, equal value for value."""
        present = np.asarray(n_present, dtype=np.float64)
        return present * self.probability_columns(np.zeros(present.shape), theta, present)
