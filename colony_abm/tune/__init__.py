"""Mechanism tuning: a parameter search for an objective, on common random numbers, recorded in a store.

``spec`` reads the tuning file, ``search`` runs Optuna's TPE one trial at a
time into the store, ``evaluate`` runs a trial's colony runs, ``command`` is
``colony-abm tune``.
"""

from colony_abm.tune.run import tune
from colony_abm.tune.search import Trial, best
from colony_abm.tune.spec import Tuning, load_tuning

__all__ = ["Trial", "Tuning", "best", "load_tuning", "tune"]
