"""The switching system with hysteresis, as a graph every transition must follow."""

from __future__ import annotations

import pytest

from colony_abm import run
from colony_abm.core.world.switching import GRAPH, State, allowed, build_graph, check, triples
from colony_abm.errors import TransitionError


def test_the_graph_has_exactly_the_papers_transitions_plus_the_human():
    edges = {(u, v, d["cause"]) for u, v, d in GRAPH.edges(data=True)}
    assert edges == {
        (State.IDLE, State.FORAGE, "draft"),
        (State.FORAGE, State.RETURN, "pickup"),
        (State.RETURN, State.IDLE, "deliver_idle"),
        (State.RETURN, State.FORAGE, "deliver_forage"),
        (State.IDLE, State.REMOVED, "recruit"),
        (State.FORAGE, State.REMOVED, "recruit"),
        (State.RETURN, State.REMOVED, "recruit"),
    }


@pytest.mark.parametrize("tasks", [("forage",), ("forage", "survey")])
def test_the_triples_check_reads_are_the_graphs_edges(tasks):
    assert triples(tasks) == allowed(build_graph(tasks))


def test_a_refused_transition_is_explained_from_the_graph_it_was_checked_against():
    surveying = build_graph(("forage", "survey"))
    with pytest.raises(TransitionError, match="only by 'survey_end'"):
        check(State.SURVEY, State.IDLE, "draft", surveying, allowed(surveying))


def test_no_forage_to_idle_edge_is_the_hysteresis():
    assert not GRAPH.has_edge(State.FORAGE, State.IDLE)
    with pytest.raises(TransitionError, match="Forage -> Idle"):
        check(State.FORAGE, State.IDLE, "draft")


def test_an_edge_taken_by_the_wrong_cause_is_refused():
    with pytest.raises(TransitionError, match="only by 'pickup'"):
        check(State.FORAGE, State.RETURN, "draft")


def test_removed_robots_never_come_back():
    assert GRAPH.out_degree(State.REMOVED) == 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_transition_of_a_run_is_an_edge_of_the_graph(paper, seed):
    events = run(paper, seed=seed).events
    moves = events[events["from_state"] != "-"]
    labels = {s.label: s for s in State}
    for src, dst, kind in moves[["from_state", "to_state", "kind"]].itertuples(index=False):
        check(labels[src], labels[dst], kind)  # raises if not an edge
    assert len(moves) > 50


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_forager_goes_idle_only_through_a_delivery(paper, seed):
    events = run(paper, seed=seed).events
    for _, history in events[events["robot"] >= 0].groupby("robot"):
        kinds = history["kind"].tolist()
        states = history["to_state"].tolist()
        for i, (kind, state) in enumerate(zip(kinds, states, strict=True)):
            if state == "Idle":
                assert kind == "deliver_idle"
                assert kinds[i - 1] == "delivery"
