"""Worker processes that die with their parent, and stop cleanly when asked.

A pool's worker must never outlive the batch that started it: a parent
killed with SIGKILL cannot shut its pool down, and orphaned workers would go
on holding memory and the caller's output pipes. Two guards, so either
suffices:

- the kernel's parent-death signal (Linux ``prctl(PR_SET_PDEATHSIG,
  SIGKILL)``): the forkserver is killed when the batch parent dies, and each
  worker when the forkserver (or, under ``spawn``, the parent) dies;
- a daemon thread in each worker that polls every :data:`POLL_SECONDS`
  whether its parent changed or the batch parent is gone, and exits at once
  (the portable fallback). The forkserver gets no thread: it forks, and
  forking a threaded process is unsafe.

The forkserver takes its guard when it imports this module (it is preloaded)
and finds :data:`ENV_VAR` naming its own parent (and that it is a
forkserver); any other importer is left alone.

Stopping: in a worker, SIGINT and SIGTERM set a flag. While a chunk runs,
they also raise :class:`~colony_abm.runtime.interrupts.Interrupted`, which
``run_chunk`` turns into a partial result (the runs finished so far) marked
stopped. A stop that lands inside a finaliser (where Python drops it
silently) is caught at the next run by :func:`check`. Once the flag is set,
later chunks return at once, empty.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from colony_abm.runtime.interrupts import SIGNALS, Interrupted
from colony_abm.runtime.safe_io import alive

ENV_VAR = "COLONY_ABM_LIFELINE"  # the batch parent's pid, set before the forkserver starts
POLL_SECONDS = 0.25
PR_SET_PDEATHSIG = 1


class _State:
    stop_signal = 0  # the signal that asked this worker to stop (0: none)
    busy = False  # a chunk is running


def parent_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies; False where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def init_worker(batch_parent: int) -> None:
    """A pool worker's initialiser: die with the parent, and stop on SIGINT / SIGTERM."""
    first_parent = os.getppid()
    parent_death_signal()
    if os.getppid() != first_parent or not alive(batch_parent):  # it died before the guard was set
        os._exit(1)
    threading.Thread(target=_watch, args=(first_parent, batch_parent), name="lifeline", daemon=True).start()
    sys.unraisablehook = _quiet_stop(sys.unraisablehook)
    for s in SIGNALS:
        signal.signal(s, _on_stop)


def _quiet_stop(default):
    """An unraisable-exception hook that drops a stop raised inside a finaliser (the flag stays set)."""

    def hook(unraisable) -> None:
        if not isinstance(unraisable.exc_value, Interrupted):
            default(unraisable)

    return hook


def _watch(first_parent: int, batch_parent: int) -> None:
    while os.getppid() == first_parent and alive(batch_parent):
        time.sleep(POLL_SECONDS)
    os._exit(1)


def _on_stop(signum: int, frame: FrameType | None) -> None:
    _State.stop_signal = _State.stop_signal or int(signum)
    if _State.busy:
        raise Interrupted(signum)


def stop_signal() -> int:
    """The signal that asked this worker to stop, or 0."""
    return _State.stop_signal


def check() -> None:
    """Raise the stop now if one was asked for (a stop raised inside a finaliser is lost otherwise)."""
    if _State.stop_signal:
        raise Interrupted(_State.stop_signal)


@contextmanager
def busy() -> Iterator[None]:
    """Mark a chunk as running: a stop signal now interrupts it."""
    _State.busy = True
    try:
        yield
    finally:
        _State.busy = False


def _is_forkserver() -> bool:
    """Whether this process is a forkserver that a batch parent started (it runs ``python -c``)."""
    return (os.environ.get(ENV_VAR) == str(os.getppid()) and sys.argv[:1] == ["-c"]
            and "multiprocessing.forkserver" in sys.modules)


def _guard_forkserver() -> None:
    """In a forkserver: die with the batch parent, and hand every forked worker the stop flag's handler.

    The forkserver ignores SIGINT itself but restores, in each worker it forks, the handler in
    force after its preloads: with ``_on_stop`` there, a SIGINT that reaches a worker before its
    initialiser runs sets the flag instead of raising KeyboardInterrupt in whatever it is doing.
    """
    if _is_forkserver():
        parent_death_signal()
        signal.signal(signal.SIGINT, _on_stop)


_guard_forkserver()
