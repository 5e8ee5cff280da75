"""Benchmark: wall time of one `paper` replicate, data recording on, on one core.

Each repetition builds the model, runs 1800 s (1800 steps, the human at
t = 899.5 s) and turns the records into the two DataFrames, exactly what
``colony_abm.run("paper", seed=...)`` does. The compiled kernels are
warmed up first (their one-off compilation is reported separately). Prints
the median, quartiles and extremes; ``--json PATH`` also writes them.

``--set KEY=VALUE`` changes the scenario (repeatable, as for ``colony-abm
run``). ``--compare KEY=VALUE`` (repeatable) adds a second variant, the
scenario with those settings as well: the two are then timed side by side,
replicate by replicate in alternation (same seeds, same minutes of the
host), and the ratio of their medians is reported.

    python experiments/bench_paper.py --repeats 50
    python experiments/bench_paper.py --repeats 30 --set mechanism.name=centralised \
        --set mechanism.params.solver=milp --compare mechanism.params.solver=assignment
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

BUDGET_MS = 40.0


def summary(times: list[float]) -> dict[str, Any]:
    """Median, quartiles and extremes of a list of milliseconds."""
    q1, median, q3 = statistics.quantiles(times, n=4) if len(times) > 1 else (times[0],) * 3
    return {"median_ms": round(median, 2), "q1_ms": round(q1, 2), "q3_ms": round(q3, 2),
            "min_ms": round(min(times), 2), "max_ms": round(max(times), 2)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--compare", action="append", default=[], metavar="KEY=VALUE",
                        help="a second variant, timed in alternation with the first")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be a positive integer")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core

    start = time.perf_counter()
    import colony_abm
    from colony_abm.config import parse_override

    base = dict(parse_override(item) for item in args.overrides)
    variants = {"base": colony_abm.load("paper", base)}
    if args.compare:
        variants["compare"] = colony_abm.load("paper", base | dict(parse_override(i) for i in args.compare))
    for scenario in variants.values():
        colony_abm.run(scenario, seed=0)
    warmup = time.perf_counter() - start
    times: dict[str, list[float]] = {name: [] for name in variants}
    for seed in range(args.repeats):
        for name, scenario in variants.items():
            t0 = time.perf_counter()
            colony_abm.run(scenario, seed=seed)
            times[name].append((time.perf_counter() - t0) * 1000)
    report: dict[str, Any] = {"benchmark": "paper replicate, recording on, one core", "repeats": args.repeats,
                              "set": args.overrides}
    if args.compare:
        report |= {"compare": args.compare, "base": summary(times["base"]),
                   "variant": summary(times["compare"]),
                   "ratio_of_medians": round(statistics.median(times["base"])
                                             / statistics.median(times["compare"]), 2)}
    else:
        report |= summary(times["base"])
        report |= {"budget_ms": BUDGET_MS, "within_budget": statistics.median(times["base"]) <= BUDGET_MS}
    report |= {"import_and_first_run_s": round(warmup, 2), "python": sys.version.split()[0]}
    for key, value in report.items():
        print(f"{key:>24}: {value}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
