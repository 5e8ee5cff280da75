"""Failure attribution and effort per run: the rule of colony_abm.theory.attribution on constructed runs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import colony_abm
from colony_abm.theory import attribution
from colony_abm.theory import regimes as theory
from colony_abm.theory.attribution import Counts, attribute

NEVER = {"mechanism.name": "no_feedback", "mechanism.params": {"kappa": 0.0}}    # forages only at theta > 1
ALWAYS = {"mechanism.name": "no_feedback", "mechanism.params": {"kappa": 3.0}}   # forages at every theta


def kind(overrides: dict, seed: int = 0) -> dict:
    return colony_abm.run("paper", seed=seed, overrides={"recording.snapshots": [], **overrides}).summary


def test_a_colony_that_survives():
    s = kind({})
    assert s["survived"] and s["failure_kind"] == "survived" and math.isnan(s["descent_mean_idle"])


def test_a_mechanism_that_never_drafts_is_a_coordination_failure():
    s = kind({**NEVER, "human.recruitments": []})
    assert not s["survived"] and s["failure_kind"] == "coordination"
    assert s["descent_mean_idle"] == 12.0 and s["cascade_possible"]


def test_a_failure_before_a_late_recruitment_is_pre_removal():
    s = kind({**NEVER, "human.recruitments": [{"time": 900.0, "count": 3}]})
    assert s["failure_time"] < 900 and s["failure_kind"] == "pre_removal"


def test_a_recruitment_that_takes_no_one_does_not_make_a_failure_pre_removal():
    s = kind({**NEVER, "human.recruitments": [{"time": 900.0, "count": 0}]})
    assert s["failure_kind"] == "coordination"


def test_one_robot_against_a_large_trickle_is_a_capacity_failure():
    s = kind({**ALWAYS, "robots.count": 1, "energy.trickle_loss": 0.3, "human.recruitments": []})
    assert not s["survived"] and s["failure_kind"] == "capacity" and s["capacity_limit"] > 1


def test_every_robot_busy_and_still_failing_is_a_capacity_failure():
    # 12 robots could carry a loss of 0.4 in the long run (K = 11), but 20 units last 50 s, less than a trip
    s = kind({**ALWAYS, "energy.trickle_loss": 0.4, "energy.initial": 20.0, "human.recruitments": []})
    assert not s["survived"] and s["capacity_limit"] <= 12
    assert s["failure_kind"] == "capacity" and s["descent_mean_idle"] < attribution.IDLE_ROBOTS  # idle at t = 0 only


def test_robots_working_but_jammed_at_the_nest_is_a_congestion_failure():
    # lambda = 1000 keeps about 8 robots active; under the CBF filter those leaving and those coming
    # home deadlock at the nest's edge (no delivery after t = 366 s): enough robots, none delivering
    s = kind({"mechanism.params": {"kappa": 0.0, "lambda": 1000.0}, "human.recruitments": []}, seed=5)
    assert not s["survived"] and s["failure_kind"] == "congestion"
    assert s["descent_mean_active"] >= theory.capacity(colony_abm.load("paper")).needed(fresh=True)
    assert s["descent_mean_idle"] >= attribution.IDLE_ROBOTS  # idle robots too: not a coordination failure


def test_enough_active_robots_outrank_idle_ones():
    states = _steps([0.0, 100.0], idle=[2, 2], active=[5, 5])
    args = dict(failure_time=300.0, scheduled_removal=False, first_take=None, present_at_failure=7,
                capacity_limit=2, energy=np.linspace(50, 0, 301), dt=1.0, floor=5.0, trip_time=50.0,
                states=states)
    assert attribute(**args, enough=4).kind == "congestion"
    assert attribute(**args, enough=6).kind == "coordination"
    assert attribute(**args).kind == "coordination"  # no K_fresh given: never congestion


def _steps(times, idle, active=None) -> Counts:
    idle = np.asarray(idle, dtype=float)
    return Counts(np.asarray(times, dtype=float), idle,
                  np.zeros_like(idle) if active is None else np.asarray(active, dtype=float))


RULE = dict(scheduled_removal=True, first_take=100.0, present_at_failure=6, capacity_limit=2, dt=1.0,
            floor=12.0, trip_time=120.0)


def _energy(fail_at: int) -> np.ndarray:
    return np.linspace(50.0, 0.0, fail_at + 1)   # a steady descent to 0 at the failing step


def test_the_rule_counts_idle_robots_in_the_trip_before_the_energy_fell_through_the_floor():
    energy = _energy(500)            # below the floor of 12 from step 381: window [261, 380]
    idle_then = attribute(failure_time=500.0, energy=energy, states=_steps([0, 250, 390], [3, 1, 0]), **RULE)
    assert idle_then.kind == "coordination" and idle_then.descent_mean_idle == pytest.approx(1.0)
    busy = attribute(failure_time=500.0, energy=energy, states=_steps([0, 250], [3, 0]), **RULE)
    assert busy.kind == "capacity" and busy.descent_mean_idle == 0.0
    too_late = attribute(failure_time=500.0, energy=energy, states=_steps([0, 250, 381], [3, 0, 5]), **RULE)
    assert too_late.kind == "capacity"   # idle only once drafting could no longer help


def test_the_rule_in_order_survived_pre_removal_capacity():
    energy, states = _energy(50), _steps([0], [4])
    assert attribute(failure_time=None, energy=energy, states=states, **RULE).kind == "survived"
    assert attribute(failure_time=50.0, energy=energy, states=states, **RULE).kind == "pre_removal"
    few = {**RULE, "present_at_failure": 1}
    assert attribute(failure_time=150.0, energy=_energy(150), states=states, **few).kind == "capacity"


def test_idle_and_active_counts_from_the_events_match_the_timeseries():
    r = colony_abm.run("paper", seed=4, overrides={"recording.snapshots": []})
    states = attribution.counts(r.events, 12)
    rows = np.searchsorted(states.times, r.timeseries["t"].to_numpy(), side="right") - 1
    assert np.array_equal(states.idle[rows], r.timeseries["n_idle"].to_numpy())
    assert np.array_equal(states.active[rows], r.timeseries["n_active"].to_numpy())


def test_forage_robot_seconds_are_the_active_robots_integrated_over_the_run():
    r = colony_abm.run("paper", seed=4, overrides={"recording.snapshots": []})
    ts, dt = r.timeseries, r.scenario.time.dt
    assert r.summary["forage_robot_seconds"] == pytest.approx(ts["n_active"].iloc[:-1].sum() * dt, rel=1e-12)
    after = ts[ts["t"] >= r.summary["recruitment0_time"]]
    assert r.summary["recruitment0_after_forage_robot_seconds"] == pytest.approx(
        after["n_active"].iloc[:-1].sum() * dt, rel=1e-12)
    assert r.summary["effort_per_energy"] == pytest.approx(
        r.summary["robot_energy_spent"] / r.summary["energy_delivered"])


def test_effort_per_energy_is_nan_when_nothing_was_delivered():
    s = kind({**NEVER, "human.recruitments": []})
    assert s["energy_delivered"] == 0 and math.isnan(s["effort_per_energy"])


@pytest.mark.parametrize("overrides", [{**NEVER, "human.recruitments": []},
                                       {"mechanism.params.kappa": 0.0, "human.recruitments": []}])
def test_attribution_does_not_depend_on_the_recording_resolution(overrides):
    full = kind({**overrides, "recording.every": 1}, seed=2)
    sparse = kind({**overrides, "recording.every": 50}, seed=2)
    for column in ("failure_kind", "descent_mean_idle", "forage_robot_seconds"):
        assert full[column] == sparse[column] or (math.isnan(full[column]) and math.isnan(sparse[column]))


def test_the_theory_columns_are_the_regime_of_the_runs_mechanism():
    s = kind({"mechanism.params.kappa": 0.0})
    regime = theory.regimes(colony_abm.load("paper"), {"kappa": 0.0}, ["negative_feedback"])[0]
    assert (s["cascade_possible"], s["dominance_theta"], s["capacity_limit"]) == (
        regime.possible, regime.dominance_theta, regime.capacity_limit)


def test_the_new_columns_survive_a_batch_store(tmp_path):
    from colony_abm.batch import open_store, run_experiment

    path = tmp_path / "e.toml"
    path.write_text('name = "e"\nscenario = "paper"\nseed = 1\nreplicates = 2\n'
                    '[set]\n"time.horizon" = 200.0\n"time.steps" = 201\n"recruit.time" = 100.0\n'
                    '[factors]\n"recruit.count" = [0, 11]\n')
    run_experiment(path, out=tmp_path / "out", workers=1)
    summary = open_store(tmp_path / "out").summary()
    assert pd.api.types.is_string_dtype(summary["failure_kind"]) or summary["failure_kind"].dtype == object
    assert set(summary["failure_kind"]) <= set(attribution.KINDS)
    assert summary["cascade_possible"].dtype == bool and summary["dominance_theta"].dtype == np.float64
