"""A scenario's seed-free parts of a run, prepared once per scenario object (core/world/prepared.py)."""

from __future__ import annotations

import numpy as np
import pytest

import colony_abm
from colony_abm.config import build_mechanism, load
from colony_abm.core.model import ColonyModel, step_constants
from colony_abm.core.motion import kinematics
from colony_abm.core.world import layout
from colony_abm.core.world import prepared as memo


def test_a_scenario_gets_its_own_start_and_mechanism_never_another_s():
    small, other = load("paper", {"arena.nest_radius": 4.0}), load("paper", {"mechanism.name": "no_feedback"})
    for scenario in (small, other, small, other, small):
        ready = memo.prepared(scenario)
        s = scenario
        assert np.array_equal(ready.start, layout.start_positions(s.robots.count, s.arena.nest_radius, s.robots.radius))
        assert ready.mechanism(s) is build_mechanism(s)
    assert memo.prepared(small) is memo.prepared(small)
    assert memo.prepared(small).shared is build_mechanism(small)
    assert memo.prepared(small).shared is not memo.prepared(other).shared
    twin = load("paper", {"arena.nest_radius": 4.0})  # equal in value, another object: its own entry
    assert memo.prepared(twin) is not memo.prepared(small)


def test_a_scenario_run_once_builds_its_mechanism_once_and_a_fresh_build_is_never_shared(monkeypatch):
    built: list[object] = []

    def fresh(scenario):  # a mechanism built anew at each call (a mutable one)
        built.append(object())
        return built[-1]

    monkeypatch.setattr(memo, "build_mechanism", fresh)
    ready = memo.prepared(load("paper"))
    first = ready.mechanism(None)
    assert len(built) == 1
    assert ready.mechanism(None) is not first and ready.shared is None and len(built) == 2


def test_the_memo_keeps_the_last_scenarios_only():
    for k in range(memo.KEPT + 8):
        memo.prepared(load("paper", {"sources.energy": 5.0 + k}))
    assert len(memo._MEMO) <= memo.KEPT


def test_a_run_writes_nothing_into_what_is_prepared():
    scenario = load("paper")
    before = memo.prepared(scenario).start.copy()
    with pytest.raises(ValueError):
        memo.prepared(scenario).start[0] = 0j  # read only
    model = ColonyModel(scenario, seed=1)
    model.run()
    assert not np.shares_memory(model.swarm.z, memo.prepared(scenario).start)
    assert np.array_equal(memo.prepared(scenario).start, before)


def test_a_run_after_other_scenarios_is_the_run_from_an_empty_memo():
    a, b = load("paper"), load("paper", {"robots.count": 8, "mechanism.name": "positive_feedback"})
    memo._MEMO.clear()
    fresh = colony_abm.run(a, seed=4).summary
    colony_abm.run(b, seed=4)
    again = colony_abm.run(a, seed=4)
    assert repr(again.summary) == repr(fresh)
    assert repr(colony_abm.run(b, seed=4).summary) != repr(fresh)


def test_a_scenarios_step_constants_are_its_own_and_no_run_writes_them():
    small, wide = load("paper", {"robots.sensing_horizon": 3.0}), load("paper", {"time.steps": 900})
    for scenario in (small, wide, small):
        assert np.array_equal(step_constants(scenario), kinematics.constants(scenario, scenario.time.dt))
    assert step_constants(small) is step_constants(small)
    assert not np.array_equal(step_constants(small), step_constants(wide))
    twin = load("paper", {"robots.sensing_horizon": 3.0})  # equal in value, another object: its own entry
    assert step_constants(twin) is not step_constants(small)
    before = step_constants(small).copy()
    model = ColonyModel(small, seed=2)
    assert model.kinematic_constants is step_constants(small)
    model.run()
    assert np.array_equal(step_constants(small), before)
