"""Resource limits: sizes checked before anything is allocated.

Every limit has a default that a 2-core, 24 GB machine handles and an
environment variable that raises it; a refusal names both, e.g.
``time.steps: 1000000000000 is over the limit of 10000000 (set
COLONY_ABM_MAX_STEPS to raise it)``. Non-finite and absurdly large numbers
are refused too: :data:`MAX_MAGNITUDE` bounds every float of a scenario (a
capacity of 1e308 would make the mean system energy overflow to inf).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from colony_abm.errors import ScenarioError

MAX_MAGNITUDE = 1e12  # |x| for any float of a scenario or a design range


@dataclass(frozen=True)
class Limit:
    """A size limit, its default, and the environment variable that raises it."""

    env: str
    default: int
    unit: str

    @property
    def value(self) -> int:
        """The limit in force: the environment variable's value, else the default."""
        raw = os.environ.get(self.env, "")
        try:
            return max(int(raw), 1) if raw else self.default
        except ValueError:
            raise ScenarioError(f"{self.env}: must be a positive integer, got {raw!r}") from None

    def check(self, where: str, size: int | float) -> None:
        """Refuse ``size`` above the limit, naming the field, the limit and how to raise it."""
        if size > self.value:
            shown = f"{size:.3g}" if isinstance(size, float) else str(size)
            raise ScenarioError(f"{where}: {shown} {self.unit} is over the limit of {self.value} "
                                f"(set {self.env} to raise it)")


STEPS = Limit("COLONY_ABM_MAX_STEPS", 10_000_000, "time samples")
ROBOTS = Limit("COLONY_ABM_MAX_ROBOTS", 1_000_000, "robots")
ROBOT_STEPS = Limit("COLONY_ABM_MAX_ROBOT_STEPS", 20_000_000_000, "robot-steps")
GAME_ROBOTS = Limit("COLONY_ABM_MAX_GAME_ROBOTS", 100_000, "robots")
LEVELS = Limit("COLONY_ABM_MAX_LEVELS", 100_000, "levels")
POINTS = Limit("COLONY_ABM_MAX_POINTS", 100_000, "design points")
RUNS = Limit("COLONY_ABM_MAX_RUNS", 10_000_000, "runs")
SNAPSHOTS = Limit("COLONY_ABM_MAX_SNAPSHOTS", 10_000, "snapshots")


def check_run_size(steps: int, robots: int) -> None:
    """A run's size: its time samples, its robots and their product (its work and memory)."""
    STEPS.check("time.steps", steps)
    ROBOTS.check("robots.count", robots)
    ROBOT_STEPS.check("time.steps x robots.count", steps * robots)


def check_number(where: str, value: float) -> float:
    """``value`` if it is finite and of a sane magnitude; else one line naming ``where``."""
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: must be finite, got {value}")
    if abs(value) > MAX_MAGNITUDE:
        raise ScenarioError(f"{where}: must lie within +-{MAX_MAGNITUDE:g}, got {value:g}")
    return value


def check_product(where: str, sizes: list[int], limit: Limit) -> None:
    """The product of ``sizes`` (a grid's axes) against ``limit``, without building the grid."""
    total = math.prod(sizes)
    limit.check(where, total)
