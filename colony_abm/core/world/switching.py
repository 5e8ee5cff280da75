"""The robots' switching system with hysteresis, as one directed graph.

States are the nodes; each allowed transition is an edge carrying its
``cause`` (the event that may fire it) and its ``guard`` (the condition, as
the paper's diagram writes it). Every transition a robot makes is checked
against this graph by :func:`check`; the same graph draws the diagram.

There is no edge Forage -> Idle: a robot that has started foraging cannot
go back to Idle before it has delivered. That missing edge is the
hysteresis the paper discusses.

A colony with a survey task (:func:`build_graph` with ``"survey"`` among its
tasks) adds the state Survey: Idle -> Survey by the mechanism, Survey -> Idle
by the surveyor's own stopping rule (it has restored ``patrol`` cells and every
cell near it is covered to ``release``), never Survey -> Forage or Return ->
Survey: a surveyor stops before it forages, a forager delivers before it surveys.

The one-task graph :data:`GRAPH` is built (and networkx imported) at its first use, not at import:
:func:`check` tests a transition against the triples of :data:`_EDGES` and reads the graph only to
explain a refusal, so a run never imports networkx (0.12 s of every process's start, a batch's
forkserver's included). tests/test_switching.py checks that the triples are the graph's.
"""

from __future__ import annotations

from enum import IntEnum
from functools import cache
from typing import TYPE_CHECKING

from colony_abm.errors import TransitionError

if TYPE_CHECKING:
    import networkx as nx


class State(IntEnum):
    """A robot's behavioural state (stored as int8 in the swarm's arrays)."""

    IDLE = 0
    FORAGE = 1
    RETURN = 2
    REMOVED = 3
    SURVEY = 4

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


# the survey task's edges: cause -> (from, to, guard)
_SURVEY_EDGES = {
    "survey_start": (State.IDLE, State.SURVEY, "u in the survey's\nshare of p(n, θ)"),
    "survey_end": (State.SURVEY, State.IDLE, "patrolled ≥ patrol cells,\nall near ≥ release"),
}
_TASK_STATES = {"forage": (State.FORAGE, State.RETURN), "survey": (State.SURVEY,)}


def build_graph(tasks: tuple[str, ...] = ("forage",)) -> nx.DiGraph:
    """The switching system of a colony with ``tasks``: Idle, each task's states, plus Removed (the human)."""
    import networkx as nx

    graph = nx.DiGraph(name="colony switching system")
    working = [s for task in tasks for s in _TASK_STATES[task]]
    for state in sorted({State.IDLE, *working, State.REMOVED}):
        graph.add_node(state, label=state.label)
    edges = {**_EDGES, **(_SURVEY_EDGES if "survey" in tasks else {})}
    for cause, (src, dst, guard) in edges.items():
        graph.add_edge(src, dst, cause=cause, guard=guard)
    for state in (State.IDLE, *working):
        graph.add_edge(state, State.REMOVED, cause="recruit", guard="recruited by the human")
    _check_graph(graph)
    return graph


def _check_graph(graph: nx.DiGraph) -> None:
    """Every working state is reached from Idle and leads back to it; Removed is final; no Forage -> Idle."""
    import networkx as nx

    for state in graph.nodes:
        if state in (State.IDLE, State.REMOVED):
            continue
        if not (nx.has_path(graph, State.IDLE, state) and nx.has_path(graph, state, State.IDLE)):
            raise ValueError(f"switching graph: {State(state).label} is not on a cycle through Idle")
    if graph.out_degree(State.REMOVED) or graph.has_edge(State.FORAGE, State.IDLE):
        raise ValueError("switching graph: Removed must be final and Forage -> Idle absent (the hysteresis)")


@cache
def _one_task() -> nx.DiGraph:
    """The one-task graph, built once."""
    return build_graph()


def __getattr__(name: str):
    """``GRAPH``, the one-task switching system, built at its first read (the module docstring)."""
    if name == "GRAPH":
        return _one_task()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def triples(tasks: tuple[str, ...] = ("forage",)) -> frozenset[tuple[int, int, str]]:
    """The transitions of :func:`build_graph` (``tasks``) as (from, to, cause) triples, without building it."""
    working = [s for task in tasks for s in _TASK_STATES[task]]
    edges = {**_EDGES, **(_SURVEY_EDGES if "survey" in tasks else {})}
    recruit = {(int(state), int(State.REMOVED), "recruit") for state in (State.IDLE, *working)}
    return frozenset({(int(src), int(dst), cause) for cause, (src, dst, _) in edges.items()} | recruit)


def allowed(graph: nx.DiGraph) -> frozenset[tuple[int, int, str]]:
    """The graph's transitions as (from, to, cause) triples, for :func:`check`."""
    return frozenset((a, b, d["cause"]) for a, b, d in graph.edges(data=True))


_ALLOWED = triples()


def check(src: State, dst: State, cause: str, graph: nx.DiGraph | None = None,
          edges: frozenset[tuple[int, int, str]] = _ALLOWED) -> None:
    """Raise TransitionError unless ``src -> dst`` is an edge of ``graph`` (``edges``: its triples) by ``cause``.

    ``graph`` None is :data:`GRAPH` (``edges`` then its triples, the default).
    """
    if (src, dst, cause) not in edges:
        if graph is None:
            graph = _one_task()
        allowed = [d["cause"] for _, b, d in graph.out_edges(src, data=True) if b == dst] if src in graph else []
        why = f"only by {allowed[0]!r}" if allowed else "never"
        raise TransitionError(
            f"transition {State(src).label} -> {State(dst).label} by {cause!r} is not in the "
            f"switching system ({State(src).label} -> {State(dst).label} happens {why})")
