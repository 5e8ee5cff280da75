"""Allocation mechanisms: how an idle robot decides whether to start foraging.

Every mechanism is a small object with one method, ``probability(n, theta,
n_present)``, registered by name in :mod:`colony_abm.mechanisms.registry`.
"""

from colony_abm.mechanisms.base import Mechanism, MechanismError, checked_probability
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.registry import build, names, register

__all__ = [
    "Mechanism",
    "MechanismError",
    "NegativeFeedback",
    "build",
    "checked_probability",
    "names",
    "register",
]
