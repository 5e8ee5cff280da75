"""Fixed individual response thresholds (Krieger and Billeter 2000).

Robot i has its own threshold T_i on the colony's energy signal s = 1 - theta
(a fraction of capacity) and starts foraging when s falls below it. The
thresholds are fixed for the run: given as a list, or drawn once, uniformly
in [low, high], from the run's generator. There is no game and no feedback
from n: the spread of the thresholds alone staggers the response.

``shift`` moves every threshold by the same amount (T_i + shift): the
parameter calibration tunes, since it changes *when* the population
responds and keeps the spread that is the mechanism's nature.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.contract import Decentralised, Decision


@dataclass(frozen=True)
class ResponseThreshold(Decentralised):
    """Forage when the energy signal is below the robot's own fixed threshold."""

    low: float = 0.3
    high: float = 0.7
    thresholds: tuple = ()
    shift: float = 0.0

    name: ClassVar[str] = "response_threshold"
    feedback: ClassVar[str] = "thresholds"
    uniform: ClassVar[bool] = False
    robot_attributes: ClassVar[tuple[str, ...]] = ("threshold",)
    calibration_parameter: ClassVar[str] = "shift"
    calibration_range: ClassVar[tuple[float, float]] = (-0.6, 0.6)

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ScenarioError(f"mechanism.params.low: must be <= high ({self.high}), got {self.low}")

    def robot_values(self, robots: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Each robot's threshold: the given list, or uniform draws in [low, high]."""
        if self.thresholds:
            if len(self.thresholds) != robots:
                raise ScenarioError(f"mechanism.params.thresholds: needs one per robot ({robots}), "
                                    f"got {len(self.thresholds)}")
            return {"threshold": np.asarray(self.thresholds, dtype=np.float64) + self.shift}
        return {"threshold": rng.uniform(self.low, self.high, size=robots) + self.shift}

    def probabilities(self, decision: Decision) -> np.ndarray:
        """1 where the observed signal 1 - theta is below the robot's threshold, else 0."""
        signal = 1.0 - np.asarray(decision.theta)
        return (signal < decision.attributes["threshold"]).astype(np.float64)

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        """The fraction of a uniform threshold population that responds at theta."""
        span = self.high - self.low
        s = 1.0 - theta - self.shift
        if span <= 0:
            return 1.0 if s < self.low else 0.0
        return float(np.clip((self.high - s) / span, 0.0, 1.0))

    def equilibrium(self, theta: float, n_present: int) -> float:
        """Expected responders among ``n_present`` robots with uniform thresholds."""
        return n_present * self.probability(0, theta, n_present)

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, value for value (its IEEE operations, element by element)."""
        s = 1.0 - np.asarray(theta, dtype=np.float64) - self.shift
        span = self.high - self.low
        p = np.where(s < self.low, 1.0, 0.0) if span <= 0 else np.clip((self.high - s) / span, 0.0, 1.0)
        return np.asarray(n_present, dtype=np.float64) * p
