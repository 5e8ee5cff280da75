"""Allocation mechanisms: how an idle robot decides whether to start foraging.

Every mechanism is a small object with one method, ``probability(n, theta,
n_present)``, registered by name in :mod:`colony_abm.mechanisms.registry`.
"""

from colony_abm.mechanisms.base import (
    Centralised,
    Decentralised,
    Decision,
    Mechanism,
    MechanismError,
    checked_assignment,
    checked_probabilities,
    checked_probability,
)
from colony_abm.mechanisms.check import check_mechanism
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.registry import build, names, register

__all__ = [
    "Centralised",
    "Decentralised",
    "Decision",
    "Mechanism",
    "MechanismError",
    "NegativeFeedback",
    "build",
    "check_mechanism",
    "checked_assignment",
    "checked_probabilities",
    "checked_probability",
    "names",
    "register",
]
