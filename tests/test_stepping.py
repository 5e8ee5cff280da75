"""Stepping a model one instant at a time (what a live view does) and recruiting at once."""

from __future__ import annotations

import pandas as pd
import pytest

from colony_abm.core.model import ColonyModel
from colony_abm.core.world.switching import State
from colony_abm.errors import ScenarioError
from colony_abm.runs.simulation import collect


def _stepped(scenario, seed: int) -> ColonyModel:
    model = ColonyModel(scenario, seed=seed)
    while model.running:
        model.step()
    return model


def _ran(scenario, seed: int) -> ColonyModel:
    model = ColonyModel(scenario, seed=seed)
    model.run()
    return model


def test_stepping_to_the_horizon_is_the_same_run_as_run(short):
    stepped, ran = collect(_stepped(short, 3)), collect(_ran(short, 3))
    pd.testing.assert_frame_equal(stepped.timeseries, ran.timeseries)
    pd.testing.assert_frame_equal(stepped.events, ran.events)
    assert stepped.summary == ran.summary


def test_each_step_completes_one_instant_and_mesa_only_counts(short):
    model = ColonyModel(short, seed=1)
    for k in range(1, 6):
        model.step()
        assert model.env.now == model.time_of(k)
        assert model.current_step == k
        assert model.recorder.rows == k + 1  # rows 0..k written
        assert model.recorder.last_time == model.time_of(k)
    assert model.steps == 5  # Mesa's counter: a count of calls, never the clock


def test_stepping_stops_at_the_horizon(short):
    model = _stepped(short, 0)
    assert not model.running
    assert model.steps == short.time.steps - 1
    assert model.env.now == model.time_of(short.time.steps - 1)
    model.step()  # a no-op once the run has ended
    assert model.recorder.rows == short.time.steps


def test_stepping_stops_at_the_failing_step_like_run(paper):
    # As in test_processes: nobody forages, J(t_k) = 1.05 - 0.1 k fails at k = 11.
    doomed = paper.replace({"energy.initial": 1.05, "time.horizon": 100.0, "time.steps": 101,
                            "mechanism.params.cost": 50.0, "human.recruitments": []})
    model = _stepped(doomed, 0)
    assert not model.running
    assert model.failure_time == pytest.approx(11.0)
    assert model.steps == 11
    pd.testing.assert_frame_equal(model.recorder.frame(), _ran(doomed, 0).recorder.frame())


def test_run_model_uses_step_and_ends(short):
    model = ColonyModel(short, seed=2)
    model.run_model()
    pd.testing.assert_frame_equal(model.recorder.frame(), _ran(short, 2).recorder.frame())


def test_recruit_now_takes_robots_at_the_next_step_before_its_decisions(short):
    model = ColonyModel(short, seed=4)
    for _ in range(40):
        model.step()
    event = model.recruit_now(5, "foragers_first")
    assert event.time == model.time_of(41)
    assert model.n_present == 12  # nothing happens before the next step
    active_before = model.n_active
    model.step()
    rows = model.recorder.frame()
    assert rows["n_present"].iloc[-1] == 7
    assert rows["n_present"].iloc[-2] == 12
    recruited = model.log.frame().query("kind == 'recruit'")
    assert len(recruited) == 5 and (recruited["t"] == model.time_of(41)).all()
    # foragers first: as many of the taken robots as were active were active
    assert (recruited["from_state"] != "Idle").sum() == min(5, active_before)
    assert (model.swarm.state == State.REMOVED).sum() == 5
    assert event in model.recruitments


def test_recruit_now_is_part_of_the_run_and_the_summary(short):
    model = ColonyModel(short, seed=4)
    model.step()
    model.recruit_now(2)
    while model.running:
        model.step()
    result = collect(model)
    before = result.timeseries["n_active"].iloc[:2].mean()  # rows at t = 0 and 1, before t = 2
    assert result.summary["recruitment0_before_mean_n_active"] == before
    assert result.timeseries["n_present"].iloc[-1] == 12 - 2 - 6  # live, then the scenario's at t = 150


def test_recruit_now_rejects_bad_input_and_an_ended_run(short):
    model = ColonyModel(short, seed=0)
    with pytest.raises(ScenarioError, match="count"):
        model.recruit_now(-1)
    with pytest.raises(ScenarioError, match="choice"):
        model.recruit_now(1, "tallest_first")
    model.run()
    with pytest.raises(ScenarioError, match="ended"):
        model.recruit_now(1)
