"""Versions of Python and of the packages a run depends on, as a run's record and a store's manifest
keep them (importing nothing of them: a batch's parent asks without loading the simulation)."""

from __future__ import annotations

import platform
from importlib import metadata

VERSIONED = ("colony_abm", "mesa", "simpy", "numpy", "numba", "networkx", "pandas", "pyarrow",
             "matplotlib", "seaborn")


def versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
