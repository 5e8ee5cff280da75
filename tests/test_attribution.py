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


def _steps(times, idle, active=None) -> Counts:
    idle = np.asarray(idle, dtype=float)
    return Counts(np.asarray(times, dtype=float), idle,
                  np.zeros_like(idle) if active is None else np.asarray(active, dtype=float))


# a constructed run: loss 0.1, floor 10 (the final window is the last 100 s), T_fresh 150 s (the stall span),
# 10 robots present, K = 2, K_fresh = 7, J_max = 100, failure at t = 500 (dt = 1 s)
RULE = dict(scheduled_removal=False, first_take=None, present_at_failure=10, capacity_limit=2, dt=1.0,
            floor=10.0, trip_time=150.0, enough=7, source_energy=5.0, loss=0.1, capacity=100.0, held=2.0)


def _energy(slope: float = 0.1, fail_at: int = 500) -> np.ndarray:
    """System energy falling at ``slope`` a second to 0 at the failing step."""
    return slope * (fail_at - np.arange(fail_at + 1, dtype=float))


def _kind(idle_until: float | None = None, idle_from: float | None = None, active: float = 5.0, **given) -> str:
    """The kind of the constructed run with an idle robot present before ``idle_until`` or after ``idle_from``."""
    if idle_from is not None:
        states = _steps([0.0, idle_from], idle=[0, 1], active=[active, active])
    elif idle_until is not None:
        states = _steps([0.0, idle_until], idle=[1, 0], active=[active, active])
    else:
        states = _steps([0.0], idle=[3], active=[active])
    args = {**RULE, "energy": _energy(), "failure_time": 500.0, "states": states, **given}
    return attribute(**args).kind


def test_idle_robots_for_most_of_the_final_window_is_coordination_and_its_boundaries():
    assert _kind() == "coordination"                     # three idle robots throughout
    assert _kind(idle_from=420.0) == "coordination"     # an idle robot for 80 of the last 100 s
    assert _kind(idle_from=421.0) == "unattributed"     # 79 s
    assert _kind(idle_until=420.0) == "capacity"        # idle only for the first 20 s of the window
    assert _kind(idle_until=421.0) == "unattributed"    # 21 s
    assert _kind(idle_until=300.0) == "capacity"        # every robot working in the window


def test_the_robots_own_movement_draining_the_system_is_own_cost():
    steep = _energy(0.3)  # the system falls 30 units in the last 100 s: 20 of them movement, 10 trickle
    assert _kind(energy=steep, held=15.0) == "own_cost"            # the colony still holds 15 >= 10
    assert _kind(energy=steep, held=9.9) == "coordination"         # holds too little, and nothing came in
    deliveries = np.array([420.0, 440.0])                          # 10 units in: they pay for the trickle alone
    assert _kind(energy=steep, deliveries=deliveries) == "own_cost"
    assert _kind(energy=steep, deliveries=deliveries[:1]) == "coordination"  # 5 units: less than the trickle
    assert _kind(energy=_energy(0.1), held=50.0) == "coordination"  # the trickle alone drained it: not own cost
    assert _kind(energy=steep, held=50.0, loss=math.nan) == "coordination"   # no loss given: the rule is off


def test_working_robots_that_stop_delivering_are_congestion_and_its_boundaries():
    busy = dict(idle_until=0.0, active=8.0, trip_time=100.0, source_energy=2.0)  # 8 active (>= K_fresh = 7): 8 due
    assert _kind(**busy) == "congestion"
    assert _kind(**busy, deliveries=np.array([410.0, 420.0, 430.0])) == "congestion"       # 3 < 4
    assert _kind(**busy, deliveries=np.array([410.0, 420.0, 430.0, 440.0])) == "capacity"  # 4: not stalled
    assert _kind(idle_until=0.0, active=6.0, trip_time=100.0) == "capacity"   # 6 < K_fresh, < 0.9 x 10
    # fewer robots than K_fresh exist: congestion still reachable once nearly all of them (0.9) are active
    assert _kind(idle_until=0.0, active=6.0, trip_time=100.0, present_at_failure=6, enough=13) == "congestion"
    assert _kind(idle_until=0.0, active=5.0, trip_time=100.0, present_at_failure=6, enough=13) == "capacity"
    late = {"scheduled_removal": True, "first_take": 401.0}   # less than a trip from scratch since the take
    assert _kind(**busy, **late) == "capacity"
    assert _kind(**busy, scheduled_removal=True, first_take=400.0) == "congestion"
    assert _kind(**{**busy, "trip_time": 260.0}) == "congestion"  # 3.08 due: a stall
    assert _kind(**{**busy, "trip_time": 270.0}) == "capacity"    # 2.96 due: none of them is chance
    assert _kind(**{**busy, "trip_time": math.inf}) == "capacity"  # no trip from scratch ever ends: no stall


def test_the_rule_in_order_survived_pre_removal_capacity():
    states = _steps([0], [4])
    base = {**RULE, "energy": _energy(), "states": states, "scheduled_removal": True, "first_take": 100.0}
    assert attribute(**{**base, "failure_time": None}).kind == "survived"
    assert attribute(**{**base, "failure_time": 50.0}).kind == "pre_removal"
    assert attribute(**{**base, "failure_time": 500.0, "present_at_failure": 1}).kind == "capacity"
    assert attribute(**{**base, "failure_time": 500.0}).kind == "coordination"


def test_every_failure_after_the_removal_gets_exactly_one_kind_and_the_evidence_is_kept():
    verdict = attribute(**{**RULE, "energy": _energy(0.3), "failure_time": 500.0, "held": 15.0,
                           "states": _steps([0.0], idle=[3], active=[5])})
    found = verdict.evidence
    assert verdict.kind in attribution.FAILURES and found.length == 100.0
    assert found.trickle_drain == pytest.approx(10.0) and found.movement_drain == pytest.approx(20.0)
    assert found.idle_share == 1.0 and verdict.descent_mean_idle == 3.0
    assert set(verdict.columns()) == {f"descent_{name}" for name in attribution.EVIDENCE}
    assert attribution.classify(found) == verdict.kind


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


def test_a_scenarios_seed_free_theory_columns_are_those_of_a_fresh_summary():
    """Remembered per scenario object and mechanism: a second run (surviving or failing) gets the summary an
    empty memo gives, and a run of another mechanism instance gets that mechanism's regime."""
    from colony_abm.mechanisms import NegativeFeedback
    from colony_abm.runs import simulation

    for overrides in ({"time.horizon": 300.0, "time.steps": 300}, {"energy.initial": 8.0, "energy.trickle_loss": 0.3}):
        scenario = colony_abm.load("paper", overrides)
        first, second = (colony_abm.run(scenario, seed=seed).summary for seed in (0, 1))
        simulation._SEED_FREE.clear()
        assert _same(second, colony_abm.run(scenario, seed=1).summary)
        assert _same(first, colony_abm.run(colony_abm.load("paper", overrides), seed=0).summary)
    other = colony_abm.run(scenario, seed=1, mechanism=NegativeFeedback(kappa=0.0)).summary
    regime = theory.regime_for(colony_abm.load("paper", overrides), NegativeFeedback(kappa=0.0))
    assert (other["dominance_theta"], other["capacity_limit"]) == (regime.dominance_theta, regime.capacity_limit)
    assert other["failure_kind"] in attribution.KINDS and first["failure_kind"] != "survived"


def _same(a: dict, b: dict) -> bool:
    """Equal keys in the same order and equal values, NaN equal to NaN."""
    return list(a) == list(b) and all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
                                      for x, y in zip(a.values(), b.values(), strict=True))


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


def test_the_sensitivity_counts_every_run_once_per_setting_and_moves_the_boundary_runs():
    def run(**given) -> dict:
        verdict = attribute(**{**RULE, "energy": _energy(), "failure_time": 500.0,
                               "states": _steps([0.0, given.pop("idle_from")], idle=[0, 1], active=[5, 5]), **given})
        return {"failure_kind": verdict.kind, **verdict.columns()}

    rows = [run(idle_from=420.0), run(idle_from=415.0), run(idle_from=460.0),
            {"failure_kind": "survived", **attribution.Attribution("survived", math.nan).columns()}]
    table = attribution.sensitivity(pd.DataFrame(rows)).set_index("threshold")
    assert (table[list(attribution.KINDS)].sum(axis=1) == 4).all()
    assert table.loc["default", ["coordination", "unattributed", "survived"]].tolist() == [2, 1, 1]
    assert table.loc["idle_share +0.1", "coordination"] == 0    # 0.8 and 0.85 fall below 0.9
    assert table.loc["idle_share -0.1", "coordination"] == 2    # 0.4 stays below 0.7
    assert table.loc["working_share +0.1", "capacity"] == 0
    assert table.loc["idle_share +0.1", "value"] == pytest.approx(0.9)


@pytest.mark.parametrize("settings", [attribution.SETTINGS, attribution.Settings(idle_share=0.6, min_expected=3.0)])
def test_classifying_many_failures_at_once_gives_each_its_own_kind(settings):
    # every rule's boundary reached, NaN evidence included (a NaN comparison is false, as in classify)
    rng = np.random.default_rng(4)
    n = 4000
    found = {name: rng.choice([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, math.nan], size=n) for name in attribution.EVIDENCE}
    found["idle_share"] = rng.choice([0.0, 0.2, 0.5, 0.8, 1.0, math.nan], size=n)
    at_once = attribution.classify_all(found, settings)
    one_by_one = [attribution.classify(attribution.Evidence(**{k: float(v[i]) for k, v in found.items()}), settings)
                  for i in range(n)]
    assert at_once.tolist() == one_by_one
    assert set(one_by_one) == {"own_cost", "congestion", "coordination", "capacity", "unattributed"}
