"""The ``colony-abm`` command.

Bad input (an unknown key, a wrong type, a value out of range, an unknown
preset) is reported as one line naming the field, with exit status 2, before
anything is written. Ctrl-C (SIGINT) and SIGTERM end any command with one
line and status 130 or 143, never a traceback. See docs/reliability.md.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import signal
import sys
import typing
from collections.abc import Sequence

import colony_abm
from colony_abm.commands import batch, compare, fit, game, listing, meanfield, report, run, tune, viz
from colony_abm.errors import ColonyError
from colony_abm.runtime import interrupts, safe_io

EXIT_BAD_INPUT = 2
COMMANDS = (run, listing, batch, report, compare, game, meanfield, tune, viz, fit)  # each adds its parsers


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error contract: one line naming the command, exit status 2."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(EXIT_BAD_INPUT, f"colony-abm: error: {self.prog}: {' '.join(message.split())} "
                                  f"(see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="colony-abm",
        description="Multi-robot task allocation as an ecological agent-based model.")
    parser.add_argument("--version", action="version", version=f"colony-abm {colony_abm.__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status.

    The command itself (``argv`` None) ends without the interpreter's teardown of its modules
    (:func:`_end_without_teardown`).
    """
    if argv is None:
        atexit.register(_end_without_teardown)  # the first handler, so the last to run
    status = _run(argv)
    if argv is None:
        _Ending.status = status
    return status


class _Ending:
    status: int | None = None  # the command's exit status, once main has returned it


def _end_without_teardown() -> None:
    """End the process with the command's status once every other atexit handler has run.

    Python's exit has by then joined the threads and run the handlers (the pool's, the temporary
    folders'); what is skipped is the teardown of every module and object, which took 0.4 to 1 s
    after a batch (pandas, pyarrow, SciPy loaded) and writes nothing. A command that ended in an
    uncaught error (no status) exits as Python would.
    """
    if _Ending.status is not None:
        _exit_now(_Ending.status)


def _run(argv: Sequence[str] | None) -> int:
    try:
        with interrupts.trapped():
            try:
                args = _parser().parse_args(argv)
            except SystemExit as exc:  # --help, or a flag argparse refused (one line, exit 2)
                return exc.code if isinstance(exc.code, int) else 0
            return _dispatch(args)
    except KeyboardInterrupt as exc:
        print(f"colony-abm: interrupted ({interrupts.Interrupted(interrupts.signum_of(exc)).name})",
              file=sys.stderr)
        if argv is None:  # the command itself: end now, without tearing down a large run's objects
            _exit_now(interrupts.exit_status(exc))
        return interrupts.exit_status(exc)


def _exit_now(status: int) -> typing.NoReturn:
    """Flush the standard streams and end the process with ``status`` (its outputs are whole or absent:
    a staged folder or a store part is moved into place only when complete)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed or broken stream: nothing more to say
            stream.flush()
    os._exit(status)


def _dispatch(args: argparse.Namespace) -> int:
    try:
        return args.handler(args)
    except ColonyError as exc:
        print(f"colony-abm: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader stopped (`| head`): quiet, as a process SIGPIPE ended
        return _reader_gone()
    except OSError as exc:  # a full disk, a folder that vanished: nothing half-written is left
        print(f"colony-abm: error: {_one_line(safe_io.describe_os_error(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _reader_gone() -> int:
    """Point stdout at the null device (so the exit's flush cannot fail again); status 128 + SIGPIPE."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return 128 + signal.SIGPIPE


def _one_line(text: str) -> str:
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
