"""Benchmark: a `paper` replicate's Python outside the kernel, this checkout against another, seed by seed.

Each replicate is split into its parts, in CPU time: the model's construction, ``model.run()`` less
the compiled kernel's calls (``core.clock.advance.run``, timed by a wrapper), the kernel, and
``runs.simulation.collect`` (the summary). Two served processes (this checkout and ``--against``,
a worktree or ``git archive`` of another commit, through ``PYTHONPATH``), both pinned to one core,
take the same seeds in turn, so both see the same minutes of the host. Prints each checkout's
median of every part and of the Python part (construction + run less the kernel + collect), and
the ratio of the Python parts' medians, against / this (above 1: this checkout is faster).

    python experiments/bench_split.py --against /tmp/old --repeats 300 --core 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r'''
import json, os, sys, time
os.sched_setaffinity(0, {CORE})
import colony_abm
from colony_abm.core.clock import advance
from colony_abm.core.model import ColonyModel
from colony_abm.runs import simulation
scenario = colony_abm.load("paper", {})
spent = [0.0]
kernel = advance.run
def timed(*args):
    start = time.process_time(); out = kernel(*args); spent[0] += time.process_time() - start; return out
advance.run = timed
for seed in range(20):
    colony_abm.run(scenario, seed=seed)
print("ready", flush=True)
for line in sys.stdin:
    spent[0] = 0.0
    t0 = time.process_time(); model = ColonyModel(scenario, seed=int(line)); t1 = time.process_time()
    model.run(); t2 = time.process_time(); simulation.collect(model); t3 = time.process_time()
    print(json.dumps([t1 - t0, t2 - t1 - spent[0], spent[0], t3 - t2]), flush=True)
'''
PARTS = ("init", "run-kernel", "kernel", "collect")


def served(path: Path, core: int) -> subprocess.Popen:
    """A process serving replicates of the checkout at ``path``, warmed up."""
    env = {**os.environ, "PYTHONPATH": str(path)}
    child = subprocess.Popen([sys.executable, "-c", CHILD.replace("CORE", str(core))], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=env, cwd="/")
    assert child.stdin is not None and child.stdout is not None
    if child.stdout.readline().strip() != "ready":
        raise SystemExit(f"{path}: the served process did not start")
    return child


def ask(child: subprocess.Popen, seed: int) -> list[float]:
    """One replicate's parts, in seconds."""
    assert child.stdin is not None and child.stdout is not None
    child.stdin.write(f"{seed}\n")
    child.stdin.flush()
    return json.loads(child.stdout.readline())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, required=True, help="the other checkout")
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--core", type=int, default=min(os.sched_getaffinity(0)))
    args = parser.parse_args(argv)
    kids = {"this": served(Path(__file__).resolve().parents[1], args.core), "against": served(args.against, args.core)}
    rows: dict[str, list[list[float]]] = {name: [] for name in kids}
    for seed in range(args.repeats):
        for name in ("this", "against") if seed % 2 else ("against", "this"):
            rows[name].append(ask(kids[name], seed))
    python = {}
    for name, parts in rows.items():
        medians = [statistics.median(r[j] for r in parts) * 1e3 for j in range(len(PARTS))]
        python[name] = statistics.median((r[0] + r[1] + r[3]) for r in parts) * 1e3
        print(name, " ".join(f"{label}={value:.3f}" for label, value in zip(PARTS, medians, strict=True)),
              f"python={python[name]:.3f} ms")
    print(f"python part, against / this: {python['against'] / python['this']:.2f}")
    for child in kids.values():
        assert child.stdin is not None
        child.stdin.close()
        child.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
