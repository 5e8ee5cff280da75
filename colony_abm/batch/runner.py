"""Running an experiment: chunks of runs out to an executor, rows streamed into the store.

The parent validates the experiment, connects to the executor, opens the
store, skips the keys it already holds, and submits the remaining runs in
chunks sized by :mod:`colony_abm.batch.chunking` (it times the executor's
round trip first), with a bounded number of chunks in flight (so 100,000
runs never become 100,000 futures). Each finished chunk's rows go to the store, which
writes them as Parquet parts. Results do not depend on the executor, the
chunking or the completion order: each run's seed comes from its key.

Stopping: SIGINT and SIGTERM raise :class:`~colony_abm.runtime.interrupts.Interrupted`
in the parent. It asks the workers to stop, collects for at most
:data:`GRACE_SECONDS` the chunks in flight (each with the runs it finished),
writes them, and re-raises; ``--resume`` does the rest.
"""

from __future__ import annotations

import itertools
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from colony_abm.batch import calibration, executors, progress, viability
from colony_abm.batch.chunking import Chunking, round_trip
from colony_abm.batch.experiment import Experiment, Run, load_experiment
from colony_abm.batch.store import Store
from colony_abm.batch.worker import Chunk, ChunkResult, run_chunk
from colony_abm.runtime.interrupts import Interrupted, deferred, trapped

IN_FLIGHT_PER_WORKER = 3
GRACE_SECONDS = 10.0  # how long a stopped batch waits for the chunks in flight


class BatchWarning(UserWarning):
    """Some runs of a batch raised; they are in the store's errors table."""


@dataclass(frozen=True)
class Outcome:
    """How a batch ended: the store, the run count, the runs done now and the failures."""

    store: Store
    total: int
    ran: int
    failed: int


def run_experiment(experiment: str | Path | Mapping[str, Any] | Experiment,
                   out: str | Path | None = None, *, executor: str | Executor = "pool",
                   workers: int | None = None, scheduler: str | None = None,
                   dask_local: int | None = None, resume: bool = False,
                   show_progress: bool | None = None, part_size: int = 500) -> pd.DataFrame:
    """Run (or, with ``resume``, complete) an experiment; return its summary table.

    ``executor`` is ``"serial"``, ``"pool"`` (default: all cores, or ``workers``),
    ``"dask"`` (with ``scheduler`` or ``dask_local``) or any
    ``concurrent.futures.Executor``. ``out`` is the store folder; without one, a
    temporary folder is used and removed. Runs that raise are left out of the
    table, recorded in the store's errors table and reported by a BatchWarning.
    """
    if out is None:
        with tempfile.TemporaryDirectory(prefix="colony-batch-") as tmp:
            return run_experiment(experiment, Path(tmp) / "store", executor=executor, workers=workers,
                                  scheduler=scheduler, dask_local=dask_local,
                                  show_progress=show_progress, part_size=part_size)
    outcome = execute(experiment, out, executor=executor, workers=workers, scheduler=scheduler,
                      dask_local=dask_local, resume=resume, show_progress=show_progress,
                      part_size=part_size)
    if outcome.failed:
        warnings.warn(f"{outcome.failed} of {outcome.total} runs failed; see the errors table in {out}",
                      BatchWarning, stacklevel=2)
    return outcome.store.summary()


def execute(experiment: str | Path | Mapping[str, Any] | Experiment, out: str | Path, *,
            executor: str | Executor = "pool", workers: int | None = None,
            scheduler: str | None = None, dask_local: int | None = None, resume: bool = False,
            show_progress: bool | None = None, part_size: int = 500,
            chunk_size: int | None = None) -> Outcome:
    """Validate, connect, then run every run the store does not hold yet."""
    exp = load_experiment(experiment)
    with trapped(), _backend(executor, workers, scheduler, dask_local) as found:
        store = Store.prepare(out, exp, resume)
        store.part_size = part_size
        ran = 0
        try:
            import pyarrow.parquet  # noqa: F401  (the store's writer: loaded while the workers start, not mid-batch)

            executors.start_workers(found.executor, found.workers)  # all at once, not as chunks pile up
            exp = _viable(exp, store, found.executor, show_progress)
            exp = _calibrated(exp, store, found.executor, show_progress)
            skip = store.finished_keys()
            latency = 0.0 if chunk_size else round_trip(found.executor)
            chunking = Chunking(len(exp) - len(skip), found.workers, latency, chunk_size)
            batches = _batched(exp.runs(skip), chunking.sizes())
            chunks = (Chunk(exp.base, exp.output, runs, exp.plan) for runs in batches)
            flow = _Flow(found.executor, found.workers * IN_FLIGHT_PER_WORKER)
            with progress.bar(len(exp), len(skip), exp.name, show_progress) as bar:
                try:
                    for result in flow.stream(chunks):
                        chunking.observe(len(result), result.seconds)
                        with deferred():  # a chunk's rows go into the buffer whole
                            store.add(result)
                            ran += len(result)
                        bar.update(len(result))
                        if result.stopped:
                            raise Interrupted(result.stopped)
                except KeyboardInterrupt:
                    for result in flow.drain(GRACE_SECONDS):  # the finished runs of the chunks in flight
                        store.add(result)
                        ran += len(result)
                    raise
                except BaseException:
                    flow.cancel()  # a broken pool or a full disk: start nothing more
                    raise
        finally:
            store.close()  # whatever happened, what came back is written
    return Outcome(store, len(exp), ran, store.failed)


def _calibrated(exp: Experiment, store: Store, executor: Executor, show_progress: bool | None) -> Experiment:
    """The experiment with its calibrated values: the manifest's (a resumed job), or computed once now."""
    if not exp.needs_calibration:
        return exp
    return exp.with_calibration(_stage(store, "calibration", lambda: calibration.calibrate(exp, executor,
                                                                                           show_progress)))


def _viable(exp: Experiment, store: Store, executor: Executor, show_progress: bool | None) -> Experiment:
    """The experiment with its viability values: the manifest's (a resumed job), or searched once now."""
    if not exp.needs_viability:
        return exp
    return exp.with_viability(_stage(store, "viability", lambda: viability.tune(exp, executor, show_progress)))


def _stage(store: Store, name: str, compute: Callable[[], Any]) -> Any:
    """A stage's values from the manifest under ``name``, or computed now and recorded there with
    ``name_seconds`` (so that a resumed job never redoes it)."""
    values = store.manifest.get(name)
    if values is None:
        start = time.perf_counter()
        values = compute()
        store.record(f"{name}_seconds", round(time.perf_counter() - start, 3))
        store.record(name, values)
    return values


def _backend(executor: str | Executor, workers: int | None, scheduler: str | None,
             dask_local: int | None):
    if isinstance(executor, Executor):
        from contextlib import nullcontext

        return nullcontext(executors.Backend(executor, workers or executors.cores(), "given executor"))
    if executor == "pool" and (scheduler or dask_local):
        executor = "dask"
    return executors.backend(executor, workers, scheduler, dask_local)


def _batched(runs: Iterable[Run], sizes: Iterator[int]) -> Iterator[list[Run]]:
    iterator = iter(runs)
    while chunk := list(itertools.islice(iterator, next(sizes))):
        yield chunk


class _Flow:
    """Chunks out to an executor with at most ``limit`` in flight; their results as they finish."""

    def __init__(self, executor: Executor, limit: int) -> None:
        self.executor = executor
        self.limit = limit
        self.pending: set[Future] = set()
        self.ready: list[Future] = []  # finished, not yet handed out

    def stream(self, chunks: Iterable[Chunk]) -> Iterator[ChunkResult]:
        """Submit every chunk, yielding results as they come back."""
        for chunk in chunks:
            self.pending.add(self.executor.submit(run_chunk, chunk))
            if len(self.pending) >= self.limit:
                yield from self._finished(FIRST_COMPLETED)
        while self.pending:
            yield from self._finished(FIRST_COMPLETED)

    def _finished(self, when: str, timeout: float | None = None) -> Iterator[ChunkResult]:
        """Wait for a chunk; the finished ones are kept in ``ready`` until handed out."""
        done, self.pending = wait(self.pending, timeout=timeout, return_when=when)
        self.ready.extend(done)
        while self.ready:
            yield self.ready.pop().result()

    def cancel(self) -> None:
        """Cancel the chunks not started yet."""
        for future in self.pending:
            future.cancel()

    def drain(self, grace: float) -> Iterator[ChunkResult]:
        """Stop the workers and give what the chunks in flight finished within ``grace`` seconds."""
        executors.ask_to_stop(self.executor)
        done, self.pending = wait(self.pending, timeout=grace)
        for future in self.pending:
            future.cancel()
        for future in [*self.ready, *done]:
            if not future.cancelled() and future.exception() is None:
                yield future.result()
