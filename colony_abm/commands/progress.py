"""A long single run's progress on the command line: its steps shown as a batch shows its runs."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from colony_abm.config import Scenario
    from colony_abm.runs.simulation import RunResult


def with_progress(simulate: Callable[[Callable[[int], None] | None], RunResult], scenario: Scenario) -> RunResult:
    """A long run (over CHECK_ROBOT_STEPS robot-steps) shows its steps as a batch shows its runs: a bar on a
    terminal, a line every 5 s off one (a log); a short run shows nothing."""
    from colony_abm.batch import progress
    from colony_abm.runs.simulation import CHECK_ROBOT_STEPS

    if scenario.time.steps * scenario.robots.count <= CHECK_ROBOT_STEPS:
        return simulate(None)
    with progress.bar(scenario.time.steps, 0, f"{scenario.name} (steps)", unit="step") as shown:
        done = [0]

        def tell(steps: int) -> None:
            shown.update(steps - done[0])
            done[0] = steps

        return simulate(tell)
