"""Allocation mechanisms: how an idle robot decides whether to start foraging.

Every mechanism is a small object with one method, ``probability(n, theta,
n_present)``, registered by name in :mod:`colony_abm.mechanisms.registry`; the contract is
:mod:`colony_abm.mechanisms.contract`, and :func:`colony_abm.check_mechanism` checks a mechanism
against it (it runs a simulation, so it lives above the core, in :mod:`colony_abm.runs.check`).
"""

from colony_abm.mechanisms.contract import (
    Assignment,
    Centralised,
    ColonyView,
    Decentralised,
    Decision,
    Mechanism,
    MechanismError,
    checked_assignment,
    checked_probabilities,
    checked_probability,
)
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.registry import build, names, register

__all__ = [
    "Assignment",
    "Centralised",
    "ColonyView",
    "Decentralised",
    "Decision",
    "Mechanism",
    "MechanismError",
    "NegativeFeedback",
    "build",
    "checked_assignment",
    "checked_probabilities",
    "checked_probability",
    "names",
    "register",
]
