"""The tuning stages' lean outcome: a run's survival, failure time and mean active robots, equal to its summary's."""

from __future__ import annotations

import math

import pytest

from colony_abm.batch import calibration, viability
from colony_abm.config import load
from colony_abm.runs.simulation import essentials, run

SHORT = {"time.horizon": 300.0, "time.steps": 301}
CASES = [  # (scenario, overrides): the regimes and mechanisms the stages run, removals, beliefs, two tasks
    ("paper", {}),
    ("paper", {"mechanism.params.kappa": 0.0}),  # unreachable: colonies that fail
    ("paper", {"mechanism.name": "positive_feedback", "mechanism.params.kappa": 0.0,
               "mechanism.params.gamma": 0.1}),
    ("paper", {"mechanism.name": "positive_feedback_best_response"}),
    ("paper", {"mechanism.name": "no_feedback", "mechanism.params.kappa": 0.0}),
    ("paper", {"mechanism.name": "response_threshold"}),
    ("paper", {"mechanism.name": "centralised", "mechanism.params.kappa": 0.0}),
    ("paper", {"energy.initial": 5.0}),  # early failures and a survival
    ("paper", {"energy.trickle_loss": 0.5, "mechanism.name": "positive_feedback"}),  # failures mid-run
    ("paper", {"human.recruitments": [{"time": 100.0, "count": 6, "choice": "random"}]}),  # a removal
    ("paper", {"information.model": "local"}),  # belief columns recorded
    ("paper_two_tasks", {}),  # the recorder's columns extended
]


def _same(a: float | None, b: float | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and
                                          (a == b or (math.isnan(a) and math.isnan(b))))


@pytest.mark.parametrize(("name", "overrides"), CASES)
def test_the_lean_outcome_equals_the_summarys_figures_seed_by_seed(name, overrides):
    scenario = load(name, {**SHORT, **overrides})
    for seed in range(6):
        summary = run(scenario, seed=seed).summary
        lean = essentials(scenario, seed)
        assert lean.survived == summary["survived"]
        assert _same(lean.failure_time, summary["failure_time"])
        assert _same(lean.mean_n_active, summary["mean_n_active"])  # bit for bit, NaN as NaN


def test_the_cases_hold_failures_and_survivals():
    fates = {essentials(load(name, {**SHORT, **o}), seed).survived for name, o in CASES for seed in range(2)}
    assert fates == {True, False}


def test_the_stages_read_the_lean_outcome_as_they_read_the_summary():
    scenario = load("paper", {**SHORT, "energy.trickle_loss": 0.5})
    seeds = [0, 1, 2]  # a survival, two failures
    summaries = [run(scenario, seed=s).summary for s in seeds]
    assert calibration.measures((scenario, seeds)) == [s["mean_n_active"] for s in summaries]
    lived = [300.0 if s["failure_time"] is None else s["failure_time"] for s in summaries]
    assert viability.per_seed((scenario, seeds)) == [
        (s["survived"], s["mean_n_active"] * t) for s, t in zip(summaries, lived, strict=True)]
