"""Failure kinds checked on replays by a second, independent criterion (docs/theory.md).

For each scenario (the table of issue 25 and two more), each mechanism of
MECHANISMS and each count recruited of COUNTS, seeds 0..SEEDS-1 are run (a
run is its own replay: same seed, same result) and every failure after the
removal is checked at the instant of the failure, not over the window:

- coordination: an idle robot is present when the colony fails;
- capacity: the team of the robots present, all foraging (theory.capacity's
  measured team of that size, memory kept), does not cover the loss;
- own_cost: the robots active at the failure, at full speed, spend more
  than the trickle (n_active x cost per metre x max speed > loss);
- congestion: the robots active in the final window moved at under half
  their full-speed cost (they were stuck, not travelling);
- unattributed: counted, no criterion.

    python experiments/attribution_check.py [--seeds 30]
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

import colony_abm
from colony_abm.theory import attribution
from colony_abm.theory import regimes as theory

SCENARIOS = {
    "paper": {},
    "trickle loss 0.12": {"energy.trickle_loss": 0.12},
    "trickle loss 0.15": {"energy.trickle_loss": 0.15},
    "source energy 3": {"sources.energy": 3.0},
    "N = 24, R = 40": {"robots.count": 24, "arena.radius": 40.0},
    "N = 24, R = 30": {"robots.count": 24, "arena.radius": 30.0},
    "kappa = 0": {"mechanism.params.kappa": 0.0},                    # chosen: coordination allowed
    "cost per metre 0.02": {"robots.cost_per_metre": 0.02},          # chosen: the robots' own cost doubled
}
MECHANISMS = ("negative_feedback", "positive_feedback_best_response", "no_feedback")
COUNTS = (0, 9, 11)


def second_criterion(result: colony_abm.RunResult) -> bool | None:
    """Whether the instant-of-failure check agrees with the run's kind (None: no criterion)."""
    s, scenario = result.summary, result.scenario
    kind = s["failure_kind"]
    states = attribution.counts(result.events, scenario.robots.count)
    at = np.searchsorted(states.times, s["failure_time"], side="right") - 1
    idle, active = float(states.idle[at]), float(states.active[at])
    robots = scenario.robots
    if kind == "coordination":
        return idle >= 1
    if kind == "capacity":
        present = int(idle + active)
        teams = {t.size: t for t in theory.capacity(scenario).teams}
        team = teams.get(present)
        return (not team.covers) if team is not None else present < max(teams)
    if kind == "own_cost":
        return active * robots.cost_per_metre * robots.max_speed > scenario.energy.trickle_loss
    if kind == "congestion":
        full = s["descent_mean_active"] * robots.cost_per_metre * robots.max_speed * s["descent_length"]
        return s["descent_movement_drain"] < 0.5 * full
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    args = parser.parse_args()
    print("| scenario | capacity line | runs | kind: agree / checked |")
    print("|---|---|---|---|")
    for name, overrides in SCENARIOS.items():
        checked: Counter = Counter()
        agreed: Counter = Counter()
        runs = 0
        for mechanism in MECHANISMS:
            for count in COUNTS:
                for seed in range(args.seeds):
                    over = {**overrides, "mechanism.name": mechanism, "recording.snapshots": [],
                            "human.recruitments": [{"time": 900.0, "count": count}] if count else []}
                    if mechanism != "negative_feedback":
                        over.pop("mechanism.params.kappa", None)
                    result = colony_abm.run("paper", seed=seed, overrides=over)
                    runs += 1
                    kind = result.summary["failure_kind"]
                    if kind in ("survived", "pre_removal"):
                        continue
                    verdict = second_criterion(result)
                    checked[kind] += 1
                    agreed[kind] += bool(verdict)
        line = theory.capacity(colony_abm.load("paper", overrides)).line().removeprefix("capacity: ")
        cells = ", ".join(f"{k} {agreed[k]}/{checked[k]}" if k != "unattributed" else f"{k} {checked[k]}"
                          for k in attribution.FAILURES if checked[k])
        print(f"| {name} | {line} | {runs} | {cells or 'no failure'} |", flush=True)


if __name__ == "__main__":
    main()
