"""The fit's recovery study: colonies simulated at known parameters, fitted back (docs/fit.md).

For each colony, parameters are drawn (seeded) uniformly over the ranges below, the `paper`
colony is run with them, and:

- the true mechanism is fitted with its 95 % profile intervals (bias, coverage);
- every mechanism is fitted to the same record (MLE only): is the smallest AIC the true one?
- for the negative- and positive-feedback colonies, the record cut at each of LENGTHS seconds:
  does AIC put the true feedback first, negative or positive?
- every FIVE-th colony is also run at four more seeds and the five records pooled: is the
  true mechanism named from five?

One CSV row per colony is appended to OUT as it is done (a stopped study resumes where it
stopped); ``--table`` prints the summary tables from it.

    nice -n 5 python experiments/fit_recovery.py --colonies 200 --out results/fit_recovery.csv
    python experiments/fit_recovery.py --table --out results/fit_recovery.csv
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

import colony_abm
from colony_abm.fit import compare, estimate, likelihood, observations

RANGES = {  # mechanism: {fitted parameter: (low, high)}; kappa = 0.25 throughout, cost = a + 0.25
    "negative_feedback": {"lambda": (1.5, 9.0), "cost - kappa": (0.55, 0.95)},
    "positive_feedback": {"cost - kappa": (0.5, 0.9), "gamma": (0.01, 0.08), "sigma": (0.02, 0.15)},
    "positive_feedback_best_response": {"cost - kappa": (0.5, 0.9), "gamma": (0.01, 0.08), "sigma": (0.02, 0.15)},
}
SHARE = ("negative_feedback", "negative_feedback", "positive_feedback", "positive_feedback_best_response")
LENGTHS = (150.0, 300.0, 600.0, 1800.0)
FIVE = 5


def design(k: int) -> tuple[str, dict[str, float]]:
    """Colony k's mechanism (half negative, a quarter each positive game) and its true parameters."""
    name = SHARE[k % len(SHARE)]
    rng = np.random.default_rng(np.random.SeedSequence([30, k]))
    return name, {p: float(rng.uniform(lo, hi)) for p, (lo, hi) in RANGES[name].items()}


def scenario_params(name: str, truth: dict[str, float]) -> dict[str, float]:
    """The mechanism.params a colony runs with."""
    out = {"kappa": 0.25, "cost": truth["cost - kappa"] + 0.25}
    if name == "negative_feedback":
        out["lambda"] = truth["lambda"]
    else:
        out.update(gamma=truth["gamma"], sigma=truth["sigma"])
    return out


def record(name: str, truth: dict[str, float], seed: int) -> observations.Observations:
    """The decisions of one colony run at ``truth``."""
    overrides = {"mechanism.name": name, **{f"mechanism.params.{k}": v
                                           for k, v in scenario_params(name, truth).items()}}
    result = colony_abm.run("paper", seed=seed, overrides=overrides)
    return observations.from_frames(result.timeseries, result.events, result.scenario.to_dict())


def cut(obs: observations.Observations, t_max: float) -> observations.Observations:
    """The decisions up to ``t_max`` seconds."""
    keep = obs.t <= t_max
    fields = {k: getattr(obs, k)[keep] for k in ("t", "theta", "n", "n_present", "deciders", "drafts", "kind",
                                                  "robot", "record")}
    return observations.Observations(**fields, noise=obs.noise)


def colony(k: int) -> dict[str, object]:
    """Colony k's row: truth, estimates, intervals, the mechanism named from one and five runs, by length."""
    name, truth = design(k)
    row: dict[str, object] = {"colony": k, "mechanism": name}
    obs = record(name, truth, seed=1000 + k)
    if obs.deciders.sum() == 0:
        row["skipped"] = "no idle decision"
        return row
    fits = compare.compare(obs, intervals=False)
    true_fit = estimate.with_intervals(next(f for f in fits if f.rule.name == name), obs)
    row["skipped"] = ""
    for j, p in enumerate(true_fit.rule.parameters):
        key = p if p in truth else f"p{j}"
        row[f"true:{key}"] = truth.get(p, math.nan)
        row[f"est:{key}"], row[f"low:{key}"], row[f"high:{key}"] = (
            true_fit.values[j], true_fit.low[j], true_fit.high[j])
    row["named_one"] = compare.best(fits)
    row["decisions"] = int(obs.deciders.sum())
    contenders = ("negative_feedback", *compare.POSITIVE)
    full = [f for f in fits if f.rule.name in contenders]
    row[f"feedback@{LENGTHS[-1]:g}"] = likelihood.rule(compare.best(full)).feedback  # the whole record
    for length in LENGTHS[:-1]:
        part = cut(obs, length)
        if part.deciders.sum() == 0:
            row[f"feedback@{length:g}"] = ""
            continue
        named = compare.best(compare.compare(part, contenders, intervals=False))
        row[f"feedback@{length:g}"] = likelihood.rule(named).feedback
    if k % FIVE == 0:
        pooled = observations.pooled([obs] + [record(name, truth, seed=100000 + 10 * k + s) for s in range(1, FIVE)])
        row["named_five"] = compare.best(compare.compare(pooled, intervals=False))
    return row


def run_study(colonies: int, out: Path) -> None:
    """Append a row per colony not yet in ``out``."""
    done = set(pd.read_csv(out)["colony"]) if out.exists() else set()
    columns: list[str] | None = list(pd.read_csv(out, nrows=0).columns) if out.exists() else None
    for k in range(colonies):
        if k in done:
            continue
        start = time.perf_counter()
        row = colony(k)
        row["seconds"] = round(time.perf_counter() - start, 2)
        if columns is None:
            columns = _columns()
        with out.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore")
            if handle.tell() == 0:
                writer.writeheader()
            writer.writerow(row)
        print(f"colony {k} ({row['mechanism']}): {row['seconds']} s", flush=True)


def _columns() -> list[str]:
    params = sorted({p for r in RANGES.values() for p in r})
    cols = ["colony", "mechanism", "skipped", "decisions"]
    for p in params:
        cols += [f"true:{p}", f"est:{p}", f"low:{p}", f"high:{p}"]
    return cols + ["named_one", "named_five"] + [f"feedback@{x:g}" for x in LENGTHS] + ["seconds"]


def tables(out: Path) -> str:
    """The study's tables in Markdown: bias and coverage, identification, record length."""
    data = pd.read_csv(out)
    data = data[data["skipped"].isna()]
    lines = ["| mechanism | parameter | colonies | mean bias | median bias | 95 % coverage | median width |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, params in RANGES.items():
        sub = data[data["mechanism"] == name]
        for p in params:
            if f"est:{p}" not in sub or sub[f"est:{p}"].isna().all():
                continue
            err = sub[f"est:{p}"] - sub[f"true:{p}"]
            inside = (sub[f"low:{p}"] <= sub[f"true:{p}"]) & (sub[f"true:{p}"] <= sub[f"high:{p}"])
            width = sub[f"high:{p}"] - sub[f"low:{p}"]
            lines.append(f"| {name} | {p} | {err.notna().sum()} | {err.mean():+.4g} | {err.median():+.4g} | "
                         f"{inside.mean():.3f} | {width.median():.4g} |")
    lines += ["", "| true mechanism | colonies | named from one run | colonies of five | named from five |",
              "| --- | --- | --- | --- | --- |"]
    for name in RANGES:
        sub = data[data["mechanism"] == name]
        five = sub[sub["named_five"].notna()]
        lines.append(f"| {name} | {len(sub)} | {(sub['named_one'] == name).mean():.3f} | {len(five)} | "
                     f"{(five['named_five'] == name).mean():.3f} |")
    lines += ["", "| true feedback | " + " | ".join(f"{x:g} s" for x in LENGTHS) + " |",
              "| --- | " + " | ".join("---" for _ in LENGTHS) + " |"]
    for feedback, names in (("negative", ("negative_feedback",)), ("positive", compare.POSITIVE)):
        sub = data[data["mechanism"].isin(names)]
        rates = [(sub[f"feedback@{x:g}"] == feedback).mean() for x in LENGTHS]
        lines.append(f"| {feedback} ({len(sub)} colonies) | " + " | ".join(f"{r:.3f}" for r in rates) + " |")
    lines.append("")
    lines.append(f"median seconds per colony: {data['seconds'].median():.2f}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--colonies", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path("results/fit_recovery.csv"))
    parser.add_argument("--table", action="store_true", help="print the tables from --out")
    args = parser.parse_args()
    if args.table:
        print(tables(args.out))
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    run_study(args.colonies, args.out)
    print(tables(args.out))


if __name__ == "__main__":
    main()
