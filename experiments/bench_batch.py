"""Benchmark: batch throughput of `paper` replicates, serial against the local pool and Dask.

Three executors run the same experiment (``--runs`` replicates of the
``paper`` scenario, summaries only, written to a fresh store each time):
in-process serial, a local process pool of 2 workers, and a Dask
LocalCluster of 2 single-threaded worker processes on loopback, reached
through its address (``--scheduler``). The cluster runs in a process of its
own: a scheduler in this process would slow the serial runs it is compared
with (by 12 % when measured: its event loop takes the interpreter lock). Each
executor is started once and warmed up (its workers load the compiled
kernels); then ``--repeats`` rounds time one batch on each executor in
turn. Prints the median runs/s of each, the pool's speed-up over serial
(target >= 1.8) and Dask's throughput relative to the pool (target >= 0.85),
both as medians of the per-round ratios,
and, since other work on the machine moves these numbers, the machine's load
average and its effective cores before and after (a pure-Python loop alone
against two at once: 2.0 on an idle 2-core machine, about 1.0 when something
else holds a core; the pool's speed-up cannot exceed it). ``--json PATH``
also writes them.

    python experiments/bench_batch.py --runs 120 --repeats 3
    python experiments/bench_batch.py --runs 200 --overheads   # a serial batch's time beside its runs
    python experiments/bench_batch.py --runs 2000 --command    # `colony-abm batch` end to end against ideal

``--command`` times the whole command, ``colony-abm batch`` of ``--runs`` ``paper`` runs on 2
workers in a process of its own (interpreter start, imports, pool start, warm-up, the runs, the
store closed: the shell's wall clock), against the ideal rate: the single-worker steady-state
rate (a warm pool of one worker, timed over a batch of ``--runs // 4`` runs after its warm-up)
times 2, timed just before and just after the command (their mean). ``--repeats`` rounds; prints
each round's fraction of ideal and their median (target >= 0.85), and the fraction against the rate
before the command alone.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

WORKERS = 2
POOL_TARGET = 1.8
DASK_TARGET = 0.85


def experiment(runs: int, seed: int) -> dict:
    """``runs`` replicates of ``paper``, summaries only."""
    return {"name": "bench", "scenario": "paper", "seed": seed, "replicates": runs}


def measure(runs: int, repeats: int) -> dict:
    """Start the three executors, warm each up, then time them in turn, ``repeats`` rounds.

    Interleaving the executors within each round spreads any change in the
    machine's other load over all three instead of biasing one; the ratios
    are also taken round by round (paired) and their median reported.
    """
    from colony_abm.batch import execute, executors

    options = {"serial": {}, "pool": {"workers": WORKERS}, "dask": {}}
    rates: dict[str, list[float]] = {kind: [] for kind in options}
    out: dict[str, dict] = {}
    with contextlib.ExitStack() as stack:
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        options["dask"] = {"scheduler": stack.enter_context(cluster_process(WORKERS))}
        found = {}
        for kind, extra in options.items():
            t0 = time.perf_counter()
            found[kind] = stack.enter_context(executors.backend(kind, **extra))
            execute(experiment(4 * found[kind].workers, 999), tmp / f"warm-{kind}",
                    executor=found[kind].executor, workers=found[kind].workers, show_progress=False)
            started = round(time.perf_counter() - t0, 2)
            out[kind] = {"executor": found[kind].name, "startup_and_warmup_s": started}
        for i in range(repeats):
            for kind, backend in found.items():
                t = time.perf_counter()
                outcome = execute(experiment(runs, i), tmp / f"{kind}-{i}", executor=backend.executor,
                                  workers=backend.workers, show_progress=False)
                elapsed = time.perf_counter() - t
                assert outcome.ran == runs and outcome.failed == 0
                rates[kind].append(runs / elapsed)
    for kind in options:
        out[kind]["runs_per_s"] = [round(r, 2) for r in rates[kind]]
        out[kind]["median_runs_per_s"] = round(statistics.median(rates[kind]), 2)
    paired = {"pool_over_serial": [p / s for p, s in zip(rates["pool"], rates["serial"], strict=True)],
              "dask_over_pool": [d / p for d, p in zip(rates["dask"], rates["pool"], strict=True)]}
    for name, values in paired.items():
        out[name] = round(statistics.median(values), 2)
        out[name + "_rounds"] = [round(v, 2) for v in values]
    return out


def overheads(runs: int) -> dict:
    """Where a batch's time goes beside the runs: ms per run, bare, in a worker's chunks, and the whole batch.

    In this process (the serial executor), so the store's own time can be
    timed apart: ``bare`` is ``colony_abm.run`` alone (tables built, no
    batch); ``chunks`` the worker's wall time over its chunks (runs, summary
    rows); ``store`` the parent's time in the store (buffering rows, writing
    Parquet parts and the manifest); ``batch`` the whole ``execute`` wall time.
    """
    import colony_abm
    from colony_abm.batch import execute, store, worker

    colony_abm.run("paper", seed=0)
    t = time.perf_counter()
    for seed in range(runs):
        colony_abm.run("paper", seed=seed)
    bare = time.perf_counter() - t
    spent = {"store": 0.0, "chunks": 0.0}

    def timed(name, method):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                spent[name] += time.perf_counter() - start
        return wrapper

    real = {"add": store.Store.add, "close": store.Store.close, "flush": store.Store.flush}
    real_chunk = worker.run_chunk
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as undo:
        for name, method in real.items():
            setattr(store.Store, name, timed("store", method))
            undo.callback(setattr, store.Store, name, method)
        import colony_abm.batch.runner as runner

        runner.run_chunk = timed("chunks", real_chunk)
        undo.callback(setattr, runner, "run_chunk", real_chunk)
        t = time.perf_counter()
        execute(experiment(runs, 0), Path(tmp) / "serial", executor="serial", show_progress=False)
        whole = time.perf_counter() - t
    per_run = {"bare_ms": bare, "chunks_ms": spent["chunks"], "store_ms": spent["store"], "batch_ms": whole}
    return {k: round(1000 * v / runs, 3) for k, v in per_run.items()}


CLUSTER = """
import sys
from colony_abm.batch import executors
with executors.backend("dask", dask_local=int(sys.argv[1])) as found:  # what --dask-local N starts
    print(found.address, flush=True)
    sys.stdin.read()  # until the benchmark closes our stdin
"""


@contextlib.contextmanager
def cluster_process(workers: int):
    """A Dask LocalCluster of ``workers`` single-threaded workers in a process of its own; yields its address."""
    import subprocess

    proc = subprocess.Popen([sys.executable, "-c", CLUSTER, str(workers)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        address = proc.stdout.readline().strip()
        if not address.startswith("tcp://"):
            raise RuntimeError(f"the Dask cluster process did not start (it printed {address!r})")
        yield address
    finally:
        proc.stdin.close()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()


COMMAND_TARGET = 0.85


def steady_rate(runs: int, workers: int = 1) -> float:
    """Runs per second of a warm local pool of ``workers`` over ``runs`` ``paper`` runs (after a warm-up)."""
    from colony_abm.batch import execute, executors

    with tempfile.TemporaryDirectory() as tmp, executors.backend("pool", workers) as found:
        execute(experiment(4 * workers, 999), Path(tmp) / "warm", executor=found.executor,
                workers=found.workers, show_progress=False)
        t = time.perf_counter()
        execute(experiment(runs, 1), Path(tmp) / "steady", executor=found.executor, workers=found.workers,
                show_progress=False)
        return runs / (time.perf_counter() - t)


def command_seconds(runs: int, workers: int = WORKERS) -> float:
    """Wall seconds of ``colony-abm batch`` of ``runs`` ``paper`` runs on ``workers`` workers, end to end."""
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.toml"
        spec.write_text(f'name = "bench"\nscenario = "paper"\nseed = 2\nreplicates = {runs}\n')
        command = [str(Path(sys.executable).with_name("colony-abm")), "batch", str(spec), "--out",
                   str(Path(tmp) / "store"), "--workers", str(workers)]
        t = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t


def command_against_ideal(runs: int, repeats: int) -> dict:
    """The command's rate end to end over the ideal, round by round.

    Each round times the single worker's steady rate just before the command and again just after it;
    the round's ideal is 2 x their mean, so that a drift of the host's speed during the round moves
    the ideal as it moves the command (this host's speed drifts by up to 1.6x within minutes). The
    fraction against the rate before alone (this benchmark's method before 2026-12-25) is reported too.
    """
    ideal, before, after, whole, fractions, before_only = [], [], [], [], [], []
    for _ in range(repeats):
        first = steady_rate(max(50, runs // 4))
        seconds = command_seconds(runs)
        last = steady_rate(max(50, runs // 4))
        rate = WORKERS * (first + last) / 2
        before.append(round(WORKERS * first, 2))
        after.append(round(WORKERS * last, 2))
        ideal.append(round(rate, 2))
        whole.append(round(seconds, 2))
        fractions.append(round(runs / seconds / rate, 3))
        before_only.append(round(runs / seconds / (WORKERS * first), 3))
    return {"ideal_runs_per_s": ideal, "ideal_before": before, "ideal_after": after, "command_seconds": whole,
            "command_runs_per_s": [round(runs / s, 2) for s in whole], "fraction_of_ideal": fractions,
            "median_fraction": round(statistics.median(fractions), 3), "fraction_of_ideal_before": before_only,
            "median_fraction_before": round(statistics.median(before_only), 3), "target": COMMAND_TARGET}


def _spin(n: int) -> float:
    t = time.perf_counter()
    x = 0
    for i in range(n):
        x += i
    return time.perf_counter() - t


def effective_cores(n: int = 5_000_000) -> float:
    """How many cores this process can really use now: a pure-Python loop alone against two at once.

    2.0 on an idle 2-core machine; about 1.0 when other work holds one core.
    """
    from concurrent.futures import ProcessPoolExecutor

    from colony_abm.batch.executors import local_context

    alone = _spin(n)
    with ProcessPoolExecutor(2, mp_context=local_context()) as pool:
        pool.submit(_spin, 1000).result()
        t = time.perf_counter()
        list(pool.map(_spin, [n, n]))
        both = time.perf_counter() - t
    return round(2 * alone / both, 2)


def executors_cores() -> int:
    from colony_abm.batch.executors import cores

    return cores()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=120, help="paper replicates per batch")
    parser.add_argument("--repeats", type=int, default=3, help="timed batches per executor")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--overheads", action="store_true",
                        help="only where a serial batch's time goes: bare runs, chunks, the store")
    parser.add_argument("--command", action="store_true",
                        help="only `colony-abm batch` end to end against the ideal rate (2 x one worker's)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.repeats < 1:
        parser.error("--runs and --repeats must be positive integers")
    if args.command:
        load = [round(x, 2) for x in os.getloadavg()]
        report = {"benchmark": f"colony-abm batch of {args.runs} paper runs on {WORKERS} workers",
                  **command_against_ideal(args.runs, args.repeats), "load_average_before": load,
                  "load_average_after": [round(x, 2) for x in os.getloadavg()]}
        for key, value in report.items():
            print(f"{key:>20}: {value}")
        if args.json:
            args.json.write_text(json.dumps(report, indent=2) + "\n")
        return 0
    if args.overheads:
        for key, value in {"benchmark": f"{args.runs} paper replicates, serial, ms per run",
                           **overheads(args.runs), "load_average": list(os.getloadavg())}.items():
            print(f"{key:>20}: {value}")
        return 0
    load_before = os.getloadavg()
    capacity_before = effective_cores()
    results = measure(args.runs, args.repeats)
    report = {
        "benchmark": f"{args.runs} paper replicates, summaries only, median of {args.repeats} rounds",
        **results,
        "pool_target": POOL_TARGET,
        "dask_target": DASK_TARGET,
        "cores_available": executors_cores(),
        "effective_cores_before": capacity_before,
        "effective_cores_after": effective_cores(),
        "load_average_before": [round(x, 2) for x in load_before],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
        "python": sys.version.split()[0],
    }
    for key, value in report.items():
        print(f"{key:>20}: {value}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
