"""Regimes and tuning: named sets of overrides as factor levels, and the rule for mechanism parameters."""

from __future__ import annotations

import json

import pytest

from colony_abm.batch import load_experiment, run_experiment
from colony_abm.batch.store import open_store
from colony_abm.errors import ScenarioError

SHORT = {"time.horizon": 40.0, "time.steps": 41, "recruit.time": 20.0}
MECHANISMS = ["negative_feedback", "positive_feedback", "response_threshold"]


def spec(**parts):
    base = {"scenario": "paper", "seed": 5, "replicates": 1, "set": dict(SHORT),
            "factors": {"regime": ["paper", "unreachable"], "mechanism": list(MECHANISMS)},
            "regimes": {"paper": {}, "unreachable": {"mechanism.params.kappa": 0.0,
                                                     "mechanism.params.gamma": 0.2}}}
    base.update(parts)
    return base


def params(exp, regime, mechanism):
    return exp.scenario({"regime": regime, "mechanism": mechanism}).mechanism.params


def test_a_mechanism_parameter_reaches_each_mechanism_that_declares_it_and_skips_the_others():
    exp = load_experiment(spec())
    assert params(exp, "paper", "positive_feedback") == {}
    assert params(exp, "unreachable", "positive_feedback") == {"kappa": 0.0, "gamma": 0.2}
    assert params(exp, "unreachable", "negative_feedback") == {"kappa": 0.0}  # it has no gamma
    assert params(exp, "unreachable", "response_threshold") == {}  # neither kappa nor gamma


def test_a_regime_wins_over_the_mechanism_levels_own_params():
    level = {"name": "positive_feedback", "params": {"kappa": 0.4, "sigma": 0.1}}
    exp = load_experiment(spec(factors={"regime": ["unreachable"], "mechanism": [level]}))
    assert exp.scenario(exp.points[0]).mechanism.params == {"kappa": 0.0, "sigma": 0.1, "gamma": 0.2}


def test_a_regime_may_set_scenario_keys_too():
    exp = load_experiment(spec(regimes={"paper": {}, "unreachable": {"arena.radius": 20.0}}))
    assert exp.scenario({"regime": "unreachable", "mechanism": "no_feedback"}).arena.radius == 20.0
    assert exp.scenario({"regime": "paper", "mechanism": "no_feedback"}).arena.radius == 30.0


def test_the_summary_has_a_regime_column_and_the_manifest_says_who_each_override_reached(tmp_path):
    table = run_experiment(spec(), tmp_path / "store", executor="serial", show_progress=False)
    assert sorted(set(table["regime"])) == ["paper", "unreachable"]
    assert len(table) == 2 * 3
    manifest = open_store(tmp_path / "store").manifest
    kappa = manifest["regimes"]["unreachable"]["mechanism_params"]["mechanism.params.kappa"]
    assert kappa == {"reached": ["negative_feedback", "positive_feedback"], "skipped": ["response_threshold"]}
    gamma = manifest["regimes"]["unreachable"]["mechanism_params"]["mechanism.params.gamma"]
    assert gamma["reached"] == ["positive_feedback"]
    assert manifest["regimes"]["paper"] == {"overrides": {}, "mechanism_params": {}}
    json.dumps(manifest)


def test_tuning_calibrated_sets_the_calibration_parameter_from_the_values_given():
    exp = load_experiment(spec(factors={"regime": ["paper"], "mechanism": ["positive_feedback"],
                                        "tuning": ["default", "calibrated"]}))
    assert exp.needs_calibration
    tuned = exp.with_calibration({"paper": {"positive_feedback": {"parameter": "kappa", "value": 0.1}}})
    assert not tuned.needs_calibration
    point = {"regime": "paper", "mechanism": "positive_feedback"}
    assert tuned.scenario({**point, "tuning": "calibrated"}).mechanism.params == {"kappa": 0.1}
    assert tuned.scenario({**point, "tuning": "default"}).mechanism.params == {}


@pytest.mark.parametrize(("parts", "message"), [
    ({"factors": {"regime": ["papr"]}}, "factors.regime: unknown regime 'papr' (declared in [regimes]: paper"),
    ({"regimes": {"paper": 3}}, "regimes.paper: must be a table of overrides"),
    ({"regimes": {"paper": {"mechanism": "no_feedback"}}}, "regimes.paper.mechanism: is also a factor"),
    ({"regimes": {"paper": {"arena.radius": -1.0}, "unreachable": {}}}, "arena.radius: must be > 0"),
    ({"factors": {"mechanism": ["no_feedback"], "tuning": ["tuned"]}}, "factors.tuning: must be one of default"),
    ({"calibration": {"seeds": 4}}, "calibration: only with a factor tuning"),
])
def test_bad_regimes_are_one_line_naming_the_problem(parts, message):
    with pytest.raises(ScenarioError) as info:
        load_experiment(spec(**parts))
    assert message in str(info.value) and "\n" not in str(info.value)
