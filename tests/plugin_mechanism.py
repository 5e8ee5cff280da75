"""A user's own mechanism, in a module of its own: what a scenario names as ``plugin_mechanism:Quota``.

It is not registered anywhere: a scenario (or an experiment's level) names it by
module and class, and every process that runs it imports this module on demand.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from colony_abm.mechanisms import Decentralised

BUILT: list[Quota] = []  # every instance built in this process, in order (the tests count them)


@dataclass(frozen=True)
class Quota(Decentralised):
    """Forage with probability ``rate`` while fewer than ``quota`` robots are out and theta >= ``alarm``."""

    quota: float = 4.0
    rate: float = 0.2
    alarm: float = 0.3

    name: ClassVar[str] = "quota"
    feedback: ClassVar[str] = "negative"

    def __post_init__(self) -> None:
        BUILT.append(self)

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        return self.rate if n < self.quota and theta >= self.alarm else 0.0

    def equilibrium(self, theta: float, n_present: int) -> float:
        return float(min(self.quota, n_present)) if theta >= self.alarm else 0.0


def not_a_mechanism() -> None:
    """A function: a scenario naming it is refused."""
