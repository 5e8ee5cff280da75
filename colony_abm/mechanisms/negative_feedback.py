"""The paper's mechanism: a global game whose marginal utility falls with n.

    pi(n, theta) = -c_a + kappa + lambda * exp(-(n + 1)) + theta

Each step every idle robot starts foraging with probability

- 0 when pi(n, theta) <= 0 (enough robots forage already, or Idle dominates);
- 1 when theta >= c_a - kappa (foraging is strictly dominant);
- otherwise (n* - n) / (N - n), clipped to [0, 1], where
  n* = -ln((c_a - kappa - theta) / lambda) - 1 is the expected number of
  foragers at the mixed Nash equilibrium (Beaver 2025, eq. for E[n]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True)
class NegativeFeedback:
    """Negative feedback with the paper's exponential utility.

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

    def marginal_utility(self, n: float, theta: float) -> float:
        """pi(n, theta): the gain of foraging over idling with n others foraging."""
        return -self.cost + self.kappa + self.lam * math.exp(-(n + 1.0)) + theta

    @property
    def theta_high(self) -> float:
        """Upper Lemma 1 bound: at and above it, foraging is strictly dominant."""
        return self.cost - self.kappa

    @property
    def theta_low(self) -> float:
        """Lower Lemma 1 bound: at and below it, idling is strictly dominant."""
        return self.cost - self.kappa - self.lam * math.exp(-1.0)

    def expected_foragers(self, theta: float) -> float:
        """n*(theta) = -ln((c_a - kappa - theta) / lambda) - 1, +inf where foraging dominates."""
        gap = self.theta_high - theta
        if self.log_of_negative:
            gap = abs(gap)
        if gap <= 0.0 or self.lam <= 0.0:
            return math.inf
        return -math.log(gap / self.lam) - 1.0

    def probability(self, n: int, theta: float, n_present: int) -> float:
        """The mixed-equilibrium probability for an idle robot (see the module docstring)."""
        if self.marginal_utility(n, theta) <= 0.0:
            return 0.0
        if theta >= self.theta_high and not self.log_of_negative:
            return 1.0
        idle = n_present - n
        if idle <= 0:
            return 1.0
        p = (self.expected_foragers(theta) - n) / idle
        return min(1.0, max(0.0, p))

    def equilibrium(self, theta: float, n_present: int) -> float:
        """n*(theta) clipped to [0, n_present]."""
        return min(float(n_present), max(0.0, self.expected_foragers(theta)))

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
