"""Benchmark: time per robot-step of scaled colonies (N = 100, 1,000, 10,000) on one core.

Every measurement runs in a fresh process pinned to one core, so its peak
resident memory (VmHWM) is its own. A timed run builds ``paper@N``
(:mod:`colony_abm.config.scaling`), runs it over a fixed simulated time and turns the
records into DataFrames; the compiled kernels are warmed up first, and the
summary's capacity limit (simulated once per world and process, see
colony_abm.theory.regimes.capacity) is computed before the clock starts. The
summary's regime (colony_abm.theory.regimes.regime_for, once per scenario and
mechanism) is timed with the run: ``collect_seconds`` in the JSON records is
the summary's share (at N = 100 most of the time: docs/performance.md). Each size is
timed ``--repeats`` times (seeds 0, 1, ...) and the median is reported; the ratio
column is the median cost per robot-step over that of the smallest size.

Workloads (``--workload``):

- ``paper``: ``paper@N`` as it is. Its negative-feedback mechanism aims at a
  handful of foragers whatever N, so a large colony runs down until theta
  reaches c_a - kappa, then every robot forages at once; at N >= 1,000 it
  fails some 400 s in, so the default horizon is 300 s;
- ``busy``: ``paper@N`` with kappa = c_a (foraging strictly dominant: every
  idle robot forages at once) and the store full at the start (with half of
  it, N = 10,000 seed 0 fails at t = 399 s). Every robot moves every step and
  the traffic through the nest's edge is the heaviest the model makes.

``--checked`` adds, per size, one untimed run with every timeseries row that
checks each step the safety invariants (largest overlap <= safety.tolerance,
nobody farther than R - r) and at the end the energy accounting (see
:func:`energy_errors`). ``--memory`` runs N = 10,000 ``busy`` for 1,800 s with
``recording.every = 10`` and reports its time and peak memory.

Each record carries hashes of the run's final positions and of its tables, so that
``--json`` outputs of two commits (``PYTHONPATH`` at the other tree) show whether their
runs were identical.

``--set KEY=VALUE`` overrides every scaled scenario (``--set safety.filter=overlap``
times the overlap projection instead of the CBF filter). ``--scenario BASE``
scales another base (``paper_two_tasks``: ``paper_two_tasks@N``, the survey's
cells growing with N); ``busy`` is defined for ``paper`` only.

    python experiments/bench_scaling.py --repeats 3 --checked --memory --json out.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

BUDGET_US = 1.0  # per robot-step at N = 10,000
RATIO_BUDGET = 3.0  # cost per robot-step at 10,000 over that at 100
MEMORY_BUDGET_MB = 2048.0


def scenario(n: int, horizon: float, workload: str, every: int, extra: dict | None = None, base: str = "paper"):
    """The scaled scenario of one measurement, ``base@n`` (``extra``: the user's overrides)."""
    import colony_abm

    overrides = {"time.horizon": horizon, "time.steps": round(horizon) + 1, "recording.every": every,
                 **(extra or {})}
    if workload == "busy":
        scaled = colony_abm.load(f"paper@{n}")
        overrides["mechanism.params.kappa"] = scaled.mechanism.params["cost"]
        overrides["energy.initial"] = scaled.energy.capacity
    return colony_abm.load(f"{base}@{n}", overrides)


def peak_rss_mb() -> float:
    """This process's peak resident memory (VmHWM), MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def energy_errors(model, result) -> dict[str, float]:
    """How far the run's books are from balancing (all should be ~1e-9 or less).

    - motion: cost per metre x metres moved = deficits delivered + deficits carried
      away by recruited robots + deficits of the robots present;
    - total: the timeseries' robot deficit = the sum of the present robots' deficits;
    - colony (needs every row): J replayed from J(0), the trickle loss and the
      delivery events equals the recorded J at every step.
    """
    import numpy as np

    s = model.scenario
    ev = result.events
    delivered = ev[ev["kind"] == "delivery"]
    carried = ev.loc[ev["kind"] == "recruit", "amount"].sum()
    spent = s.robots.cost_per_metre * model.swarm.distance.sum()
    present = model.swarm.state != 3
    books = (s.sources.energy - delivered["amount"]).sum() + carried + model.swarm.deficit[present].sum()
    out = {"motion": abs(spent - books) / max(1.0, spent),
           "total": abs(model.deficit_total - model.swarm.deficit[present].sum()) / max(1.0, spent)}
    ts = result.timeseries
    if s.recording.every == 1 and len(ts):
        by_t = delivered.groupby("t")["amount"].apply(list).to_dict()
        level, worst = s.energy.initial, 0.0
        for t, recorded in zip(ts["t"].to_numpy()[1:], ts["colony_energy"].to_numpy()[1:], strict=True):
            for brought in by_t.get(t, []):
                level = min(s.energy.capacity, level + brought)
            level -= s.energy.trickle_loss * s.time.dt
            worst = max(worst, abs(level - recorded))
        out["colony"] = worst / s.energy.capacity
    return {k: float(np.float64(v)) for k, v in out.items()}


def worker(n: int, horizon: float, workload: str, every: int, seed: int, checked: bool,
           extra: dict | None = None, base: str = "paper") -> dict:
    """One measurement in this process; returns its record."""
    import colony_abm
    from colony_abm.core.model import ColonyModel
    from colony_abm.runs.simulation import collect
    from colony_abm.theory import regimes as theory

    colony_abm.run(scenario(100, 20.0, workload, 1, extra, base), seed=0)  # compile (or load) the kernels
    sc = scenario(n, horizon, workload, every, extra, base)
    c0 = time.perf_counter()
    if len(sc.tasks.names) == 1:  # a colony of several tasks has no one-task theory in its summary
        theory.capacity(sc)  # the summary's capacity limit: simulated once per world and process, timed apart
    capacity_seconds = time.perf_counter() - c0
    model = ColonyModel(sc, seed=seed)
    checks = {"max_overlap": 0.0, "max_radius": 0.0}
    if checked:
        _watch_invariants(model, checks)
    t0 = time.perf_counter()
    model.run()
    t1 = time.perf_counter()
    result = collect(model)
    seconds = time.perf_counter() - t0
    steps = round(model.t_end / model.dt)
    from run_hashes import table_hash

    record = {
        "n": n, "scenario": sc.name, "workload": workload, "seed": seed, "horizon": horizon, "steps": steps,
        "t_end": model.t_end, "survived": result.survived, "seconds": seconds,
        "us_per_robot_step": seconds / (n * steps) * 1e6, "peak_rss_mb": peak_rss_mb(),
        "events": len(result.events), "deliveries": result.summary["deliveries"],
        "unresolved_steps": model.unresolved_steps, "capacity_seconds": capacity_seconds,
        "collect_seconds": seconds - (t1 - t0),
        # what the run did, to compare commits (two trees' JSON outputs): the final positions' bytes, the tables
        "positions_sha256": hashlib.sha256(model.swarm.z.tobytes()).hexdigest(),
        "tables_sha256": table_hash(result.timeseries) + table_hash(result.events),
    }
    if checked:
        limit = sc.arena.radius - sc.robots.radius
        record.update(checks, tolerance=sc.safety.tolerance, limit=limit,
                      energy_errors=energy_errors(model, result))
    return record


def _watch_invariants(model, checks: dict) -> None:
    import numpy as np

    from colony_abm.core.clock.processes import SAMPLE, At
    from colony_abm.core.motion.separation import MOVABLE, max_overlap_indexed

    def process():
        for k in range(model.n_steps):
            yield At(model.env, model.time_of(k), SAMPLE)
            role = model.role
            radius = model.scenario.robots.radius
            checks["max_overlap"] = max(checks["max_overlap"],
                                        float(max_overlap_indexed(model.swarm.z, role, radius)))
            moving = model.swarm.z[role == MOVABLE]
            if moving.size:
                checks["max_radius"] = max(checks["max_radius"], float(np.abs(moving).max()))

    model.env.process(process())


def measure(n: int, horizon: float, workload: str, every: int, seed: int, checked: bool = False,
            extra: dict | None = None, base: str = "paper") -> dict:
    """Run :func:`worker` in a fresh process pinned to one core."""
    cmd = [sys.executable, __file__, "--worker",
           json.dumps([n, horizon, workload, every, seed, checked, extra, base])]
    core = {min(os.sched_getaffinity(0))} if hasattr(os, "sched_getaffinity") else None
    out = subprocess.run(cmd, capture_output=True, text=True, check=True,
                         preexec_fn=(lambda: os.sched_setaffinity(0, core)) if core else None)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--workload", choices=("paper", "busy"), default="paper")
    parser.add_argument("--scenario", default="paper", help="the base scaled to each size (BASE@N)")
    parser.add_argument("--horizon", type=float, default=None,
                        help="simulated seconds (default: 300 for paper, 1800 for busy)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--checked", action="store_true", help="also check the invariants, per size")
    parser.add_argument("--memory", action="store_true", help="also N = 10,000 busy, 1,800 s, every = 10")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario override for every size (repeatable)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(*json.loads(args.worker))))
        return 0
    if args.repeats < 1 or min(args.sizes) < 1:
        parser.error("--repeats and --sizes must be positive integers")
    if args.workload == "busy" and args.scenario != "paper":
        parser.error(f"--workload busy: defined for --scenario paper only, got {args.scenario!r}")
    from colony_abm.config import parse_override

    extra = dict(parse_override(item) for item in args.overrides)
    horizon = args.horizon or (300.0 if args.workload == "paper" else 1800.0)
    report = {"scenario": args.scenario, "workload": args.workload, "horizon": horizon, "repeats": args.repeats,
              "sizes": [], "overrides": extra, "python": sys.version.split()[0]}
    print(f"{args.scenario}@N, workload {args.workload}, {horizon:g} simulated s, median of {args.repeats}, one core"
          + (f", {extra}" if extra else ""))
    print(f"{'N':>7} {'steps':>6} {'seconds':>8} {'us/robot-step':>14} {'ratio':>6} {'peak RSS MB':>12}"
          f" {'t_end':>7} {'unresolved':>10}")
    base = None
    for n in args.sizes:
        runs = [measure(n, horizon, args.workload, 1, seed, extra=extra, base=args.scenario)
                for seed in range(args.repeats)]
        median = statistics.median(r["us_per_robot_step"] for r in runs)
        base = base or median
        row = {"n": n, "steps": runs[0]["steps"],
               "median_seconds": statistics.median(r["seconds"] for r in runs),
               "median_us_per_robot_step": median, "ratio": median / base,
               "peak_rss_mb": max(r["peak_rss_mb"] for r in runs), "runs": runs}
        print(f"{n:>7} {row['steps']:>6} {row['median_seconds']:>8.2f} {median:>14.3f} {row['ratio']:>6.2f}"
              f" {row['peak_rss_mb']:>12.0f} {runs[0]['t_end']:>7.0f}"
              f" {max(r['unresolved_steps'] for r in runs):>10}")
        if args.checked:
            row["checked"] = measure(n, horizon, args.workload, 1, 0, checked=True, extra=extra, base=args.scenario)
            c = row["checked"]
            print(f"{'':>7} checked: max overlap {c['max_overlap']:.2e} m (tolerance {c['tolerance']:g}), "
                  f"max radius {c['max_radius']:.3f} m (limit {c['limit']:.3f}), energy books "
                  + ", ".join(f"{k} {v:.1e}" for k, v in c["energy_errors"].items()))
        report["sizes"].append(row)
    largest = report["sizes"][-1]
    report["within_budget"] = bool(largest["median_us_per_robot_step"] <= BUDGET_US
                                   and largest["ratio"] <= RATIO_BUDGET)
    print(f"budget at N = {largest['n']}: <= {BUDGET_US} us per robot-step and ratio <= {RATIO_BUDGET}: "
          f"{'met' if report['within_budget'] else 'NOT met'}")
    if args.memory:
        m = measure(10000, 1800.0, "busy", 10, 0, extra=extra)
        report["memory"] = m
        print(f"memory: N = 10,000 busy, 1,800 s, every = 10: {m['seconds']:.0f} s, "
              f"{m['us_per_robot_step']:.2f} us per robot-step, peak RSS {m['peak_rss_mb']:.0f} MB "
              f"(budget {MEMORY_BUDGET_MB:.0f}), {m['events']} events, t_end {m['t_end']:.0f}, "
              f"{m['unresolved_steps']} steps with the separation unresolved")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
