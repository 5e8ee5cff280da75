"""What the paper reports, measured over many seeds of `paper` (the figures of the colony-model issue).

For seeds 0 .. N - 1 of the `paper` scenario (12 robots, 6 taken at random at
t = 899.5 s), with any ``--set`` overrides, prints: the fraction of colonies
that survived (with its Wilson 95 % interval), the time-mean number of active
robots against the equilibrium n* (and in how many runs the first is at or
above the second), the time-mean system energy and active robots before and
after the recruitment, the mean minimum system energy (with the standard
errors of these means over runs), the mean speed of active robots in each
half, and the mean trip durations.

- speed of active robots: each step's distance moved by the robots in Forage
  or Return at the step's end, over dt, averaged over those robot-steps, split
  at the recruitment;
- trips: from the start of a search (a draft, or a delivery after which the
  robot keeps foraging) to its pick-up, and from a pick-up to its delivery;
  means over all completed legs of all runs.

``--compare KEY=VALUE`` runs a second configuration (the same overrides plus
these) and prints both side by side, e.g. ``--compare safety.filter=overlap``.

    python experiments/paper_behaviour.py --seeds 100 --compare safety.filter=overlap [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

import colony_abm
from colony_abm.config import parse_override
from colony_abm.core.clock.processes import SAMPLE, At
from colony_abm.core.model import ColonyModel
from colony_abm.core.world.switching import State
from colony_abm.errors import ScenarioError
from colony_abm.runs.simulation import collect
from colony_abm.stats.proportions import wilson

ACTIVE = (int(State.FORAGE), int(State.RETURN))


def _watch_speeds(model: ColonyModel, cut: float, sums: np.ndarray) -> None:
    """Accumulate into ``sums`` [half][metres, robot-steps] the active robots' motion, step by step."""
    last = model.swarm.distance.copy()

    def process():
        for k in range(model.n_steps):
            yield At(model.env, model.time_of(k), SAMPLE)
            now = model.swarm.distance
            active = np.isin(model.swarm.state, ACTIVE)
            half = 0 if model.env.now < cut else 1
            if k > 0:
                sums[half, 0] += (now - last)[active].sum()
                sums[half, 1] += active.sum()
            last[:] = now

    model.env.process(process())


def _legs(events) -> tuple[list[float], list[float]]:
    """Durations of searches (start of foraging to pick-up) and returns (pick-up to delivery)."""
    search, home = [], []
    for _, rows in events.groupby("robot", observed=True):
        started = picked = None
        for t, kind in zip(rows["t"], rows["kind"].astype(str), strict=True):
            if kind in ("draft", "deliver_forage"):
                started = t
            elif kind == "pickup":
                if started is not None:
                    search.append(t - started)
                picked, started = t, None
            elif kind == "delivery" and picked is not None:
                home.append(t - picked)
                picked = None
    return search, home


def measure(seeds: int, overrides: dict) -> dict:
    """The figures over ``seeds`` runs of `paper` with ``overrides``."""
    scenario = colony_abm.load("paper", overrides)
    rows, speed, search, home = [], np.zeros((2, 2)), [], []
    cut = scenario.human.recruitments[0].time if scenario.human.recruitments else np.inf
    for s in tqdm(range(seeds), desc="paper", disable=None):
        model = ColonyModel(scenario, seed=s)
        _watch_speeds(model, model.time_of(model.step_at(cut)), speed)
        model.run()
        result = collect(model)
        rows.append(result.summary)
        legs = _legs(result.events)
        search += legs[0]
        home += legs[1]

    def mean(key: str) -> float:
        return float(np.nanmean([r[key] for r in rows]))

    def error(key: str) -> float:
        """The standard error of the mean over runs."""
        values = np.array([r[key] for r in rows], dtype=float)
        values = values[~np.isnan(values)]
        return float(values.std(ddof=1) / np.sqrt(values.size)) if values.size > 1 else float("nan")

    survived = sum(bool(r["survived"]) for r in rows)
    low, high = wilson(survived, seeds)
    above = sum(r["mean_n_active"] >= r["mean_n_star"] for r in rows)
    dt = scenario.time.dt
    return {
        "seeds": seeds,
        "overrides": overrides,
        "survival_fraction": survived / seeds,
        "survival_wilson_95": [round(float(low), 4), round(float(high), 4)],
        "time_mean_n_active": mean("mean_n_active"),
        "time_mean_n_star": mean("mean_n_star"),
        "runs_with_n_active_at_or_above_n_star": above / seeds,
        "before_900_mean_system_energy": mean("recruitment0_before_mean_system_energy"),
        "after_900_mean_system_energy": mean("recruitment0_after_mean_system_energy"),
        "before_900_mean_n_active": mean("recruitment0_before_mean_n_active"),
        "after_900_mean_n_active": mean("recruitment0_after_mean_n_active"),
        "mean_min_system_energy": mean("min_system_energy"),
        "se_before_900_mean_system_energy": error("recruitment0_before_mean_system_energy"),
        "se_before_900_mean_n_active": error("recruitment0_before_mean_n_active"),
        "se_after_900_mean_system_energy": error("recruitment0_after_mean_system_energy"),
        "se_after_900_mean_n_active": error("recruitment0_after_mean_n_active"),
        "se_mean_min_system_energy": error("min_system_energy"),
        "before_900_active_speed": float(speed[0, 0] / (speed[0, 1] * dt)),
        "after_900_active_speed": float(speed[1, 0] / (speed[1, 1] * dt)) if speed[1, 1] else float("nan"),
        "mean_search_s": float(np.mean(search)),
        "mean_return_s": float(np.mean(home)),
        "mean_trip_s": float(np.mean(search) + np.mean(home)),
        "unresolved_steps": mean("separation_unresolved_steps"),
    }


def _overrides(items: list[str]) -> dict:
    return dict(parse_override(item) for item in items)


def _show(value) -> str:
    return str(round(value, 3)) if isinstance(value, float) else str(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario override for every run (repeatable)")
    parser.add_argument("--compare", action="append", default=[], metavar="KEY=VALUE",
                        help="also run with these overrides added, side by side (repeatable)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        print(f"paper_behaviour: --seeds must be a positive integer, got {args.seeds}", file=sys.stderr)
        return 2
    try:
        base = _overrides(args.overrides)
        configs = [base] + ([{**base, **_overrides(args.compare)}] if args.compare else [])
        colony_abm.load("paper", configs[-1])
    except ScenarioError as exc:
        print(f"paper_behaviour: {exc}", file=sys.stderr)
        return 2
    figures = [measure(args.seeds, overrides) for overrides in configs]
    for key in figures[0]:
        print(f"{key:>40}: " + "   ".join(f"{_show(f[key]):>22}" for f in figures))
    if args.json:
        args.json.write_text(json.dumps(figures if args.compare else figures[0], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
