"""The mechanism contract, and the framework's check of what a mechanism returns."""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

from colony_abm.errors import ColonyError


class MechanismError(ColonyError, ValueError):
    """A mechanism returned something that is not a probability."""


@runtime_checkable
class Mechanism(Protocol):
    """What an allocation mechanism must provide.

    ``probability`` is called once per step with what every idle robot knows:
    ``n``, the number of *other* robots in Forage or Return; ``theta``, the
    urgency 1 - s; and ``n_present``, the robots still in the system. It
    returns the probability that an idle robot starts foraging. The framework
    draws the randomness; a mechanism never does.

    ``equilibrium`` is the expected number of foragers the mechanism aims for
    at ``theta`` (n* for the paper's game), capped at ``n_present``.

    ``notes`` lists facts a user should be told about the parameters (for
    example, an assumption of the paper that they break), one line each.
    """

    name: str

    def probability(self, n: int, theta: float, n_present: int) -> float: ...

    def equilibrium(self, theta: float, n_present: int) -> float: ...

    def notes(self) -> list[str]: ...


def checked_probability(mechanism: Mechanism, n: int, theta: float, n_present: int) -> float:
    """Call the mechanism and reject a NaN or a value outside [0, 1] at once, naming it."""
    p = mechanism.probability(n, theta, n_present)
    if not 0.0 <= p <= 1.0:  # also false for NaN
        raise MechanismError(
            f"mechanism {mechanism.name!r} returned p = {p!r} for n = {n}, theta = {theta!r}, "
            f"n_present = {n_present}; a probability must lie in [0, 1]")
    return float(p)


def finite_or_inf(value: float) -> float:
    """``value`` unless it is NaN, which becomes +inf (an unbounded equilibrium)."""
    return math.inf if math.isnan(value) else value
