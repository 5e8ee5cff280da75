"""Benchmark: solve time of the centralised mechanism's assignment program as N grows, by both solvers.

For N idle robots, F = N / 2 sources and m = N / 4 robots to send (positions
drawn as in the paper's arena: robots in the nest, sources in the annulus),
times ``solve_assignment`` with each solver on the same instance, in
alternation (the MILP by HiGHS through scipy.optimize.milp, the linear
assignment by scipy.optimize.linear_sum_assignment), and reports the medians
over repeats, the ratio, the program's size (N * F binary variables) and the
largest relative difference of the two optimal costs.

    python experiments/bench_milp.py --sizes 12 25 50 100 200 400 --repeats 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from colony_abm.mechanisms.assignment import SOLVERS, solve_assignment, total_cost


def instance(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """A random instance: robots in the nest, sources in the annulus, costs around 1."""
    robots = np.sqrt(rng.random(n)) * 5.0 * np.exp(2j * np.pi * rng.random(n))
    f = max(1, n // 2)
    sources = (np.sqrt(rng.random(f)) * 20 + 10) * np.exp(2j * np.pi * rng.random(f))
    return robots, sources, rng.uniform(0.8, 1.2, n), max(1, n // 4)


def timed(robots: np.ndarray, sources: np.ndarray, cost: np.ndarray, m: int, solver: str,
          loops: int) -> tuple[float, float]:
    """(milliseconds per solve, averaged over ``loops`` calls; the plan's cost)."""
    t0 = time.perf_counter()
    for _ in range(loops):
        rows, cols = solve_assignment(robots, sources, cost, m, solver=solver)
    ms = (time.perf_counter() - t0) * 1000 / loops
    return ms, total_cost(cost[:, None] * np.abs(robots[:, None] - sources[None, :]), rows, cols)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[12, 25, 50, 100, 200, 400])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1 or min(args.sizes) < 1:
        parser.error("--sizes and --repeats must be positive integers")
    rng = np.random.default_rng(0)
    solve_assignment(*instance(12, rng), solver="milp")  # imports and first-call costs, not timed
    rows = []
    print(f"{'N':>6} {'F':>5} {'m':>5} {'variables':>10} {'milp_ms':>10} {'assignment_ms':>14} "
          f"{'ratio':>8} {'max_rel_cost_diff':>18}")
    for n in args.sizes:
        times: dict[str, list[float]] = {s: [] for s in SOLVERS}
        diff = 0.0
        for _ in range(args.repeats):
            robots, sources, cost, m = instance(n, rng)
            costs = {}
            for solver in SOLVERS:
                # the fast solver is repeated so that its time is well above the clock's resolution
                ms, costs[solver] = timed(robots, sources, cost, m, solver, 20 if solver == "assignment" else 1)
                times[solver].append(ms)
            diff = max(diff, abs(costs["assignment"] - costs["milp"]) / abs(costs["milp"]))
        milp_ms, lsa_ms = statistics.median(times["milp"]), statistics.median(times["assignment"])
        row = {"N": n, "F": max(1, n // 2), "m": max(1, n // 4), "variables": n * max(1, n // 2),
               "milp_median_ms": round(milp_ms, 3), "assignment_median_ms": round(lsa_ms, 3),
               "ratio": round(milp_ms / lsa_ms, 1), "max_rel_cost_diff": diff}
        rows.append(row)
        print(f"{row['N']:>6} {row['F']:>5} {row['m']:>5} {row['variables']:>10} {row['milp_median_ms']:>10} "
              f"{row['assignment_median_ms']:>14} {row['ratio']:>8} {diff:>18.1e}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
