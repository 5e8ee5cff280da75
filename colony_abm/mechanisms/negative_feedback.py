"""The paper's mechanism: a global game whose marginal utility falls with n.

    pi(n, theta) = -c_a + kappa + lambda * exp(-(n + 1)) + theta

Each step every idle robot starts foraging with probability

- 0 when pi(n, theta) <= 0 (enough robots forage already, or Idle dominates);
- 1 when theta >= c_a - kappa (foraging is strictly dominant);
- otherwise (n* - n) / (N - n), clipped to [0, 1], where
  n* = -ln((c_a - kappa - theta) / lambda) - 1 is the expected number of
  foragers at the mixed Nash equilibrium (Beaver 2025, eq. for E[n]).

A robot's own cost c_a may differ from the mechanism's (heterogeneous robots,
Remark 4): every formula takes it as ``cost``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.mechanisms.contract import Decentralised


@dataclass(frozen=True)
class NegativeFeedback(Decentralised):
    """Negative feedback with the paper's exponential utility (closed form).

    ``log_of_negative`` reproduces the published simulation's slip: past
    theta = c_a - kappa it takes the real part of the logarithm of a negative
    number instead of treating foraging as strictly dominant.
    """

    cost: float = 1.0
    kappa: float = 0.25
    lam: float = 5.5
    log_of_negative: bool = False

    name: ClassVar[str] = "negative_feedback"
    aliases: ClassVar[dict[str, str]] = {"lambda": "lam"}
    feedback: ClassVar[str] = "negative"
    calibration_parameter: ClassVar[str] = "kappa"  # the bias: when it responds, not how
    calibration_range: ClassVar[tuple[float, float]] = (-0.75, 0.95)

    def marginal_utility(self, n: float, theta: float, cost: float | None = None) -> float:
        """pi(n, theta): the gain of foraging over idling with n others foraging."""
        c = self.cost if cost is None else cost
        return -c + self.kappa + self.lam * math.exp(-(n + 1.0)) + theta

    def bounds(self, n_present: float = math.inf, cost: float | None = None) -> tuple[float, float]:
        """Lemma 1: idling strictly dominant at and below the first, foraging at and above the second.

        With finitely many robots n <= N - 1, so the upper bound is
        c_a - kappa - lambda exp(-N): it falls as robots are removed (Lemma 2).
        """
        c = self.cost if cost is None else cost
        tail = 0.0 if math.isinf(n_present) else self.lam * math.exp(-n_present)
        return c - self.kappa - self.lam * math.exp(-1.0), c - self.kappa - tail

    @property
    def theta_high(self) -> float:
        """Upper Lemma 1 bound (n unbounded): at and above it, foraging is strictly dominant."""
        return self.cost - self.kappa

    @property
    def theta_low(self) -> float:
        """Lower Lemma 1 bound: at and below it, idling is strictly dominant."""
        return self.cost - self.kappa - self.lam * math.exp(-1.0)

    def expected_foragers(self, theta: float, cost: float | None = None) -> float:
        """n*(theta) = -ln((c_a - kappa - theta) / lambda) - 1, +inf where foraging dominates."""
        c = self.cost if cost is None else cost
        gap = c - self.kappa - theta
        if self.log_of_negative:
            gap = abs(gap)
        ratio = gap / self.lam if self.lam > 0.0 else 0.0
        if gap <= 0.0 or ratio <= 0.0:  # a gap of a few ulps over lambda underflows to 0: dominant too
            return math.inf
        return -math.log(ratio) - 1.0

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        """The mixed-equilibrium probability for an idle robot (see the module docstring)."""
        c = self.cost if cost is None else cost
        if self.marginal_utility(n, theta, c) <= 0.0:
            return 0.0
        if theta >= c - self.kappa and not self.log_of_negative:
            return 1.0
        idle = n_present - n
        if idle <= 0:
            return 1.0
        p = (self.expected_foragers(theta, c) - n) / idle
        return min(1.0, max(0.0, p))

    def probability_columns(self, n: np.ndarray, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`probability` for whole columns, equal value for value (the mechanism's cost).

        The fields may be arrays too, broadcasting with the columns: a stack of
        mechanisms, one per lane (a phase map's cells). The same IEEE operations
        in the same order, with the C library's exp and log (:mod:`colony_abm.mechanisms.libm`).
        """
        from colony_abm.mechanisms import libm

        c, kappa, lam = self.cost, self.kappa, self.lam
        n, theta = np.asarray(n, dtype=np.float64), np.asarray(theta, dtype=np.float64)
        gain = -c + kappa + lam * libm.exp(-(n + 1.0)) + theta
        gap = c - kappa - theta
        if self.log_of_negative:
            gap = np.abs(gap)
        lam_b = np.broadcast_to(lam, gap.shape)
        ratio = np.where(lam_b > 0.0, gap / np.where(lam_b > 0.0, lam_b, 1.0), 0.0)
        finite = (gap > 0.0) & (ratio > 0.0)
        expected = np.full(gap.shape, np.inf)
        expected[finite] = -libm.log(ratio[finite]) - 1.0
        idle = n_present - n
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.minimum(1.0, np.maximum(0.0, (expected - n) / idle))
        p = np.where(idle <= 0, 1.0, p)
        if not self.log_of_negative:
            p = np.where(theta >= c - kappa, 1.0, p)
        return np.where(gain <= 0.0, 0.0, p)

    def equilibrium(self, theta: float, n_present: int) -> float:
        """n*(theta) clipped to [0, n_present]."""
        return min(float(n_present), max(0.0, self.expected_foragers(theta)))

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, equal value for value.

        The arithmetic is NumPy's (the same IEEE operations in the same order);
        the logarithm is the C library's ``log``, as ``math.log`` takes it, in
        compiled code (:func:`colony_abm.mechanisms.numeric.minus_log_minus_one`), because
        NumPy's may differ from it in the last bit.
        """
        from colony_abm.mechanisms.numeric import minus_log_minus_one, negative_feedback_equilibria

        if isinstance(theta, np.ndarray) and isinstance(n_present, np.ndarray) and theta.ndim == 1 \
                and theta.dtype == np.float64 and n_present.shape == theta.shape:  # a column: one compiled loop
            return negative_feedback_equilibria(self.cost - self.kappa, self.lam, self.log_of_negative, theta,
                                                n_present.astype(np.float64))
        gap = self.cost - self.kappa - np.asarray(theta, dtype=np.float64)
        if self.log_of_negative:
            gap = np.abs(gap)
        n = np.full(gap.shape, np.inf)
        ratio = gap / self.lam if self.lam > 0.0 else np.zeros(gap.shape)
        finite = (gap > 0.0) & (ratio > 0.0)
        n[finite] = minus_log_minus_one(ratio[finite])
        return np.minimum(np.asarray(n_present, dtype=np.float64), np.maximum(n, 0.0))

    def notes(self) -> list[str]:
        """The paper's Assumptions 1 and 2, and what follows when they fail."""
        out = []
        if not self.cost - self.kappa <= 1.0:
            out.append(
                f"Assumption 1 fails: c_a - kappa = {self.cost - self.kappa:g} > 1, so foraging "
                "never becomes strictly dominant for theta in [0, 1]")
        bound = math.e * (self.cost - self.kappa)
        if not 0.0 < self.lam <= bound:
            out.append(
                f"Assumption 2 fails: lambda = {self.lam:g} is not in (0, e (c_a - kappa) = "
                f"{bound:.4g}]; the lower Lemma 1 bound is theta = {self.theta_low:.4g}, so "
                + ("idling is never strictly dominant for theta >= 0"
                   if self.theta_low < 0 else "the mixed region is empty"))
        return out
