"""Where runs execute, behind one ``concurrent.futures.Executor`` interface.

- ``serial``: in this process, one run after another (a future is done when
  ``submit`` returns);
- ``pool`` (the default): a ``ProcessPoolExecutor`` with one worker per core;
- ``dask``: a Dask distributed cluster, either an existing scheduler
  (``scheduler="tcp://host:8786"``, e.g. one started by dask-jobqueue on
  SLURM) or a ``LocalCluster`` of ``dask_local`` single-threaded worker
  processes started for the batch.

Start method: importing Mesa sets the *global* start method to ``spawn``, and
forking a parent that runs threads (Dask's, tqdm's) is unsafe. The pool
therefore takes its own context, never the global one: ``forkserver`` where
the platform has it (a clean single-threaded server process that has already
imported colony_abm forks each worker: cheap starts, nothing inherited from
the parent's threads), else ``spawn``. The server preloads only the lifeline,
then Mesa, colony_abm's worker module, the simulation and the compiled kernels
(:mod:`colony_abm.batch.preload`: no worker compiles or loads one), never the
caller's ``__main__`` (:data:`FORKSERVER_PRELOAD`). The server and its workers start with
one-thread numerical libraries (:func:`one_thread_libraries`): one worker per core.

Compiled kernels: the forkserver loads every kernel once for all its workers
(:func:`colony_abm.core.warm.kernels`, compiling once what the on-disk cache
lacks, before it forks), so no worker compiles. The forkserver starts as
soon as the pool is made (:func:`_launch`), or earlier
(:func:`start_forkserver`), while the parent does its own set-up; a batch then
starts all its workers together (:func:`start_workers`). Where workers are spawned (no forkserver), and
before a Dask cluster starts, the parent compiles every kernel first, so the
cache is complete and no worker compiles.

Lifetime: the forkserver and every pool worker die with the batch parent,
however it ends (:mod:`colony_abm.batch.lifeline`); on SIGINT or SIGTERM the
parent asks its workers to stop (:func:`ask_to_stop`) and collects the
partial chunks they hand back.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from typing import Any

from colony_abm.errors import ColonyError

KINDS = ("serial", "pool", "dask")
LIFELINE_MODULE = "colony_abm.batch.lifeline"
PRELOAD_MODULE = "colony_abm.batch.preload"  # Mesa, the worker, the simulation and its kernels, in order
FORKSERVER_PRELOAD = (LIFELINE_MODULE, PRELOAD_MODULE)
# the thread counts of OpenBLAS, OpenMP and MKL, read when each library loads
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class SchedulerError(ColonyError, ConnectionError):
    """The Dask scheduler could not be reached (one line, before any run starts)."""


class SerialExecutor(Executor):
    """Runs each submitted call at once, in this process."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future, as a pool would
            future.set_exception(exc)
        return future


@dataclass
class Backend:
    """An executor, how many runs it does at once, and what to call it in messages."""

    executor: Executor
    workers: int
    name: str
    address: str | None = None  # the Dask scheduler's address, for Dask backends


def cores() -> int:
    """The cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def local_context() -> multiprocessing.context.BaseContext:
    """The pool's start method: forkserver (preloading the worker module) where available, else spawn."""
    from colony_abm.batch import lifeline

    os.environ[lifeline.ENV_VAR] = str(os.getpid())  # read by the forkserver when it starts
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(FORKSERVER_PRELOAD))
        return context
    return multiprocessing.get_context("spawn")


@contextmanager
def backend(kind: str = "pool", workers: int | None = None, scheduler: str | None = None,
            dask_local: int | None = None, connect_timeout: float = 5.0) -> Iterator[Backend]:
    """An executor of ``kind``, shut down on leaving; Dask connects (or fails) on entering."""
    if kind not in KINDS:
        raise ColonyError(f"executor: must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "serial":
        yield Backend(SerialExecutor(), 1, "serial")
    elif kind == "pool":
        n = workers or cores()
        from colony_abm.batch import lifeline

        context = local_context()
        if context.get_start_method() != "forkserver":
            _warm()  # spawned workers load the kernels themselves: the on-disk cache must be complete first
        with ProcessPoolExecutor(max_workers=n, mp_context=context,
                                 initializer=lifeline.init_worker, initargs=(os.getpid(),)) as pool:
            _launch(context)
            yield Backend(pool, n, f"local pool of {n}")
    else:
        with _dask(scheduler, dask_local, connect_timeout) as found:
            yield found


def start_workers(executor: Executor, workers: int) -> None:
    """Have every worker of a local pool started now, together.

    A ``ProcessPoolExecutor`` starts its processes on demand, one for each call that finds none idle:
    calls one at a time (a round trip timed) start one, and the others only once chunks pile up.
    ``workers`` calls at once start them all. Other executors: nothing to do.
    """
    if isinstance(executor, ProcessPoolExecutor):
        wait([executor.submit(_nothing) for _ in range(workers)])


def _nothing() -> None:
    return None


def start_forkserver() -> None:
    """Start the local pool's forkserver now, before the pool is made: a command calls this first, so
    that the server's imports and kernels overlap the command's own set-up (a pool made later forks
    its workers from it; a command that stops on bad input leaves it to die with the process)."""
    _launch(local_context())


def _launch(context: multiprocessing.context.BaseContext) -> None:
    """Start the forkserver now, from this thread, and go on while it starts.

    The server imports the worker module and loads the compiled kernels (compiling once what the
    on-disk cache lacks, before it forks: no worker compiles) while the caller does its own set-up
    (imports, the experiment, the store); the workers it forks at the first calls start at once.
    From this thread, not a helper thread: the server's parent-death signal fires when the thread
    that started it ends.
    """
    if context.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        with one_thread_libraries():
            forkserver.ensure_running()


@contextmanager
def one_thread_libraries() -> Iterator[None]:
    """While a process is started: its numerical libraries' thread pools of one thread (unless set).

    A pool has one worker per core, so a library's own threads (OpenBLAS, twice: NumPy's and
    SciPy's) could only take cores from the other workers; not starting them also cuts the
    forkserver's start (measured: 0.08 s of its CPU) and leaves it no thread when it forks. This
    process's own environment is restored on leaving.
    """
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _warm() -> None:
    """Compile every kernel here, before any worker starts: the on-disk cache is then complete and none compiles."""
    from colony_abm.core import warm

    warm.kernels()


def ask_to_stop(executor: Executor) -> None:
    """Ask a local pool's workers to stop: each hands back the runs of its chunk finished so far.

    Other executors are left to finish their chunks in flight (a serial run
    was already stopped by the signal itself).
    """
    processes = getattr(executor, "_processes", None) or {}  # ProcessPoolExecutor's pid -> process
    for pid in list(processes):
        with suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGINT)


def _probe(address: str, timeout: float) -> None:
    """Check within ``timeout`` seconds, handshake included, that ``address`` is a Dask scheduler.

    Dask's own connect can wait past its timeout on a listener that accepts
    and never answers; this deadline covers the whole exchange.
    """
    import asyncio

    from distributed.comm import connect

    _listening(address, timeout)

    async def identity() -> object:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded() -> object:
        return await asyncio.wait_for(identity(), timeout)

    try:
        reply = asyncio.run(bounded())
    except TimeoutError:
        raise SchedulerError(f"--scheduler: no Dask scheduler answered at {address} within {timeout:g} s") from None
    except (OSError, ValueError, TypeError) as exc:
        raise SchedulerError(f"--scheduler: cannot reach the Dask scheduler at {address} "
                             f"({type(exc).__name__})") from None
    except Exception as exc:  # the listener spoke another protocol
        raise SchedulerError(f"--scheduler: {address} is not a Dask scheduler ({type(exc).__name__})") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise SchedulerError(f"--scheduler: {address} answered, but is not a Dask scheduler")


def _listening(address: str, timeout: float) -> None:
    """Refuse at once a ``tcp://`` address where nothing listens (Dask's connect retries until its timeout)."""
    import socket

    scheme, _, rest = address.partition("://")
    host, _, port = rest.rpartition(":")
    if scheme != "tcp" or not port.isdigit():
        return  # another transport, or a malformed address: Dask's own connect says what is wrong
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise SchedulerError(f"--scheduler: cannot reach the Dask scheduler at {address} "
                             f"({type(exc).__name__})") from None


@contextmanager
def _dask(scheduler: str | None, dask_local: int | None, timeout: float) -> Iterator[Backend]:
    import dask
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler is not None:
        _probe(scheduler, timeout)
    _warm()
    if scheduler is None:
        # No dashboard, so no use for the worker's statistical profiler: it samples the stack of
        # the running task every 10 ms, taking the GIL from a pure-Python simulation for nothing.
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=dask_local or cores(), threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None)
        scheduler = cluster.scheduler_address
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise SchedulerError(f"--scheduler: cannot reach the Dask scheduler at {scheduler} "
                             f"within {timeout:g} s ({type(exc).__name__})") from None
    try:
        threads = sum(client.nthreads().values()) or 1
        where = "Dask LocalCluster" if cluster is not None else f"Dask scheduler {scheduler}"
        yield Backend(client.get_executor(pure=False), threads, f"{where} ({threads} worker threads)",
                      scheduler)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
