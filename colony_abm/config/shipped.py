"""Files shipped with the package: the experiments and report recipes that commands default to.

A command that takes an experiment or a recipe accepts a path, or the name of a
shipped one (``cascade``, with or without ``.toml``), so that every command works
from any directory. A path that exists wins over a shipped name. The shipped files
live in ``colony_abm/config/experiments/`` and ``colony_abm/config/recipes/``
(the repository's ``experiments/`` and ``analysis/`` link to them).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from colony_abm.errors import ScenarioError

KINDS = ("experiments", "recipes")


def names(kind: str) -> list[str]:
    """The shipped files of ``kind`` ("experiments" or "recipes"), by name."""
    return sorted(p.name.removesuffix(".toml") for p in _folder(kind).iterdir() if p.name.endswith(".toml"))


def resolve(kind: str, given: str | Path, where: str) -> Path:
    """``given`` as a path when it exists, else the shipped file of that name; ``where`` names the option."""
    path = Path(given)
    if path.exists():
        return path
    name = path.name.removesuffix(".toml")
    if path.parent == Path(".") and name in names(kind):
        return _folder(kind) / f"{name}.toml"
    raise ScenarioError(f"{where}: no such file {given}, and no shipped {kind.removesuffix('s')} of that "
                        f"name (shipped: {', '.join(names(kind))})")


def _folder(kind: str) -> Path:
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    return Path(str(resources.files("colony_abm.config") / kind))
