"""Two processes sharing a list of tasks: this one and one forked copy of it.

A report's analyses are independent of one another (each seeds its own resampling from the
recipe's seed) and most of its time is theirs and their figures', on one core. :func:`share`
runs a list of tasks in this process and in one child forked from it (it holds the same data,
read once), each taking the next task from a shared counter, so that the slowest task, not
the order, sets the end. The rules:

- a task's result is the same wherever it runs (the child is a copy of this process, its
  rcParams and caches included); the results come back in the tasks' order;
- the child's results come back pickled through a pipe; if the child fails (a task raised, or it
  died), the tasks it took are done here, so that an error is raised here, with its own traceback;
- where no second process can run beside this one (:func:`colony_abm.runtime.sidecar.spare_core`:
  one usable CPU, no ``fork``, or a daemonic process), or there are fewer than two tasks, everything
  runs here.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from colony_abm.runtime import sidecar

T = TypeVar("T")
R = TypeVar("R")


def share(tasks: Sequence[T], work: Callable[[T], R]) -> list[R]:
    """``work`` of every task, in order, computed here and in one forked child (see the module's rules)."""
    if len(tasks) < 2 or not sidecar.spare_core():
        return [work(task) for task in tasks]
    counter = multiprocessing.get_context("fork").Value("i", 0)
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: its share, pickled into the pipe, then out without this process's exit handlers
        os.close(read)
        status = 0
        try:
            done = list(_take(tasks, work, counter))
            with os.fdopen(write, "wb") as pipe:
                pickle.dump(done, pipe, protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException:
            status = 1
        os._exit(status)
    os.close(write)
    results: dict[int, R] = {}
    try:
        results.update(_take(tasks, work, counter))
    except BaseException:
        _end(pid, read, kill=True)
        raise
    results.update(_end(pid, read, kill=False))
    for index, task in enumerate(tasks):  # the child's, if it failed
        if index not in results:
            results[index] = work(task)
    return [results[i] for i in range(len(tasks))]


def _take(tasks: Sequence[T], work: Callable[[T], R], counter: Any) -> Iterator[tuple[int, R]]:
    """(index, result) of the tasks this process takes, the next untaken one each time."""
    while True:
        with counter.get_lock():
            index = counter.value
            counter.value += 1
        if index >= len(tasks):
            return
        yield index, work(tasks[index])


def _end(pid: int, read: int, kill: bool) -> dict[int, Any]:
    """The child's results (none if it failed), once it has ended; ``kill`` ends it first."""
    if kill:
        os.kill(pid, signal.SIGKILL)
    with os.fdopen(read, "rb") as pipe:
        data = b"" if kill else pipe.read()
    _, status = os.waitpid(pid, 0)
    if kill or status != 0 or not data:
        return {}
    try:
        return dict(pickle.loads(data))
    except Exception:  # a truncated pipe: the parent does those tasks itself
        return {}
