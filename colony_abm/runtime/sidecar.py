"""Work beside a command on a spare core: a forked process that runs the jobs sent to it, in order.

A :class:`Sidecar` forks one child (``fork``: it inherits the command's
imports and objects, nothing is re-imported), which first runs ``warm``
(for example an import the jobs will need) and then each job sent to it, in
the order sent, and sends back its result or its exception. The command goes
on meanwhile; :meth:`Sidecar.results` collects the results, re-raising the
first exception a job raised, as the command would have.

Rules:

- With no spare core (one CPU usable), no ``fork`` (not Linux) or in a
  daemonic process (a pool's worker), nothing is forked: the jobs run in
  the command's own process when their results are collected, in the same
  order, with the same results.
- The parent holds no thread, so forking is safe; the child ignores SIGINT
  (Ctrl-C is the command's to handle) and ends when the parent closes it or
  dies (its end of the pipe closes).
- Jobs and results travel pickled: module-level functions and plain data.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from types import TracebackType
from typing import Any

Job = tuple[Callable[..., Any], tuple[Any, ...]]


def spare_core() -> bool:
    """Whether a second process can run beside this one: two usable CPUs, ``fork``, and this process
    not a daemon (a pool's worker may not have children)."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return (usable >= 2 and "fork" in multiprocessing.get_all_start_methods()
            and not multiprocessing.current_process().daemon)


class JobFailedError(RuntimeError):
    """A job's exception could not be sent back whole (it did not pickle): its traceback as text."""


def _serve(conn: Connection, warm: Callable[[], Any] | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if warm is not None:
        warm()
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        fn, args = job
        try:
            reply: tuple[str, Any] = ("ok", fn(*args))
        except BaseException as exc:  # every exception goes back to the command
            reply = ("error", exc)
        try:
            conn.send(reply)
        except Exception:  # an exception that does not pickle: its text
            conn.send(("error", JobFailedError("".join(traceback.format_exception(reply[1])))))


class Sidecar:
    """One forked helper process (see the module docstring); a context manager that closes it."""

    def __init__(self, warm: Callable[[], Any] | None = None, fork: bool | None = None) -> None:
        self._fork = spare_core() if fork is None else fork
        self._pending: list[Job] = []
        self._sent = 0
        self._conn: Connection | None = None
        self._process: Any = None
        if self._fork:
            context = multiprocessing.get_context("fork")
            self._conn, child = context.Pipe()
            self._process = context.Process(target=_serve, args=(child, warm), daemon=True)
            self._process.start()
            child.close()

    @property
    def forked(self) -> bool:
        return self._fork

    def submit(self, fn: Callable[..., Any], *args: Any) -> None:
        """Send a job: it starts in the child as soon as the jobs before it are done."""
        if self._conn is not None:
            self._conn.send((fn, args))
            self._sent += 1
        else:
            self._pending.append((fn, args))

    def results(self) -> list[Any]:
        """The results of every job submitted since the last call, in order (waits for them)."""
        if self._conn is None:
            jobs, self._pending = self._pending, []
            return [fn(*args) for fn, args in jobs]
        replies = []
        for _ in range(self._sent):
            try:
                replies.append(self._conn.recv())
            except EOFError:
                raise JobFailedError(f"the helper process ended (exit status {self._process.exitcode}) "
                                "before its jobs were done") from None
        self._sent = 0
        for kind, value in replies:
            if kind == "error":
                raise value
        return [value for _, value in replies]

    def close(self) -> None:
        """End the child (at once if jobs are still running) and wait for it."""
        if self._conn is None:
            return
        conn, self._conn = self._conn, None
        if self._sent:
            self._process.terminate()
        else:
            with contextlib.suppress(OSError):
                conn.send(None)
        conn.close()
        self._process.join()

    def __enter__(self) -> Sidecar:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
