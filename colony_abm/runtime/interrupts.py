"""Stopping on SIGINT and SIGTERM: one exception for both, and the exit status it means.

Ctrl-C (SIGINT) and ``kill`` (SIGTERM) raise :class:`Interrupted` in the main
thread while :func:`trapped` is in force, so ``finally`` blocks run (a batch
writes what came back) and the command ends with one line and the shell's
status for the signal: 130 for SIGINT, 143 for SIGTERM. Inside
:func:`deferred` a signal waits until the block ends (a step that must not
be cut in half, such as adding a chunk's rows to a store's buffer). A
signal that lands inside a finaliser, where Python would print and drop it,
is kept and raised at the end of the next deferred block.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The process was asked to stop by ``signum`` (a KeyboardInterrupt, so code that stops on Ctrl-C stops)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(int(signum))  # args are (signum,): SimPy rebuilds an exception from its args
        self.signum = int(signum)

    def __str__(self) -> str:
        return self.name

    @property
    def name(self) -> str:
        """The signal's name, e.g. ``SIGTERM``."""
        return signal.Signals(self.signum).name


def signum_of(exc: BaseException) -> int:
    """The signal behind a KeyboardInterrupt (SIGINT unless it says otherwise)."""
    return getattr(exc, "signum", int(signal.SIGINT))


def exit_status(exc: BaseException) -> int:
    """The shell's status for a process stopped by the signal behind ``exc``: 128 + its number."""
    return 128 + signum_of(exc)


class _State:
    deferring = 0  # depth of deferred() blocks
    pending = 0  # a signal that arrived inside one


def _raise(signum: int, frame: FrameType | None) -> None:
    if _State.deferring:
        _State.pending = _State.pending or signum
        return
    raise Interrupted(signum)


@contextmanager
def deferred() -> Iterator[None]:
    """A signal arriving inside the block is raised when the block ends, not in the middle of it."""
    _State.deferring += 1
    try:
        yield
    finally:
        _State.deferring -= 1
    if not _State.deferring and _State.pending:
        signum, _State.pending = _State.pending, 0
        raise Interrupted(signum)


@contextmanager
def trapped() -> Iterator[None]:
    """SIGINT and SIGTERM raise Interrupted inside the block (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    hook = sys.unraisablehook
    sys.unraisablehook = _keep_stop(hook)
    for s in SIGNALS:
        signal.signal(s, _raise)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        sys.unraisablehook = hook


def _keep_stop(default):
    """An unraisable-exception hook that keeps a stop raised inside a finaliser for the next deferred() block."""

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, Interrupted):
            _State.pending = _State.pending or unraisable.exc_value.signum
        else:
            default(unraisable)

    return hook
