"""What the survey's start of a step costs in a scaled two-task colony (medians over repeats).

    python experiments/bench_survey.py [--sizes 100 1000 10000] [--time 225] [--repeats 7]

Steps ``paper_two_tasks@N`` (seed 0) to ``--time`` (225 s: at N >= 1,000 the
rush in which nearly every robot surveys), then times, on copies of that state,
``survey.start_of_step`` (the cells' decay and restoring, then each surveyor in
its target cell looking for its next one and checking its neighbourhood for the
release) and ``survey.decay_and_restore`` alone (the part linear in the cells).
"""

from __future__ import annotations

import argparse
import statistics
import time

from colony_abm import load
from colony_abm.core.model import ColonyModel
from colony_abm.core.tasks import survey


def timed(call, repeats: int) -> float:
    """The median seconds of ``call()`` over ``repeats`` calls (each on its own copy of the state)."""
    seconds = []
    for _ in range(repeats):
        run = call()
        start = time.perf_counter()
        run()
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds)


def measure(n: int, t: float, repeats: int) -> dict:
    """One size: the state at ``t`` and the two timings, in ms."""
    horizon = max(300.0, t + 10.0)
    s = load(f"paper_two_tasks@{n}", {"time.horizon": horizon, "time.steps": round(horizon) + 1})
    model = ColonyModel(s, seed=0)
    k = model.step_at(t)
    while model.running and model.current_step < k:
        model.step()
    field, sw, dt, step = model.tasks.field, model.swarm, s.time.dt, model.current_step

    def whole():
        buf, memory, has_memory = field.buf.copy(), sw.memory.copy(), sw.has_memory.copy()
        return lambda: survey.start_of_step(buf, step, dt, sw.z, sw.state, memory, has_memory)

    def linear():
        buf = field.buf.copy()
        return lambda: survey.decay_and_restore(buf, dt, sw.z, sw.state)

    whole()()  # compiled (or loaded from the cache) before the clock starts
    linear()()
    return {"n": n, "t": model.env.now, "cells": field.centres.size,
            "surveyors": int((sw.state == survey.SURVEY).sum()),
            "start_ms": 1e3 * timed(whole, repeats), "decay_ms": 1e3 * timed(linear, repeats)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--time", type=float, default=225.0)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    if args.repeats < 1 or min(args.sizes) < 1 or args.time < 0:
        parser.error("--sizes and --repeats must be positive, --time >= 0")
    print(f"{'N':>6} {'t':>6} {'cells':>6} {'surveyors':>9} {'start of step ms':>16} {'decay ms':>9}")
    for n in args.sizes:
        r = measure(n, args.time, args.repeats)
        print(f"{r['n']:>6} {r['t']:>6.0f} {r['cells']:>6} {r['surveyors']:>9} {r['start_ms']:>16.3f}"
              f" {r['decay_ms']:>9.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
