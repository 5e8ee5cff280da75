"""A small on-disk cache for measurements that are slow to repeat and fixed by their inputs.

An entry is a JSON object stored under a key that names everything it depends on: the
caller's inputs, the package version and a fingerprint of the source files whose code
produced it (so an edited simulation never reads an old measurement). Rules:

- where: ``$COLONY_ABM_CACHE`` if set, else ``$XDG_CACHE_HOME/colony_abm``, else
  ``~/.cache/colony_abm``; ``COLONY_ABM_CACHE=off`` turns the cache off;
- an entry is written atomically (a reader sees it whole or not at all), so processes
  that share the cache (a batch's workers) never read half an entry;
- the cache is only an accelerator: an unreadable, corrupt or unwritable entry is
  treated as missing, and nothing fails because of it.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

ENV_VAR = "COLONY_ABM_CACHE"
OFF = "off"


def folder() -> Path | None:
    """Where entries live (the module docstring's rule), or None when the cache is off."""
    given = os.environ.get(ENV_VAR)
    if given == OFF:
        return None
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "colony_abm"


@functools.lru_cache(maxsize=16)
def fingerprint(files: tuple[str, ...]) -> str:
    """SHA-256 of the package version and the contents of ``files`` (paths inside the package)."""
    import colony_abm

    root = Path(colony_abm.__file__).parent
    digest = hashlib.sha256(colony_abm.__version__.encode())
    for name in files:
        for path in sorted(root.glob(name)):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def key(namespace: str, parts: Iterable[Any], code: tuple[str, ...]) -> str:
    """The entry's key: its namespace, the JSON of its inputs and the fingerprint of ``code``."""
    text = json.dumps([namespace, list(parts), fingerprint(code)], sort_keys=True, default=str)
    return f"{namespace}-{hashlib.sha256(text.encode()).hexdigest()[:32]}"


def get(name: str) -> dict[str, Any] | None:
    """The entry stored under ``name`` (from :func:`key`), or None (missing, off or unreadable)."""
    where = folder()
    if where is None:
        return None
    try:
        value = json.loads((where / f"{name}.json").read_text())
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def put(name: str, value: dict[str, Any]) -> None:
    """Store ``value`` under ``name``, atomically; quietly nothing if the cache is off or unwritable."""
    where = folder()
    if where is None:
        return
    path = where / f"{name}.json"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        where.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(value))
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
