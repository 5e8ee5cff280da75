"""The robots: one set of arrays for the swarm, and Mesa agents that are views into it.

State that every robot has (position, state, memory, energy deficit, maximum
speed) lives in NumPy arrays owned by :class:`Swarm`, so the kinematic step is
vectorised.
A :class:`Robot` is a ``mesa.Agent`` whose attributes read and write its own
row of those arrays. Positions are complex numbers ``x + iy``: one array op
gives every distance; :attr:`Swarm.xy` is the same memory as an (N, 2) view.

A robot changes state only through :meth:`ColonyModel.switch` (the agent's
:meth:`Robot.switch` is its door to it), which checks the switching graph and
records the transition.
"""

from __future__ import annotations

import itertools
import weakref
from typing import TYPE_CHECKING

import mesa
import numpy as np

from colony_abm.core.switching import State

if TYPE_CHECKING:
    from colony_abm.core.model import ColonyModel


class Swarm:
    """The arrays of N robots' shared state, as rows of four blocks.

    The compiled kinematic step takes the blocks, not the rows: for the
    paper's 12 robots a call costs more in argument checking than in work,
    and each argument costs the same whatever its size. Every named array
    (``z``, ``state``, ``deficit``...) is a row of a block: read and write
    the rows in place, never rebind them.
    """

    def __init__(self, n: int) -> None:
        # z, memory, then the step's work rows (wanted displacement, position before the step)
        self.points = np.zeros((4, n), dtype=np.complex128)
        # deficit, odometer (metres moved in total), maximum speed (m/s, each its own), then the
        # step's two uniform draws per robot (decision, random walk)
        self.reals = np.zeros((5, n), dtype=np.float64)
        self.codes = np.zeros((3, n), dtype=np.int8)  # state, separation role, the step's event
        # has memory; restless: moved since the last separation (its memory of who moved)
        self.flags = np.zeros((2, n), dtype=bool)
        self.event_source = np.zeros(n, dtype=np.int64)  # the source of a PICKUP event
        self.z, self.memory = self.points[0], self.points[1]
        self.deficit, self.distance, self.max_speed = self.reals[0], self.reals[1], self.reals[2]
        self.uniforms, self.decision_draws = self.reals[3:5], self.reals[3]
        self.state, self.role, self.event = self.codes[0], self.codes[1], self.codes[2]
        self.has_memory, self.restless = self.flags[0], self.flags[1]
        self.restless[:] = True  # before the first separation, anyone may have moved
        self.cost = np.ones(n, dtype=np.float64)  # each robot's own cost c_a

    @property
    def xy(self) -> np.ndarray:
        """Positions as an (N, 2) float view of the complex array."""
        return self.z.view(np.float64).reshape(-1, 2)

    @property
    def present(self) -> np.ndarray:
        """Mask of robots still in the system."""
        return self.state != State.REMOVED

    def count(self, state: State) -> int:
        """How many robots are in ``state``."""
        return int(np.count_nonzero(self.state == state))


class _WeakIdCounters(weakref.WeakKeyDictionary):
    """Per-model unique_id counters that do not keep models alive.

    Mesa 3.3 keeps its counters in a class-level ``defaultdict`` keyed by the
    model, so every model ever built stays in memory; a batch of thousands of
    runs would grow without bound. Mesa looks the counters up as
    ``self._ids[model]``, so a weak mapping on the subclass replaces it.
    """

    def __getitem__(self, model: mesa.Model) -> itertools.count:
        try:
            return super().__getitem__(model)
        except KeyError:
            counter = itertools.count(1)
            self[model] = counter
            return counter


class Robot(mesa.Agent):
    """One robot; its attributes are views into the model's :class:`Swarm`."""

    _ids = _WeakIdCounters()

    def __init__(self, model: ColonyModel, index: int) -> None:
        self.index = index
        super().__init__(model)

    @property
    def pos(self) -> np.ndarray:
        """(x, y) in metres: a view into the swarm's position array."""
        return self.model.swarm.xy[self.index]

    @pos.setter
    def pos(self, value: None) -> None:
        # Mesa's Agent.__init__ sets pos = None; robots move only through the kinematic step.
        if value is not None:
            raise AttributeError("robots move only through the kinematic step")

    @property
    def state(self) -> State:
        """The robot's behavioural state."""
        return State(int(self.model.swarm.state[self.index]))

    @property
    def deficit(self) -> float:
        """Energy spent moving since the last delivery."""
        return float(self.model.swarm.deficit[self.index])

    @property
    def cost(self) -> float:
        """The robot's own cost of foraging c_a."""
        return float(self.model.swarm.cost[self.index])

    @property
    def memory(self) -> np.ndarray | None:
        """The remembered point (x, y), or None when the memory is empty."""
        swarm = self.model.swarm
        if not swarm.has_memory[self.index]:
            return None
        m = swarm.memory[self.index]
        return np.array([m.real, m.imag])

    def switch(self, to: State, cause: str, amount: float = np.nan) -> None:
        """Change state by ``cause`` (through :meth:`ColonyModel.switch`, which checks the graph and records it)."""
        self.model.switch(self.index, to, cause, amount)
