"""The mean-field model against the agents (docs/theory.md, "The mean-field model").

For each scenario below and every decentralised mechanism:

- active robots: the model's time-mean of searching + returning robots over
  600-1800 s of the intact colony (nobody removed) against the agents' mean of
  ``mean n_active`` over the same window, over seeds 0..S-1 (runs that failed
  before 600 s are left out and counted);
- tolerance: the model's (the largest count removed at the scenario's removal
  time, choice random, after which the map survives to the horizon; and
  ``sustained``, after which it goes on surviving) against the
  agents': for counts 0, 1, ... removed at that time on the same seeds 0..S-1
  (common random numbers across counts), the largest count whose survival
  Wilson 95 % lower bound is >= 0.8. Counts are scanned upward and the scan
  stops after two consecutive counts below that bound (survival falls with
  the count; the stop is stated in the table as ``scanned``).

A label that only sets mechanism parameters (kappa, gamma) is run for the
mechanisms that have them. The agents' side of each (scenario, mechanism)
row is appended to ``OUT/rows.jsonl`` as it is done (one line, flushed), and
a rerun skips the rows it holds: the job is resumable. The model's side is
computed afresh at the end (a second at most a row); the table goes to
``OUT/table.csv``, the agents' survival per count to ``OUT/survival.csv``.

    nice -n 5 python experiments/meanfield_validation.py --seeds 40 --out results/meanfield-validation
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from colony_abm.config import Scenario, load
from colony_abm.core.model import ColonyModel
from colony_abm.mechanisms import registry
from colony_abm.runs.simulation import collect
from colony_abm.stats.proportions import wilson
from colony_abm.theory import meanfield

SCENARIOS: dict[str, dict] = {
    "paper": {},
    "kappa=0": {"kappa": 0.0},
    "gamma=0.1": {"gamma": 0.1},
    "source energy 3": {"sources.energy": 3.0},
    "trickle loss 0.12": {"energy.trickle_loss": 0.12},
    "N=24, R=40": {"robots.count": 24, "arena.radius": 40.0},
}
SURVIVAL_BOUND = 0.8
WINDOW = meanfield.MEAN_WINDOW


def decentralised() -> list[str]:
    """The registered single-task decentralised mechanisms."""
    return [name for name in registry.names() if registry.get(name).kind == "decentralised"]


def scenario(label: str, mechanism: str) -> Scenario:
    """``paper`` with the label's scenario keys, ``mechanism`` with its defaults and the label's parameters it has."""
    keys = {k: v for k, v in SCENARIOS[label].items() if "." in k}
    params = {k: v for k, v in SCENARIOS[label].items() if "." not in k and k in registry.parameters(mechanism)}
    return load("paper", {"mechanism.name": mechanism, **keys}).replace(
        {f"mechanism.params.{k}": v for k, v in params.items()})


def applies(label: str, mechanism: str) -> bool:
    """False where the label only sets parameters the mechanism does not have (its row would be paper's)."""
    keys = SCENARIOS[label]
    return not keys or any("." in k or k in registry.parameters(mechanism) for k in keys)


def agents_active(s: Scenario, seeds: int) -> tuple[float, int]:
    """Mean over the intact runs of their mean active robots in WINDOW, and the runs that failed before it."""
    s = meanfield.intact(s).replace({"recording.snapshots": []})
    means, early = [], 0
    for seed in range(seeds):
        model = ColonyModel(s, seed=seed)
        model.run()
        ts = collect(model).timeseries
        rows = ts[(ts.t >= WINDOW[0]) & (ts.t <= WINDOW[1])]
        if len(rows) == 0:
            early += 1
            continue
        means.append(float(rows.n_active.mean()))
    return (float(np.mean(means)) if means else math.nan), early


def survived(s: Scenario, count: int, seed: int) -> bool:
    """Whether the agents survive ``count`` robots removed (random) at the scenario's removal time."""
    time_, _ = meanfield.removal_event(s)
    run = s.replace({"human.recruitments": [{"time": time_, "count": count, "choice": "random"}],
                     "recording.timeseries": False, "recording.snapshots": []})
    model = ColonyModel(run, seed=seed)
    model.run()
    return model.failure_time is None


def agents_tolerance(s: Scenario, seeds: int) -> tuple[int, int, list[dict]]:
    """(tolerance, counts scanned, survival rows) by the rule of the module docstring."""
    best, below, rows = -1, 0, []
    for count in range(s.robots.count + 1):
        alive = sum(survived(s, count, seed) for seed in range(seeds))
        low, high = wilson(alive, seeds)
        rows.append({"count": count, "survived": alive, "runs": seeds, "low": low, "high": high})
        if low >= SURVIVAL_BOUND:
            best, below = count, 0
        else:
            below += 1
            if below == 2:
                break
    return best, len(rows), rows


def agents(label: str, mechanism: str, seeds: int) -> tuple[dict, list[dict]]:
    """The agents' side of a row (kept in rows.jsonl), and their survival per count."""
    s = scenario(label, mechanism)
    started = time.perf_counter()
    measured, early = agents_active(s, seeds)
    tol, scanned, survival = agents_tolerance(s, seeds)
    out = {"scenario": label, "mechanism": mechanism, "seeds": seeds, "agents_active": measured,
           "intact_failed_before_600": early, "agents_tolerance": tol, "counts_scanned": scanned,
           "agent_seconds": time.perf_counter() - started}
    return out, [{"scenario": label, "mechanism": mechanism, **r} for r in survival]


def predicted(label: str, mechanism: str) -> dict:
    """The model's side of a row, computed afresh (milliseconds to a second)."""
    s = scenario(label, mechanism)
    started = time.perf_counter()
    mf = meanfield.model(meanfield.intact(s))
    active = meanfield.simulate(mf, removals=[]).mean_active()
    table = meanfield.survival_by_count(meanfield.model(s, measured=mf.rates))
    return {"predicted_active": active, "predicted_tolerance": meanfield.tolerance(mf, table=table),
            "predicted_sustained": meanfield.tolerance(mf, True, table),
            "model_seconds": time.perf_counter() - started}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="agent seeds per count (the table: 40)")
    parser.add_argument("--out", type=Path, default=Path("results/meanfield-validation"))
    parser.add_argument("--scenarios", nargs="*", default=list(SCENARIOS), choices=list(SCENARIOS))
    parser.add_argument("--mechanisms", nargs="*", default=None)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    done_file = args.out / "rows.jsonl"
    done = [json.loads(line) for line in done_file.read_text().splitlines()] if done_file.exists() else []
    have = {(d["scenario"], d["mechanism"], d["seeds"]) for d in done}
    survival_file = args.out / "survival.csv"
    for label in args.scenarios:
        for mechanism in args.mechanisms or decentralised():
            if (label, mechanism, args.seeds) in have or not applies(label, mechanism):
                continue
            out, survival = agents(label, mechanism, args.seeds)
            with survival_file.open("a") as f:
                pd.DataFrame(survival).to_csv(f, header=f.tell() == 0, index=False)
            with done_file.open("a") as f:
                f.write(json.dumps(out) + "\n")
            print(json.dumps(out), flush=True)
    rows = [json.loads(line) for line in done_file.read_text().splitlines()]
    table = pd.DataFrame([{**r, **predicted(r["scenario"], r["mechanism"])} for r in rows if r["seeds"] == args.seeds])
    table["relative_error"] = (table.predicted_active - table.agents_active) / table.agents_active
    table.to_csv(args.out / "table.csv", index=False)
    print(table[["scenario", "mechanism", "predicted_active", "agents_active", "relative_error",
                 "predicted_tolerance", "predicted_sustained", "agents_tolerance", "intact_failed_before_600",
                 "model_seconds"]]
          .to_string(index=False, float_format="%.3f"))


if __name__ == "__main__":
    main()
