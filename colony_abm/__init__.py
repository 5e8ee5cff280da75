"""colony_abm: the colony maintenance problem as a Mesa + SimPy agent-based model.

    import colony_abm
    result = colony_abm.run("paper", seed=1)
    result.summary["survived"]

The packages, bottom to top (each imports only from its own layer and those below):
``runtime``, ``errors`` and ``fields`` (the validation engine); ``mechanisms``; ``config``
(a scenario, its mechanism looked up in the registry); ``core`` (the simulation); ``theory``
(the game and the regimes); ``runs`` (one replicate end to end); ``stats``; ``batch``,
``report``, ``tune`` and ``viz``; ``commands`` (the command line).
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from colony_abm.config import Scenario, load
    from colony_abm.runs.check import check_mechanism
    from colony_abm.runs.simulation import RunResult, run

from colony_abm.runtime import compiled_cache

compiled_cache.configure()  # before anything imports Numba: a folder per version of the compiled code

__version__ = metadata.version("colony_abm")

__all__ = ["RunResult", "Scenario", "__version__", "check_mechanism", "load", "run"]

# The API's names, imported at first use (so that `colony-abm --help` need not load the simulation).
_HOMES = {"RunResult": "colony_abm.runs.simulation", "run": "colony_abm.runs.simulation",
          "check_mechanism": "colony_abm.runs.check", "Scenario": "colony_abm.config", "load": "colony_abm.config"}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'colony_abm' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOMES[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
