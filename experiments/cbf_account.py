"""Benchmark: the CBF filter's work in a crowd, robot-step by robot-step (issue 28, item 2).

Why a robot-step of ``paper@10000`` costs more than one of ``paper@100``, measured in three parts:

1. *Where the run's time goes*: the CPU time of ``paper@N`` run to ``--split`` seconds and to 300 s
   (one process, the kernels warmed up; medians of ``--repeats`` rounds, the three runs in turn),
   per robot-step before and after the split, against ``paper@100`` over its 300 s. In
   ``paper@10000`` every robot forages at once from about t = 251 s (the jam at the nest: see docs/performance.md).
2. *The programs* (each moving robot's 2-D problem, on the captured inputs of the filter at the
   steps ``--steps`` of ``paper@10000`` and every step of ``paper@100``, positions of the step's
   start): the constraints that can bind for |u| <= |a| (the whole problem), those the lens files,
   those violated on the incremental solver's way, the bound evaluations they cost (each
   violation's pass over the constraints before it), and those active at the answer.
3. *The solver against the work its constraints need*: the filter's solver timed on those problems
   against a floor that makes the same passes with only their arithmetic (a dot product per
   constraint; per violation two dot products, a division and a min or max per earlier constraint;
   no tolerances, no parallel test, no guard), CPU time, medians of ``--repeats``.

    python experiments/cbf_account.py --json account.json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np
from numba import njit

import colony_abm
from colony_abm.core.model import ColonyModel
from colony_abm.core.motion import barrier, kinematics, spatial
from colony_abm.core.motion.separation import ABSENT, MOVABLE


def scenario(n: int, horizon: float):
    """``paper@n`` over ``horizon`` seconds, every step recorded."""
    return colony_abm.load(f"paper@{n}", {"time.horizon": horizon, "time.steps": round(horizon) + 1,
                                          "recording.every": 1})


def run_cpu(n: int, horizon: float) -> float:
    """CPU seconds of ``ColonyModel.run`` of ``paper@n`` to ``horizon`` (seed 0)."""
    model = ColonyModel(scenario(n, horizon), seed=0)
    start = time.process_time()
    model.run()
    return time.process_time() - start


def capture(n: int, steps: set[int]) -> tuple[np.ndarray, list[dict]]:
    """The filter's inputs (start positions, wanted displacements, roles, speeds) at the given steps."""
    spec = scenario(n, 300.0)
    model = ColonyModel(spec, seed=0)
    swarm, taken, k = model.swarm, [], 0
    while model.running and k < max(steps):
        model.step()
        k += 1
        if k in steps:
            taken.append({"z": swarm.points[3].copy(), "want": swarm.points[2].copy(),
                          "role": swarm.role.copy(), "speed": swarm.max_speed.copy()})
    return kinematics.constants(spec, model.dt), taken


@njit(cache=False)
def _floor(a, normals, rhs, m, tally):
    """The incremental solver's passes with only their arithmetic; tally violations and bound evaluations."""
    u = a
    for k in range(m):
        n = normals[k]
        if n.real * u.real + n.imag * u.imag <= rhs[k]:
            continue
        tally[0] += 1
        tally[1] += k
        nn = n.real * n.real + n.imag * n.imag
        p0 = a - (((n.real * a.real + n.imag * a.imag) - rhs[k]) / nn) * n
        w = complex(-n.imag, n.real) / math.sqrt(nn)
        lo, hi = -np.inf, np.inf
        for q in range(k):
            nq = normals[q]
            s = nq.real * w.real + nq.imag * w.imag
            x = (rhs[q] - (nq.real * p0.real + nq.imag * p0.imag)) / s
            hi = min(hi, x if s > 0.0 else np.inf)
            lo = max(lo, -np.inf if s > 0.0 else x)
        u = p0 + min(max(0.0, lo), hi) * w
    return u


@njit(cache=False)
def _problems(z, want, role, speed, dt, radius, limit, gain, lead, aim, mode, tally):
    """Every moving robot's problem of one step: mode 0 gathers only, 1 also solves, 2 also runs the floor,
    3 counts (tally: robots, can bind, filed by the lens, violations, bound evaluations, active); through the
    grid and the strips, as the filter searches a crowd."""
    n = z.size
    margin = 0.0
    for i in range(n):
        if role[i] == MOVABLE:
            margin = max(margin, speed[i] * dt)
    contact2 = 4.0 * radius * radius
    cell = max(barrier.reach(0.0, gain * gain, contact2, lead) + margin, radius) * (1.0 + 1e-9)
    grid = spatial.build(z, role != ABSENT, cell)
    lay = barrier._strips(z, z, role != ABSENT, grid[4] ** -1)
    normals, rhs = np.empty(n + 1, dtype=np.complex128), np.empty(n + 1)
    found, marks = np.empty(n, dtype=np.int64), np.zeros((n + 63) // 64, dtype=np.uint64)
    acc = 0.0j
    for i in range(n):
        if role[i] != MOVABLE or want[i] == 0.0:
            continue
        a = want[i] * (aim / dt)
        wanted = abs(a)
        lens = wanted * (1.0 + barrier.LENS) if wanted > barrier.SLOWEST else -1.0
        if mode == 3:
            whole = barrier._gather(grid, None, i, z[i], wanted, z, role, margin, gain, contact2,
                              lead, limit, normals, rhs, found, marks, a, -1.0)
            u, _ = barrier.solve(a, normals, rhs, whole)
            active = 0
            for k in range(whole):
                s = normals[k].real * u.real + normals[k].imag * u.imag
                active += abs(s - rhs[k]) <= 1e-9 * (abs(rhs[k]) + abs(normals[k]) * abs(u) + 1e-12)
            tally[0] += 1
            tally[1] += whole
            tally[5] += active
        m = barrier._gather(grid, lay, i, z[i], wanted, z, role, margin, gain,
                      contact2, lead, limit, normals, rhs, found, marks, a, lens)
        if mode == 1:
            u, _ = barrier._solve(a, normals, rhs, m, (0.5 * wanted * (1.0 + barrier.GUARD)) ** 2)
            acc += u
        elif mode >= 2:
            acc += _floor(a, normals, rhs, m, tally[3:5])
            tally[2] += m if mode == 3 else 0
    return acc


def _args(c, step):
    if c[kinematics.INDEXED] <= 0.0:
        raise SystemExit("the account needs a colony the filter searches through its grid (N (N + sources) > 1000)")
    k = kinematics
    return (step["z"], step["want"], step["role"], step["speed"], c[k.DT], c[k.RADIUS], c[k.EDGE], c[k.GAIN],
            c[k.LEAD], c[k.AIM])


def programs(c, taken) -> dict:
    """The programs' sizes, per moving robot-step."""
    tally = np.zeros(6, dtype=np.int64)
    for step in taken:
        _problems(*_args(c, step), 3, tally)
    robots = int(tally[0])
    return {"moving_robot_steps": robots, "can_bind": tally[1] / robots, "filed": tally[2] / robots,
            "violated": tally[3] / robots, "bound_evaluations": tally[4] / robots, "active": tally[5] / robots}


def solver_against_floor(c, taken, repeats: int) -> dict:
    """CPU milliseconds of the gather, the solver (gather and solve less gather) and the floor, medians."""
    tally = np.zeros(6, dtype=np.int64)
    for mode in (0, 1, 2):
        _problems(*_args(c, taken[0]), mode, tally)
    times: dict[int, list[float]] = {0: [], 1: [], 2: []}
    for _ in range(repeats):
        for mode in (0, 1, 2):
            start = time.process_time()
            for step in taken:
                _problems(*_args(c, step), mode, tally)
            times[mode].append(time.process_time() - start)
    gather = statistics.median(times[0])
    solver, floor = statistics.median(times[1]) - gather, statistics.median(times[2]) - gather
    return {"gather_ms": round(gather * 1e3, 1), "solver_ms": round(solver * 1e3, 1),
            "floor_ms": round(floor * 1e3, 1), "solver_over_floor": round(solver / floor, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10000, help="the crowd's size")
    parser.add_argument("--split", type=float, default=240.0, help="seconds before the jam")
    parser.add_argument("--steps", default="260:301:5", help="the crowd's captured steps, start:stop:stride")
    parser.add_argument("--repeats", type=int, default=5, help="rounds of the runs and of the timed problems")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    colony_abm.run(scenario(100, 20.0), seed=0)  # the kernels, loaded
    rounds = [(run_cpu(100, 300.0), run_cpu(args.n, args.split), run_cpu(args.n, 300.0)) for _ in range(args.repeats)]
    small, before, whole = (statistics.median(r[k] for r in rounds) for k in range(3))
    split = {"us_per_robot_step_100": small / (100 * 300) * 1e6,
             "us_per_robot_step_before_split": before / (args.n * args.split) * 1e6,
             "us_per_robot_step_after_split": (whole - before) / (args.n * (300.0 - args.split)) * 1e6,
             "us_per_robot_step_whole": whole / (args.n * 300) * 1e6,
             "share_after_split": (whole - before) / whole}
    c_small, small_steps = capture(100, set(range(1, 301)))
    c_crowd, crowd_steps = capture(args.n, set(range(*map(int, args.steps.split(":")))))
    result = {"run": {k: round(v, 3) for k, v in split.items()},
              "programs_100": {k: round(v, 2) for k, v in programs(c_small, small_steps).items()},
              f"programs_{args.n}": {k: round(v, 2) for k, v in programs(c_crowd, crowd_steps).items()},
              "solver_in_the_crowd": solver_against_floor(c_crowd, crowd_steps[-3:], args.repeats),
              "load": Path("/proc/loadavg").read_text().split()[0]}
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
