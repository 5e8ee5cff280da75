"""Viability tuning: the least effort whose intact colony survives, on common seeds, confirmed on fresh ones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colony_abm.batch import load_experiment, viability
from colony_abm.errors import ScenarioError

CHEAP = {"time.horizon": 300.0, "time.steps": 301, "recruit.time": 200.0}


def spec(**parts):
    base = {"scenario": "paper", "seed": 5, "replicates": 1, "set": dict(CHEAP),
            "factors": {"mechanism": ["negative_feedback", "positive_feedback"],
                        "tuning": ["viable"], "recruit.count": [0, 6]},
            "common_random_numbers": ["mechanism", "tuning"],
            "viability": {"seeds": 30, "confirm": 60, "steps": 8}}
    base.update(parts)
    return base


def _need(seed: int) -> float:
    """A seed's own requirement in [0, 1): the run survives iff the parameter's position reaches it."""
    return float(np.random.default_rng(seed).random())


class Synthetic:
    """Replaces the simulation: survival rises with kappa (or log lambda), seed by seed (common random numbers)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, float, tuple[int, ...]]] = []

    def __call__(self, job):
        scenario, seed_values = job
        params = scenario.mechanism.params
        kappa = float(params.get("kappa", 0.25))
        position = (kappa + 0.75) / 1.7  # 0 at kappa -0.75, 1 at 0.95
        if "lambda" in params:  # only reached when kappa cannot do it
            position = math.log10(float(params["lambda"])) / 4
        self.calls.append((scenario.mechanism.name, position, tuple(seed_values)))
        alive = sum(position >= 0.9 * _need(s) for s in seed_values)
        return viability.Outcome(alive, len(seed_values), 1000.0 * position)


@pytest.fixture()
def tuned(monkeypatch):
    fake = Synthetic()
    monkeypatch.setattr(viability, "evaluate", fake)
    exp = load_experiment(spec())
    return exp, viability.tune(exp), fake


def test_the_search_reaches_its_target_at_the_least_effort_on_common_seeds(tuned):
    exp, values, fake = tuned
    record = values["none"]["positive_feedback"]
    assert record["parameter"] == "kappa" and record["reached"]
    assert record["tuning_survived"] / record["tuning_runs"] >= 0.95
    # every candidate value of every mechanism ran the same tuning seeds
    tuning = set(viability.seed_list(exp.seed, "tuning", 30))
    searched = [seeds for _, _, seeds in fake.calls if len(seeds) == 30]
    assert searched and all(set(s) == tuning for s in searched)
    # the value kept is the least effort that passed: every evaluated value with less effort failed
    kept = record["value"]
    for value, (alive, runs, _) in record["evaluations"].items():
        if float(value) < kept:
            assert alive / runs < 0.95
    assert any(float(v) < kept for v in record["evaluations"])  # it was bracketed from below


def test_confirmation_runs_other_seeds_and_decides_viability_by_the_wilson_bound(tuned):
    exp, values, fake = tuned
    tuning = set(viability.seed_list(exp.seed, "tuning", 30))
    confirm = viability.seed_list(exp.seed, "confirmation", 60)
    assert not tuning & set(confirm)
    record = values["none"]["positive_feedback"]
    assert record["intact_runs"] == 60
    assert any(seeds == tuple(confirm) for _, _, seeds in fake.calls)
    assert record["viable"] == (record["intact_low"] >= 0.85)


def test_negative_feedback_moves_lambda_when_kappa_would_change_the_verdict(monkeypatch):
    fake = Synthetic()
    monkeypatch.setattr(viability, "evaluate", fake)
    exp = load_experiment(spec(regimes={"unreachable": {"mechanism.params.kappa": 0.0}},
                               factors={"regime": ["unreachable"], "mechanism": ["negative_feedback"],
                                        "tuning": ["viable"], "recruit.count": [0]}))
    record = viability.tune(exp)["unreachable"]["negative_feedback"]
    # kappa may only fall in `unreachable` (above 0 forage dominance comes within reach), which is not enough
    assert record["parameter"] == "lambda" and record["log_scale"]
    assert 5.5 < record["value"] <= 1e4 and record["reached"]
    assert exp.with_viability({"unreachable": {"negative_feedback": record}}).scenario(
        {"regime": "unreachable", "mechanism": "negative_feedback", "tuning": "viable",
         "recruit.count": 0}).mechanism.params == {"kappa": 0.0, "lambda": record["value"]}


def test_the_kappa_range_keeps_the_regimes_theory_verdict():
    exp = load_experiment(spec(regimes={"unreachable": {"mechanism.params.kappa": 0.0}},
                               factors={"regime": ["unreachable"], "mechanism": ["negative_feedback"],
                                        "tuning": ["viable"], "recruit.count": [0]}))
    scenario = next(iter(viability.tasks(exp).values()))
    low, high = viability.verdict_range(scenario, "kappa", (-0.75, 0.95))
    assert (low, high) == (-0.75, 0.0)


@pytest.mark.parametrize(("table", "message"), [
    ({"target": 1.5}, "viability.target"), ({"seeds": 1}, "viability.seeds"), ({"nope": 1}, "viability.nope")])
def test_bad_viability_settings_are_refused(table, message):
    with pytest.raises(ScenarioError, match=message):
        load_experiment(spec(viability=table))


def test_the_effort_matched_lens_calibrates_to_the_viable_reference(monkeypatch):
    from colony_abm.batch import calibration

    monkeypatch.setattr(viability, "evaluate", Synthetic())
    seen = []

    def effort(job):  # the reference's effort grows with its lambda; the others' with kappa
        scenario, _ = job
        seen.append(dict(scenario.mechanism.params))
        params = scenario.mechanism.params
        return float(params.get("lambda", 5.5)) if scenario.mechanism.name == "negative_feedback" \
            else 10.0 * (float(params.get("kappa", 0.25)) + 1.0)

    monkeypatch.setattr(calibration, "mean_measure", effort)
    exp = load_experiment(spec(regimes={"unreachable": {"mechanism.params.kappa": 0.0}},
                               factors={"regime": ["unreachable"], "mechanism": ["negative_feedback",
                                                                                 "positive_feedback"],
                                        "tuning": ["viable", "calibrated"], "recruit.count": [0]},
                               calibration={"seeds": 4}))
    values = viability.tune(exp)
    values["unreachable"]["negative_feedback"]["viable"] = True  # as if confirmed
    lam = values["unreachable"]["negative_feedback"]["value"]
    records = calibration.calibrate(exp.with_viability(values))["unreachable"]
    assert records["negative_feedback"]["baseline"] == pytest.approx(lam)  # the viable colony's effort
    assert records["negative_feedback"]["params"] == {"lambda": lam}
    tuned = exp.with_viability(values).with_calibration({"unreachable": records})
    reference = tuned.scenario({"regime": "unreachable", "mechanism": "negative_feedback", "tuning": "calibrated",
                                "recruit.count": 0})
    assert reference.mechanism.params["lambda"] == lam  # its calibrated runs are its viable ones
