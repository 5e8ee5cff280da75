"""Checks of command-line flags shared by the commands, done before any work starts.

Each raises :class:`~colony_abm.errors.ScenarioError` with one line naming
the flag (exit status 2).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

MAX_WORKERS = 4096
MAX_TIMEOUT = 3600.0
SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def positive_int(flag: str, value: int | None, high: int | None = None) -> None:
    """``value`` (when given) an integer >= 1 and, with ``high``, at most ``high``."""
    if value is None:
        return
    if value < 1:
        raise ScenarioError(f"{flag}: must be a positive integer, got {value}")
    if high is not None and value > high:
        raise ScenarioError(f"{flag}: must be at most {high}, got {value}")


def seconds(flag: str, value: float, high: float = MAX_TIMEOUT) -> None:
    """A duration: finite, > 0 and at most ``high``."""
    if not math.isfinite(value) or not 0 < value <= high:
        raise ScenarioError(f"{flag}: must be a number of seconds in (0, {high:g}], got {value}")


def scheduler(address: str | None) -> None:
    """A Dask scheduler address: ``SCHEME://HOST:PORT`` with a scheme Dask knows (or none: tcp)."""
    if address is None:
        return
    text = address.strip()
    if not text:
        raise ScenarioError("--scheduler: must be an address such as tcp://head-node:8786, got ''")
    scheme, sep, rest = text.partition("://")
    if sep and scheme not in SCHEDULER_SCHEMES:
        raise ScenarioError(f"--scheduler: unknown scheme {scheme!r} in {address!r} "
                            f"(known: {', '.join(SCHEDULER_SCHEMES)})")
    if not (rest if sep else text).strip(":/"):
        raise ScenarioError(f"--scheduler: no host in {address!r}")


def store_out(path: Path, flag: str = "--out") -> None:
    """A store folder: creatable, not a file, not a symlink (its contents are the store's to check)."""
    safe_io.check_creatable(path, flag)
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"{flag}: {path} exists and is not a folder")


def executor_flags(args: argparse.Namespace) -> None:
    """--workers, --dask-local and --scheduler of batch and compare."""
    positive_int("--workers", args.workers, MAX_WORKERS)
    positive_int("--dask-local", args.dask_local, MAX_WORKERS)
    scheduler(args.scheduler)
    if args.workers is not None and (args.scheduler is not None or args.dask_local):
        raise ScenarioError("--workers: not with --scheduler or --dask-local (Dask decides its workers)")


def batch_args(args: argparse.Namespace) -> None:
    """Every flag of ``colony-abm batch``."""
    executor_flags(args)
    positive_int("--part-size", args.part_size)
    seconds("--connect-timeout", args.connect_timeout)
    store_out(args.out)


def compare_args(args: argparse.Namespace) -> None:
    """Every flag of ``colony-abm compare``."""
    executor_flags(args)
    positive_int("--replicates", args.replicates)
    if args.out is not None:
        store_out(args.out)


def report_folder(folder: Path, flag: str = "--out") -> None:
    """A report folder about to be written: neither it nor anything in it a symlink."""
    safe_io.refuse_symlink(folder, flag)
    if folder.is_dir():
        for entry in folder.iterdir():
            safe_io.refuse_symlink(entry, flag)
