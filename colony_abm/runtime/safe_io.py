"""Reading inputs and writing outputs safely.

Reading: every file a command reads goes through :func:`read_text` (whole
UTF-8 text, no NUL byte, at most :data:`MAX_INPUT_BYTES`), :func:`read_toml`
or :func:`read_json`, so a binary, UTF-16 or malformed file is one line
naming the file.

Writing: nothing is written in place. A file is written to a temporary
sibling (``.NAME.tmp-PID...``) and moved over its target with ``os.replace``;
a folder of outputs is built as a temporary sibling folder and renamed into
place (:func:`staged_folder`). A failure (a full disk) removes the temporary
file or folder, so nothing truncated is ever left under the target's name.
Symlinks are never followed: an output path, or a store's entry, that is a
symlink is refused. Stale temporary siblings of an earlier, killed process
are removed on the next start.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from colony_abm.errors import ScenarioError

MAX_INPUT_BYTES = 16 * 2**20
TMP_MARK = ".tmp-"


class OutputError(ScenarioError):
    """An output cannot be written where asked (exists, is a symlink, cannot be created, disk full)."""


# ---------------------------------------------------------------- reading


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path``; one line naming ``what`` and the file if it is not that."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"{what}: no such file {p}")
    try:
        size = p.stat().st_size
        if size > MAX_INPUT_BYTES:
            raise ScenarioError(f"{what}: {p} is {size} bytes, more than an input file may be "
                                f"({MAX_INPUT_BYTES})")
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{what}: cannot read {p} ({exc.strerror or exc})") from None
    if b"\0" in raw:
        raise ScenarioError(f"{what}: {p} is not a text file (it holds NUL bytes: binary or UTF-16?)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{what}: {p} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                            f"{exc.start})") from None


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The TOML table of ``path``; one line naming ``what`` and the file if it is not valid TOML."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{what}: {path} is not valid TOML: {exc}") from None


def read_json(path: str | Path, what: str) -> dict[str, Any]:
    """The JSON object of ``path``; one line naming ``what`` and the file if it is not one."""
    text = read_text(path, what)
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise ScenarioError(f"{what}: {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{what}: {path} must hold a JSON object, got {type(data).__name__}")
    return data


# ---------------------------------------------------------------- checking outputs


def refuse_symlink(path: Path, flag: str) -> None:
    """Refuse ``path`` if it is a symlink (outputs never follow one)."""
    if path.is_symlink():
        raise OutputError(f"{flag}: {path} is a symlink; outputs never follow symlinks")


def check_creatable(path: Path, flag: str) -> None:
    """Refuse a ``path`` that cannot be created: its nearest existing ancestor must be a writable folder."""
    refuse_symlink(path, flag)
    parent = path.parent
    while not parent.exists():
        if parent.is_symlink():  # a dangling link
            raise OutputError(f"{flag}: {parent} is a broken symlink")
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{flag}: cannot create {path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{flag}: cannot create {path}: {parent} is not writable")


def check_out_folder(path: Path, flag: str = "--out", force: bool = False) -> None:
    """An output folder: creatable, not a file, not a symlink, and empty unless ``force``."""
    check_creatable(path, flag)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag}: {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise OutputError(f"{flag}: {path} is not empty (add --force to replace it whole)")


def check_out_file(path: Path, flag: str = "--out") -> None:
    """An output file: creatable, not a folder, not a symlink (an existing file is replaced)."""
    check_creatable(path, flag)
    if path.is_dir():
        raise OutputError(f"{flag}: {path} is a folder")


# ---------------------------------------------------------------- writing


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}{TMP_MARK}{os.getpid()}{path.suffix}")


def clean_stale(path: Path) -> None:
    """Remove the temporary siblings of ``path`` left by processes that no longer run."""
    folder = path.parent
    if not folder.is_dir():
        return
    prefix = f".{path.name}{TMP_MARK}"
    for entry in folder.iterdir():
        if not entry.name.startswith(prefix):
            continue
        pid = entry.name[len(prefix):].split(".", 1)[0]
        if pid.isdigit() and not alive(int(pid)):
            _remove(entry)


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists (a zombie counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def atomic_write(path: Path, write: Callable[[Path], Any], flag: str = "--out") -> Path:
    """Write ``path`` through ``write(tmp)`` on a temporary sibling, flushed, then moved into place."""
    refuse_symlink(path, flag)
    clean_stale(path)
    tmp = _tmp_name(path)
    _remove(tmp)
    try:
        write(tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise
    return path


@contextmanager
def staged_folder(path: Path, force: bool = False, flag: str = "--out") -> Iterator[Path]:
    """A temporary sibling folder to fill; renamed to ``path`` if the block succeeds, else removed.

    An existing ``path`` is replaced whole (the caller has checked it is empty
    or that ``--force`` was given).
    """
    check_out_folder(path, flag, force=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(path)
    tmp = _tmp_name(path)
    _remove(tmp)
    tmp.mkdir()
    try:
        yield tmp
        old = path.with_name(f".{path.name}{TMP_MARK}{os.getpid()}.old")
        if path.exists():
            os.replace(path, old)
        os.replace(tmp, path)
        _remove(old)
    except BaseException:
        _remove(tmp)
        raise


def describe_os_error(exc: OSError) -> str:
    """One line for an operating-system error while writing (a full disk says so)."""
    if exc.errno == errno.ENOSPC:
        return f"no space left on the device writing {exc.filename or 'the output'}"
    where = f" ({exc.filename})" if exc.filename else ""
    return f"{exc.strerror or exc}{where}"
