"""colony_abm: the colony maintenance problem as a Mesa + SimPy agent-based model."""

from colony_abm.scenario import Scenario, load
from colony_abm.simulation import RunResult, run

__version__ = "0.1.0"

__all__ = ["RunResult", "Scenario", "__version__", "load", "run"]
