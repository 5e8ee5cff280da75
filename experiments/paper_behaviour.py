"""What the paper reports, measured over many seeds of `paper` (the figures of the colony-model issue).

For seeds 0 .. N - 1 of the `paper` scenario (12 robots, 6 taken at random at
t = 900 s) prints: the fraction of colonies that survived (with its Wilson 95 %
interval), the time-mean number of active robots against the equilibrium n*
(and in how many runs the first is at or above the second), and the time-mean
system energy and active robots before and after the recruitment.

    python experiments/paper_behaviour.py --seeds 100 [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

import colony_abm
from colony_abm.stats.proportions import wilson


def measure(seeds: int) -> dict:
    """The figures over ``seeds`` runs of `paper`."""
    scenario = colony_abm.load("paper")
    rows = [colony_abm.run(scenario, seed=s).summary for s in tqdm(range(seeds), desc="paper", disable=None)]

    def mean(key: str) -> float:
        return float(np.nanmean([r[key] for r in rows]))

    survived = sum(bool(r["survived"]) for r in rows)
    low, high = wilson(survived, seeds)
    above = sum(r["mean_n_active"] >= r["mean_n_star"] for r in rows)
    return {
        "seeds": seeds,
        "survival_fraction": survived / seeds,
        "survival_wilson_95": [round(float(low), 4), round(float(high), 4)],
        "time_mean_n_active": mean("mean_n_active"),
        "time_mean_n_star": mean("mean_n_star"),
        "runs_with_n_active_at_or_above_n_star": above / seeds,
        "before_900_mean_system_energy": mean("recruitment0_before_mean_system_energy"),
        "after_900_mean_system_energy": mean("recruitment0_after_mean_system_energy"),
        "before_900_mean_n_active": mean("recruitment0_before_mean_n_active"),
        "after_900_mean_n_active": mean("recruitment0_after_mean_n_active"),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        print(f"paper_behaviour: --seeds must be a positive integer, got {args.seeds}", file=sys.stderr)
        return 2
    figures = measure(args.seeds)
    for key, value in figures.items():
        print(f"{key:>40}: {round(value, 3) if isinstance(value, float) else value}")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
