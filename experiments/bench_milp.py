"""Benchmark: solve time of the centralised mechanism's integer program as N grows.

For N idle robots, F = N / 2 sources and m = N / 4 robots to send (positions
drawn as in the paper's arena: robots in the nest, sources in the annulus),
times ``solve_assignment`` (HiGHS through scipy.optimize.milp) and reports
the median over repeats, with the program's size (N * F binary variables).

    python experiments/bench_milp.py --sizes 12 50 100 200 400 --repeats 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from colony_abm.mechanisms.centralised import solve_assignment


def instance(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """A random instance: robots in the nest, sources in the annulus, costs around 1."""
    robots = np.sqrt(rng.random(n)) * 5.0 * np.exp(2j * np.pi * rng.random(n))
    f = max(1, n // 2)
    sources = (np.sqrt(rng.random(f)) * 20 + 10) * np.exp(2j * np.pi * rng.random(f))
    return robots, sources, rng.uniform(0.8, 1.2, n), max(1, n // 4)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[12, 25, 50, 100, 200, 400])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1 or min(args.sizes) < 1:
        parser.error("--sizes and --repeats must be positive integers")
    rng = np.random.default_rng(0)
    rows = []
    print(f"{'N':>6} {'F':>5} {'m':>5} {'variables':>10} {'median_ms':>10} {'max_ms':>9}")
    for n in args.sizes:
        times = []
        for _ in range(args.repeats):
            robots, sources, cost, m = instance(n, rng)
            t0 = time.perf_counter()
            solve_assignment(robots, sources, cost, m)
            times.append((time.perf_counter() - t0) * 1000)
        row = {"N": n, "F": max(1, n // 2), "m": max(1, n // 4), "variables": n * max(1, n // 2),
               "median_ms": round(statistics.median(times), 2), "max_ms": round(max(times), 2)}
        rows.append(row)
        print(f"{row['N']:>6} {row['F']:>5} {row['m']:>5} {row['variables']:>10} "
              f"{row['median_ms']:>10} {row['max_ms']:>9}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
