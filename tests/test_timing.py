"""The order within a step: the published simulation's conventions, and colony_abm's former ones."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm.core import model as model_module
from colony_abm.core.model import ColonyModel
from colony_abm.core.world.switching import State
from colony_abm.mechanisms import compiled


def steps_of(model, kind):
    """The steps at which events of ``kind`` happened, with their robots."""
    events = model.log.frame()
    rows = events[events["kind"] == kind]
    return [(round(t / model.dt), int(r)) for t, r in zip(rows["t"], rows["robot"], strict=True)]


def trace(model, watch):
    """Record each step's positions and states (row k: after step k)."""
    z, state = [], []
    watch(model, lambda m, k: (z.append(m.swarm.z.copy()), state.append(m.swarm.state.copy())))
    return z, state


@pytest.mark.parametrize("draft_moves", ["next_step", "same_step"])
def test_a_drafted_robot_starts_moving_in_the_next_step_or_at_once(short, watch, draft_moves):
    model = ColonyModel(short.replace({"timing.draft_moves": draft_moves}), seed=3)
    z, _ = trace(model, watch)
    model.run()
    drafts = steps_of(model, "draft")
    assert len(drafts) >= 5
    for k, robot in drafts:
        moved = [abs(z[k + d][robot] - z[k + d - 1][robot]) for d in (0, 1)]
        if draft_moves == "next_step":
            assert moved[0] == 0.0 and moved[1] > 0.0  # stands in its draft step, moves from the next
        else:
            assert moved[0] > 0.0


@pytest.mark.parametrize("delivery", ["next_step", "on_entry"])
def test_a_returning_robot_delivers_one_step_after_entering_the_nest_or_as_it_enters(short, watch, delivery):
    model = ColonyModel(short.replace({"timing.delivery": delivery}), seed=5)
    z, state = trace(model, watch)
    model.run()
    nest = short.arena.nest_radius
    deliveries = steps_of(model, "delivery")
    assert len(deliveries) >= 5
    for k, robot in deliveries:
        entered = k - 1 if delivery == "next_step" else k  # the first step it ended inside the nest
        assert abs(z[entered][robot]) <= nest < abs(z[entered - 1][robot])
        assert state[k - 1][robot] == State.RETURN
        if delivery == "next_step":  # it made that step's move home first: it rests deeper inside
            assert abs(z[k][robot]) < abs(z[k - 1][robot])


@pytest.mark.parametrize("redecision", ["step_start", "after_delivery"])
def test_a_delivering_robot_re_decides_with_the_step_start_signal_or_after_its_delivery(short, monkeypatch,
                                                                                      redecision):
    # Python's decisions (the compiled kernel's are the same: tests/test_advance.py); the spy sees the
    # delivering robots' alone
    monkeypatch.setattr(compiled, "rule_of", lambda mechanism: (compiled.NONE, np.zeros(0)))
    model = ColonyModel(short.replace({"timing.redecision": redecision}), seed=5)
    seen, delivering = [], []
    real, keeps = model_module.checked_probability, model._keeps_foraging

    def spy(mechanism, n, theta, present):
        if delivering:
            seen.append((model.env.now, n, theta))
        return real(mechanism, n, theta, present)

    def keeps_foraging(i):
        delivering.append(i)
        try:
            return keeps(i)
        finally:
            delivering.pop()

    monkeypatch.setattr(model_module, "checked_probability", spy)
    monkeypatch.setattr(model, "_keeps_foraging", keeps_foraging)
    model.run()
    rows = model.recorder.frame()  # every step's row: step k starts as step k - 1 ended
    recruited = {model.step_at(r.time) for r in model.recruitments}
    redecisions = [(round(t / model.dt), n, theta) for t, n, theta in seen]
    assert len(redecisions) >= 3
    for k, n, theta in redecisions:
        assert k not in recruited
        n_start, theta_start = int(rows["n_active"][k - 1]), float(rows["theta"][k - 1])
        if redecision == "step_start":
            assert (n, theta) == (n_start - 1, theta_start)  # what the idle robots saw, itself not counted
        else:
            assert theta < theta_start  # after its own delivery: 5 units more, theta 0.05 lower


def test_paper_recruits_at_the_simulation_s_step_899_5_s(paper):
    model = ColonyModel(paper, seed=0)
    (event,) = model.recruitments
    assert model.time_of(model.step_at(event.time)) == pytest.approx(899 * 1800 / 1799)
    assert (paper.timing.redecision, paper.timing.delivery, paper.timing.draft_moves) == (
        "step_start", "next_step", "next_step")
