"""The colony's energy store and the signal the robots read from it.

- J starts at ``initial`` and never exceeds ``capacity``;
- the trickle loss takes ``rate * dt`` every step, always;
- a delivery adds ``source energy - deficit`` (capped at capacity) and the
  robot's deficit is reset to 0;
- the system energy is J minus the deficits of the robots still present;
  theta = 1 - system energy / capacity; the colony fails the moment the
  system energy is <= 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np

Number = TypeVar("Number", float, np.ndarray)  # a float, or a NumPy array of them (a recorded column)


def urgency(level: Number, deficits: Number, capacity: float) -> Number:
    """theta = 1 - (J - deficits) / capacity, for one instant or for whole columns alike."""
    return 1.0 - (level - deficits) / capacity


@dataclass
class Colony:
    """The energy store J of the colony."""

    capacity: float
    level: float
    trickle_rate: float

    def trickle(self, dt: float) -> float:
        """Remove the trickle loss of one step; return the amount lost."""
        loss = self.trickle_rate * dt
        self.level -= loss
        return loss

    def deliver(self, brought: float) -> float:
        """Add ``brought`` (source energy minus the robot's deficit), capped; return the change."""
        before = self.level
        self.level = min(self.capacity, self.level + brought)
        return self.level - before

    def system_energy(self, deficits: float) -> float:
        """J minus the deficits of the robots still in the system."""
        return self.level - deficits

    def theta(self, deficits: float) -> float:
        """The urgency theta = 1 - s, with s = system energy / capacity."""
        return urgency(self.level, deficits, self.capacity)
