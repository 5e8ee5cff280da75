"""A small batch store with failed and surviving runs, for the replay tests.

Twelve 600 s runs of the paper colony started at J = 20: two removal counts x
two regimes (the paper's, and kappa = 0, where forage dominance is out of
reach) x three replicates, the regime left out of the seed (common random
numbers), time series kept every 5th step. Some colonies fail before the
removal, some by coordination after it, some survive.
"""

from __future__ import annotations

from pathlib import Path

from colony_abm.batch import execute

SPEC = {
    "name": "small-replay", "scenario": "paper", "seed": 3, "replicates": 3,
    "set": {"time.horizon": 600.0, "time.steps": 601, "recruit.time": 200.0, "energy.initial": 20.0},
    "factors": {"recruit.count": [6, 10], "regime": ["paper", "unreachable"]},
    "regimes": {"paper": {}, "unreachable": {"mechanism.params.kappa": 0.0}},
    "common_random_numbers": ["regime"],
    "output": {"timeseries": "decimated", "every": 5},
}


def build(folder: Path) -> Path:
    """Write the store into ``folder`` (serially) and return it."""
    execute(SPEC, folder, executor="serial", show_progress=False)
    return folder
