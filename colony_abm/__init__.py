"""colony_abm: the colony maintenance problem as a Mesa + SimPy agent-based model.

    import colony_abm
    result = colony_abm.run("paper", seed=1)
    result.summary["survived"]

The packages, bottom to top (each imports only from its own layer and those below):
``runtime`` and ``errors``; ``config``, ``mechanisms`` and ``core`` (the simulation);
``theory`` (the game and the regimes); ``runs`` (one replicate end to end); ``batch``,
``stats``, ``report`` and ``viz``; ``commands`` (the command line).
"""

from importlib import metadata

from colony_abm.config import Scenario, load
from colony_abm.runs.check import check_mechanism
from colony_abm.runs.simulation import RunResult, run

__version__ = metadata.version("colony_abm")

__all__ = ["RunResult", "Scenario", "__version__", "check_mechanism", "load", "run"]
