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
from collections.abc import Mapping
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
RUN_BYTES = Limit("COLONY_ABM_MAX_RUN_BYTES", 16 * 2**30, "bytes")


def check_run_size(steps: int, robots: int) -> None:
    """A run's size: its time samples, its robots and their product (its work and memory)."""
    STEPS.check("time.steps", steps)
    ROBOTS.check("robots.count", robots)
    ROBOT_STEPS.check("time.steps x robots.count", steps * robots)


# Bytes per unit of what a run allocates (measured: paper@N grows by about 0.66 KiB a robot).
ROBOT_BYTES = 1024  # the swarm's arrays, its Mesa agent, its beliefs' rows and scratch
STEP_BYTES = 256  # a recorded row (its columns, the belief columns), the energy trace, the snapshot marks
MESSAGE_BYTES = 16  # delayed information: (n, theta) of one step in flight
LINK_BYTES = 8  # local information, nearest graph: one listed neighbour of one robot
CELL_BYTES = 56  # the survey's grid: a square cell's centre (complex), its distance tests, its lookup entry


def run_memory(robots: int, steps: int, latency_steps: int = 0, degree: int = 0,
               survey_side: int = 0) -> dict[str, float]:
    """One run's estimated memory, in bytes per field that sizes it (what :func:`check_run_memory` checks).

    ``latency_steps`` is the delayed broadcast's delay in steps, ``degree``
    the neighbours listed per robot (nearest graph), ``survey_side`` the
    cells along a side of the survey's square grid (0: no survey).
    """
    return {"robots.count": float(robots) * ROBOT_BYTES, "time.steps": float(steps) * STEP_BYTES,
            "information.latency": (float(latency_steps) + 1) * MESSAGE_BYTES,
            "information.neighbours": float(robots) * degree * LINK_BYTES,
            "tasks.survey.cell": float(survey_side) ** 2 * CELL_BYTES}


def check_run_memory(terms: Mapping[str, float]) -> None:
    """A run's estimated memory (bytes per field that sizes an allocation) against :data:`RUN_BYTES`.

    The refusal names the field of the largest term, the estimate and the
    limit, before anything is allocated: ``information.latency: a run would
    need about 26.2 TiB of memory (26.2 TiB of it
    for this), over the limit of 16 GiB (set
    COLONY_ABM_MAX_RUN_BYTES to raise it)``.
    """
    total = sum(terms.values())
    if total > RUN_BYTES.value:
        field = max(terms, key=lambda name: terms[name])
        raise ScenarioError(f"{field}: a run would need about {size_text(total)} of memory "
                            f"({size_text(terms[field])} of it for this), over the limit of "
                            f"{size_text(RUN_BYTES.value)} (set {RUN_BYTES.env} to raise it, in bytes)")


def size_text(size: float) -> str:
    """Bytes as ``512 B``, ``3.2 MiB``, ``26.2 TiB``."""
    units = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB")
    power = 0
    while size >= 1024 and power < len(units) - 1:
        size /= 1024
        power += 1
    return f"{size:.0f} {units[power]}" if power == 0 else f"{size:.1f} {units[power]}"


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
