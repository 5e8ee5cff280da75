"""Benchmark: wall time of one `paper` replicate, data recording on, on one core.

Each repetition builds the model, runs 1800 s (1800 steps, the human at
t = 899.5 s) and summarises it, exactly what ``colony_abm.run("paper", seed=...)``
does; ``--tables`` also reads the result's two DataFrames (which a run builds
when they are first read, as checkouts before 2026-12-24 built them always).
``--cpu`` times the process's CPU time instead of the wall clock (on a shared
machine, less of the other processes' load).
The compiled kernels are
warmed up first (their one-off compilation is reported separately). Prints
the median, quartiles and extremes; ``--json PATH`` also writes them.

``--set KEY=VALUE`` changes the scenario (repeatable, as for ``colony-abm
run``). ``--compare KEY=VALUE`` (repeatable) adds a second variant, the
scenario with those settings as well: the two are then timed side by side,
replicate by replicate in alternation (same seeds, same minutes of the
host), and the ratio of their medians is reported.

``--against PATH`` times another checkout of colony_abm (a worktree of an
older commit, say) side by side with this one: a second interpreter (this
one's executable, ``PYTHONPATH=PATH``) serves the same replicates, and the
two alternate seed by seed, each pinned to the same core, so that both see
the same minutes of the host. The report gives both medians ("this" and
"against") and their ratio, against / this (above 1: this checkout is
faster). The served checkout needs only ``colony_abm.load`` and
``colony_abm.run``; ``--set`` applies to both.

    python experiments/bench_paper.py --repeats 50
    python experiments/bench_paper.py --repeats 30 --set mechanism.name=centralised \
        --set mechanism.params.solver=milp --compare mechanism.params.solver=assignment
    python experiments/bench_paper.py --repeats 40 --against /tmp/old47
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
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


def _parse_override(item: str) -> tuple[str, Any]:
    """KEY=VALUE as the checkout being timed parses it (older checkouts keep it in colony_abm.scenario)."""
    try:
        from colony_abm.config import parse_override
    except ImportError:  # a checkout before the layered layout
        from colony_abm.scenario import parse_override  # type: ignore[no-redef]
    return parse_override(item)


def replicate(colony_abm: Any, scenario: Any, seed: int, tables: bool, cpu: bool = False) -> float:
    """The milliseconds of one replicate (its two tables read too, if ``tables``; CPU time, if ``cpu``)."""
    clock = time.process_time if cpu else time.perf_counter
    t0 = clock()
    result = colony_abm.run(scenario, seed=seed)
    if tables:
        _ = result.timeseries, result.events
    return (clock() - t0) * 1000


def serve(overrides: list[str], tables: bool, cpu: bool) -> int:
    """The served side of ``--against``: warm up, then time one replicate per seed read from stdin."""
    import colony_abm

    scenario = colony_abm.load("paper", dict(_parse_override(item) for item in overrides))
    colony_abm.run(scenario, seed=0)
    print(f"ready {colony_abm.__file__}", flush=True)
    for line in sys.stdin:
        print(replicate(colony_abm, scenario, int(line), tables, cpu), flush=True)
    return 0


def _served(path: Path, overrides: list[str], tables: bool, cpu: bool) -> subprocess.Popen:
    """A second interpreter serving replicates of the checkout at ``path`` (see ``--against``)."""
    env = dict(os.environ, PYTHONPATH=str(path.resolve()))
    command = [sys.executable, str(Path(__file__).resolve()), "--serve"]
    command += (["--tables"] if tables else []) + (["--cpu"] if cpu else [])
    for item in overrides:
        command += ["--set", item]
    child = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
                             cwd=str(path.resolve()))
    assert child.stdout is not None
    ready = child.stdout.readline().split()
    if not ready or ready[0] != "ready":
        raise SystemExit(f"--against {path}: the served checkout did not start")
    if not Path(ready[1]).resolve().is_relative_to(path.resolve()):
        raise SystemExit(f"--against {path}: the served interpreter imported {ready[1]}")
    return child


def _ask(child: subprocess.Popen, seed: int) -> float:
    """One replicate of the served checkout: its milliseconds."""
    assert child.stdin is not None and child.stdout is not None
    child.stdin.write(f"{seed}\n")
    child.stdin.flush()
    return float(child.stdout.readline())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--compare", action="append", default=[], metavar="KEY=VALUE",
                        help="a second variant, timed in alternation with the first")
    parser.add_argument("--against", type=Path, default=None, metavar="PATH",
                        help="another checkout of colony_abm, timed in alternation with this one")
    parser.add_argument("--tables", action="store_true", help="read the result's two tables in each replicate")
    parser.add_argument("--cpu", action="store_true", help="time the process's CPU time, not the wall clock")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.serve:
        return serve(args.overrides, args.tables, args.cpu)
    if args.repeats < 1:
        parser.error("--repeats must be a positive integer")
    if args.against is not None and args.compare:
        parser.error("--against and --compare: one at a time")
    if args.against is not None and not (args.against / "colony_abm" / "__init__.py").is_file():
        parser.error(f"--against: no colony_abm package in {args.against}")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core (a served child inherits it)

    start = time.perf_counter()
    import colony_abm

    base = dict(_parse_override(item) for item in args.overrides)
    variants = {"base": colony_abm.load("paper", base)}
    if args.compare:
        variants["compare"] = colony_abm.load("paper", base | dict(_parse_override(i) for i in args.compare))
    for scenario in variants.values():
        colony_abm.run(scenario, seed=0)
    warmup = time.perf_counter() - start
    child = _served(args.against, args.overrides, args.tables, args.cpu) if args.against is not None else None
    times: dict[str, list[float]] = {name: [] for name in variants}
    times["against"] = []
    for seed in range(args.repeats):
        for name, scenario in variants.items():
            times[name].append(replicate(colony_abm, scenario, seed, args.tables, args.cpu))
        if child is not None:
            times["against"].append(_ask(child, seed))
    if child is not None:
        assert child.stdin is not None
        child.stdin.close()
        child.wait()
    report: dict[str, Any] = {"benchmark": "paper replicate, recording on, one core", "repeats": args.repeats,
                              "set": args.overrides, "tables": args.tables, "cpu": args.cpu}
    if args.compare:
        report |= {"compare": args.compare, "base": summary(times["base"]),
                   "variant": summary(times["compare"]),
                   "ratio_of_medians": round(statistics.median(times["base"])
                                             / statistics.median(times["compare"]), 2)}
    elif child is not None:
        report |= {"against": str(args.against), "this": summary(times["base"]),
                   "served": summary(times["against"]),
                   "speedup": round(statistics.median(times["against"]) / statistics.median(times["base"]), 2)}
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
