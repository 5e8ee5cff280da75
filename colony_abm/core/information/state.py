"""The information model of a run: the robots' beliefs as arrays, their settings, and what Python reads of them.

:class:`Beliefs` holds what :mod:`colony_abm.core.information.beliefs` updates in
compiled code (each robot's n and theta, the graph's settings, the lost
messages of the last kernel call) and is the model's door to them: the
decisions read :attr:`Beliefs.n` and :attr:`Beliefs.theta`, a delivery
hands the carried theta over (:meth:`Beliefs.read_at_delivery`), the
recorder takes :attr:`Beliefs.statistics` per row, and the viewer and
analysis read the graph as networkx (:meth:`Beliefs.graph`). A
``broadcast`` run has no Beliefs: :func:`beliefs_of` returns None and the
run is the same, bit for bit, as before information models existed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from colony_abm.core.information import beliefs as compiled
from colony_abm.core.world.switching import State

if TYPE_CHECKING:
    import networkx as nx

    from colony_abm.config import Scenario
    from colony_abm.core.recording import EventLog

BELIEF_COLUMNS = ("belief_n_error", "belief_n_spread", "belief_theta_error", "belief_theta_spread")
GRAPH_COLUMNS = ("graph_components", "graph_mean_degree")
LOST_KIND = "message_lost"
DRAWN_COMPLETE = 300  # a complete graph of more robots is not drawn (its edges would hide the arena)
_MODELS = {"broadcast": compiled.BROADCAST, "delayed": compiled.DELAYED, "local": compiled.LOCAL}
_GRAPHS = {"disc": compiled.DISC, "nearest": compiled.NEAREST, "given": compiled.GIVEN}


def delay_steps(latency: float, dt: float) -> int:
    """Steps from a broadcast to its arrival: the first step at or after ``latency`` seconds."""
    return max(0, math.ceil(latency / dt - 1e-9))


def given_links(n: int, edges: list) -> np.ndarray:
    """The given undirected edges as one array: CSR heads (n + 1), then each robot's neighbours ascending."""
    heard: list[set[int]] = [set() for _ in range(n)]
    for i, j in edges:
        heard[i].add(j)
        heard[j].add(i)
    heads = np.cumsum([0] + [len(h) for h in heard])
    links = [j for h in heard for j in sorted(h)]
    return np.concatenate([heads, np.asarray(links, dtype=np.int64)]).astype(np.int64)


class Beliefs:
    """Each robot's n and theta, and the settings of how they are updated (see :mod:`.beliefs`)."""

    def __init__(self, scenario: Scenario, dt: float, theta0: float, n_active: int) -> None:
        info, n = scenario.information, scenario.robots.count
        self.columns = BELIEF_COLUMNS + (GRAPH_COLUMNS if info.model == "local" else ())
        self.settings = np.zeros(compiled.SETTINGS)
        delay = delay_steps(info.latency, dt)
        beacon = scenario.arena.nest_radius if info.beacon_range < 0 else info.beacon_range
        complete = info.model == "local" and info.graph == "disc" and info.radius >= 2 * scenario.arena.radius
        self.settings[[compiled.MODEL, compiled.DELAY, compiled.LOSS, compiled.GRAPH, compiled.RADIUS, compiled.K,
                       compiled.ESTIMATE, compiled.MIX, compiled.THETA_SOURCE, compiled.BEACON_RANGE,
                       compiled.COMPLETE, compiled.DT, compiled.LOST_CAPACITY]] = [
            _MODELS[info.model], delay, info.loss, _GRAPHS[info.graph], info.radius, info.neighbours,
            0 if info.estimate == "count" else 1, info.mix, 0 if info.theta == "beacon" else 1, beacon,
            1.0 if complete else 0.0, dt, max(4096, 4 * n)]
        self.rows = np.zeros((compiled.ROWS, n))
        self.rows[compiled.N] = n_active
        self.rows[compiled.THETA] = theta0
        self.rows[compiled.SHARE] = n_active / n
        self.history = np.zeros((delay + 1, 2))
        self.given = given_links(n, info.edges) if info.graph == "given" else np.zeros(n + 1, dtype=np.int64)
        self.lost = np.zeros((int(self.settings[compiled.LOST_CAPACITY]), 2), dtype=np.int64)
        self.scratch = np.zeros(compiled.scratch_size(n), dtype=np.int64)
        self.local = info.model == "local"

    @property
    def n(self) -> np.ndarray:
        """Each robot's belief of n (the robots in Forage or Return): a view, updated in place."""
        return self.rows[compiled.N]

    @property
    def theta(self) -> np.ndarray:
        """Each robot's belief of theta: a view, updated in place."""
        return self.rows[compiled.THETA]

    @property
    def statistics(self) -> np.ndarray:
        """The last update's figures, in :attr:`columns` order (errors' mean and spread; components, degree)."""
        return self.settings[list(compiled.STATISTICS[: len(self.columns)])]

    def start(self, status: np.ndarray, z: np.ndarray, n_active: int, theta: float) -> None:
        """The statistics of t = 0 (beliefs start at the truth; the graph of the starting positions)."""
        present = int(np.count_nonzero(status != State.REMOVED))
        compiled.errors(status, n_active, theta, self.settings, self.rows)
        if self.local and self.settings[compiled.GRAPH] == compiled.DISC and not self.settings[compiled.COMPLETE]:
            # room for twice the links of the packed start (the densest the nest gets), so that a step's
            # graph is listed once, not listed again into an array of its own
            _, links = compiled.graph(z, status, self.settings, self.given, self.scratch)
            if 4 * links.size > self.scratch.size - z.size - 1:  # links and pairs, each twice the start's
                self.scratch = np.zeros(z.size + 1 + 4 * links.size, dtype=np.int64)
        if self.local:
            heads, links = compiled.graph(z, status, self.settings, self.given, self.scratch.copy())
            compiled.connectivity(status, present, heads, links, self.settings[compiled.COMPLETE] > 0,
                                   self.settings)

    def read_at_delivery(self, i: int, theta: float, t: float) -> None:
        """A delivering robot reads theta at the nest (the value it then carries: ``theta = "carried"``)."""
        if self.local and self.settings[compiled.THETA_SOURCE] == compiled.CARRIED:
            self.rows[compiled.THETA, i], self.rows[compiled.STAMP, i] = theta, t

    def flush(self, log: EventLog, dt: float) -> None:
        """Move the lost messages the kernel recorded into the event log (one event per robot and message)."""
        count = int(self.settings[compiled.LOST])
        for s, robot in self.lost[:count].tolist():
            log.event(s * dt, robot, LOST_KIND)
        self.settings[compiled.LOST] = 0

    def links(self, z: np.ndarray, status: np.ndarray) -> list[tuple[int, int]]:
        """The graph's edges now, each once as (i, j) with i < j (a complete graph listed in full)."""
        if not self.local:
            return []
        present = np.flatnonzero(status != State.REMOVED).tolist()
        if self.settings[compiled.COMPLETE] > 0:
            return [(i, j) for a, i in enumerate(present) for j in present[a + 1:]]
        heads, links = compiled.graph(z, status, self.settings, self.given, self.scratch.copy())
        return sorted({(min(i, int(j)), max(i, int(j))) for i in present for j in links[heads[i]:heads[i + 1]]})

    def drawn_links(self, z: np.ndarray, status: np.ndarray) -> np.ndarray | None:
        """The edges a picture draws (E x 2), or None: not local, or a complete graph too large to draw."""
        present = int(np.count_nonzero(status != State.REMOVED))
        if not self.local or (self.settings[compiled.COMPLETE] > 0 and present > DRAWN_COMPLETE):
            return None
        return np.asarray(self.links(z, status), dtype=np.int64).reshape(-1, 2)

    def graph(self, z: np.ndarray, status: np.ndarray) -> nx.Graph:
        """The communication graph now, as networkx (robots present as nodes, edges undirected; networkx is
        imported here, at the first graph: a run never needs it)."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(np.flatnonzero(status != State.REMOVED).tolist())
        g.add_edges_from(self.links(z, status))
        return g


def beliefs_of(scenario: Scenario, dt: float, theta0: float, n_active: int) -> Beliefs | None:
    """The run's beliefs, or None for ``broadcast`` (every robot knows the truth)."""
    if scenario.information.model == "broadcast":
        return None
    return Beliefs(scenario, dt, theta0, n_active)
