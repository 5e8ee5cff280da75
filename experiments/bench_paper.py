"""Benchmark: wall time of one `paper` replicate, data recording on, on one core.

Each repetition builds the model, runs 1800 s (1800 steps, the human at
t = 899.5 s) and turns the records into the two DataFrames, exactly what
``colony_abm.run("paper", seed=...)`` does. The compiled kernels are
warmed up first (their one-off compilation is reported separately). Prints
the median, quartiles and extremes; ``--json PATH`` also writes them.
``--set KEY=VALUE`` overrides the scenario; ``--compare KEY=VALUE`` times a
second configuration too, alternating the two run by run (same seeds, same
minutes, so a busy machine slows both alike), and prints the ratio of medians.

    python experiments/bench_paper.py --repeats 50 --compare safety.filter=overlap
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

BUDGET_MS = 40.0


def _figures(times: list[float]) -> dict:
    q1, median, q3 = statistics.quantiles(times, n=4) if len(times) > 1 else (times[0],) * 3
    return {"median_ms": round(median, 2), "q1_ms": round(q1, 2), "q3_ms": round(q3, 2),
            "min_ms": round(min(times), 2), "max_ms": round(max(times), 2)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--compare", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be a positive integer")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core

    start = time.perf_counter()
    import colony_abm
    from colony_abm.scenario import parse_override

    base = dict(parse_override(item) for item in args.overrides)
    configs = [base] + ([{**base, **dict(parse_override(item) for item in args.compare)}] if args.compare else [])
    scenarios = [colony_abm.load("paper", overrides) for overrides in configs]
    for scenario in scenarios:
        colony_abm.run(scenario, seed=0)
    warmup = time.perf_counter() - start
    times: list[list[float]] = [[] for _ in scenarios]
    for seed in range(args.repeats):
        for scenario, kept in zip(scenarios, times, strict=True):
            t0 = time.perf_counter()
            colony_abm.run(scenario, seed=seed)
            kept.append((time.perf_counter() - t0) * 1000)
    report = {"benchmark": "paper replicate, recording on, one core", "repeats": args.repeats,
              "overrides": configs[0], **_figures(times[0]), "budget_ms": BUDGET_MS,
              "within_budget": statistics.median(times[0]) <= BUDGET_MS}
    if args.compare:
        report["compare"] = {"overrides": configs[1], **_figures(times[1])}
        report["median_ratio"] = round(statistics.median(times[0]) / statistics.median(times[1]), 3)
    report.update({"import_and_first_run_s": round(warmup, 2), "python": sys.version.split()[0]})
    for key, value in report.items():
        print(f"{key:>24}: {value}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
