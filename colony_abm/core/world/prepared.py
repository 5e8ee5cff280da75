"""What a run takes from its scenario alone, prepared once per scenario object in a process.

A batch runs one scenario object for many seeds (one per design point); what
depends on the scenario and not on the seed is prepared at its first run and
reused by the next:

- the robots' start positions (:func:`colony_abm.core.world.layout.start_positions`),
  read only: each run copies them into its own swarm;
- the scenario's mechanism, once two runs' builds gave the very same instance (the registry
  shares a frozen mechanism among the builds of equal parameters): the next runs take it without
  building; a mechanism built anew at each call is built anew for each run, as before, and a
  scenario run once builds its mechanism once, as before.

Rules: an entry is found only for the very scenario object it was prepared
from (its id, and the object itself held, so the id is not reused while
remembered); the last :data:`KEPT` scenarios are kept, so a long batch of
many scenarios does not grow the memo. Each process has its own (a forked or
forkserver worker prepares its own at its first run): nothing is shared
between processes, and nothing a run writes is shared between runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from colony_abm.config import Scenario, build_mechanism
from colony_abm.core.world import layout
from colony_abm.runtime import memo

KEPT = 16  # scenarios remembered at most


@dataclass(eq=False)
class Prepared:
    """A scenario's seed-free parts of a run (see the module docstring)."""

    start: np.ndarray  # the robots' start positions, complex, read only
    shared: Any = None  # the scenario's mechanism, once two builds gave the same instance
    _last: Any = None  # the instance the last build gave

    def mechanism(self, scenario: Scenario) -> Any:
        """``build_mechanism(scenario)``: the shared instance once known, else a build."""
        if self.shared is not None:
            return self.shared
        built = build_mechanism(scenario)
        if built is self._last:
            self.shared = built
        self._last = built
        return built


_MEMO: dict[int, tuple[Scenario, Prepared]] = {}


def prepared(scenario: Scenario) -> Prepared:
    """The :class:`Prepared` parts of ``scenario``: remembered for this very object, else made now."""
    return memo.by_identity(_MEMO, scenario, lambda: _prepare(scenario), KEPT)


def _prepare(s: Scenario) -> Prepared:
    start = layout.start_positions(s.robots.count, s.arena.nest_radius, s.robots.radius)
    start.flags.writeable = False
    return Prepared(start)
