"""Where Numba keeps the compiled kernels: one folder per fingerprint of the code that is compiled.

Numba's own check (``cache=True``) looks only at the file of the function it
loads: a kernel that calls a function of another file would keep that
function's old machine code after the other file changed (a ``git pull``,
an edit), and run it. So, unless ``NUMBA_CACHE_DIR`` is set, importing
``colony_abm`` points Numba at ``$XDG_CACHE_HOME/colony_abm/numba/<fingerprint>``
(``~/.cache`` without XDG_CACHE_HOME), the fingerprint of every source file
under ``core/`` and ``mechanisms/`` and of any other file of the package
that mentions Numba: any change to them compiles afresh, into a new folder.
The newest :data:`KEEP` folders are kept; an older one is removed unless a
live process uses it (each process marks its folder, ``.in-use-HOST-PID``:
a long run of one version is never robbed of its kernels by the start of
another's, mid-compilation). Rules:

- a ``NUMBA_CACHE_DIR`` the user set is left alone;
- if Numba was imported before ``colony_abm``, its configuration is already
  read: nothing changes (Numba's own check applies);
- this is an accelerator's address only: nothing fails if the folder cannot be made.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import socket
import sys
import time
from pathlib import Path

ENV_VAR = "NUMBA_CACHE_DIR"
KEEP = 4
MARK = ".in-use-"
FOREIGN_MARK_LIFE = 86400.0   # s: a mark of another host's process counts as live this long
ROOT = Path(__file__).resolve().parents[1]


def fingerprint(root: Path = ROOT) -> str:
    """SHA-256 (16 hex digits) of the paths and contents of the package's compiled code."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        data = path.read_bytes()
        inside = path.relative_to(root).parts[0] in {"core", "mechanisms"}
        if inside or b"numba" in data:
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(data)
    return digest.hexdigest()[:16]


def folder() -> Path:
    """The parent of the fingerprinted folders."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "colony_abm" / "numba"


def configure() -> str | None:
    """Point Numba at this code's folder (the module docstring's rules); the folder, or None if left alone."""
    if os.environ.get(ENV_VAR) or "numba" in sys.modules:
        return None
    try:
        where = folder() / fingerprint()
        where.mkdir(parents=True, exist_ok=True)
        _mark(where)
        os.utime(where)
        _prune(where.parent)
    except (OSError, RuntimeError):  # no writable cache folder, or no home to put it in
        return None
    os.environ[ENV_VAR] = str(where)
    return str(where)


def _mark(where: Path) -> None:
    """Mark ``where`` as used by this process; forget the marks of this host's processes that ended."""
    for mark in where.glob(f"{MARK}*"):
        if not _live(mark):
            mark.unlink(missing_ok=True)
    (where / f"{MARK}{socket.gethostname()}-{os.getpid()}").touch()


def _live(mark: Path) -> bool:
    """Whether the process that made ``mark`` may still run (this host: by its pid; another: by its age)."""
    host, _, pid = mark.name[len(MARK):].rpartition("-")
    if host != socket.gethostname():
        try:
            return time.time() - mark.stat().st_mtime < FOREIGN_MARK_LIFE
        except OSError:
            return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, ValueError):
        return True
    return True


def _prune(parent: Path) -> None:
    """Remove all but the KEEP most recently used folders that no live process uses (best effort)."""
    folders = sorted((p for p in parent.iterdir() if p.is_dir()), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in folders[KEEP:]:
        if not any(_live(mark) for mark in old.glob(f"{MARK}*")):
            shutil.rmtree(old, ignore_errors=True)
