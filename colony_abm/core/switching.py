"""The robots' switching system with hysteresis, as one directed graph.

States are the nodes; each allowed transition is an edge carrying its
``cause`` (the event that may fire it) and its ``guard`` (the condition, as
the paper's diagram writes it). Every transition a robot makes is checked
against this graph by :func:`check`; the same graph draws the diagram.

There is no edge Forage -> Idle: a robot that has started foraging cannot
go back to Idle before it has delivered. That missing edge is the
hysteresis the paper discusses.
"""

from __future__ import annotations

from enum import IntEnum

import networkx as nx

from colony_abm.errors import TransitionError


class State(IntEnum):
    """A robot's behavioural state (stored as int8 in the swarm's arrays)."""

    IDLE = 0
    FORAGE = 1
    RETURN = 2
    REMOVED = 3

    @property
    def label(self) -> str:
        """The state's name as the paper writes it."""
        return self.name.capitalize()


ACTIVE = (State.FORAGE, State.RETURN)

# cause -> (from, to, guard)
_EDGES = {
    "draft": (State.IDLE, State.FORAGE, "u < p(n, θ)   [π(n, θ) > 0]"),
    "pickup": (State.FORAGE, State.RETURN, "source within r + v·dt"),
    "deliver_idle": (State.RETURN, State.IDLE, "delivery, stays home"),
    "deliver_forage": (State.RETURN, State.FORAGE, "delivery, u < p(n, θ)"),
}


def build_graph() -> nx.DiGraph:
    """The switching system: Idle, Forage, Return, plus Removed (the human)."""
    graph = nx.DiGraph(name="colony switching system")
    for state in State:
        graph.add_node(state, label=state.label)
    for cause, (src, dst, guard) in _EDGES.items():
        graph.add_edge(src, dst, cause=cause, guard=guard)
    for state in (State.IDLE, State.FORAGE, State.RETURN):
        graph.add_edge(state, State.REMOVED, cause="recruit", guard="recruited by the human")
    return graph


GRAPH = build_graph()
_ALLOWED = {(a, b, d["cause"]) for a, b, d in GRAPH.edges(data=True)}


def check(src: State, dst: State, cause: str) -> None:
    """Raise TransitionError unless ``src -> dst`` is an edge whose cause is ``cause``."""
    if (src, dst, cause) not in _ALLOWED:
        allowed = [d["cause"] for _, b, d in GRAPH.out_edges(src, data=True) if b == dst]
        why = f"only by {allowed[0]!r}" if allowed else "never"
        raise TransitionError(
            f"transition {State(src).label} -> {State(dst).label} by {cause!r} is not in the "
            f"switching system ({State(src).label} -> {State(dst).label} happens {why})")
