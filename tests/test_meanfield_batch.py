"""Many mean-field runs at once (colony_abm.theory.meanfield_batch): lane for lane the scalar map's."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm.config import load
from colony_abm.mechanisms import registry
from colony_abm.theory import meanfield as mf
from colony_abm.theory import meanfield_batch as batch

# trip legs that change with the team size, as measured ones do (three team sizes)
RATES = mf.Rates((1.0, 4.0, 12.0), (110.0, 125.0, 160.0), (28.0, 31.0, 40.0), (24.0, 25.0, 27.0),
                 (0.0072, 0.0070, 0.0065), (0.0060, 0.0058, 0.0051))

COLUMNED = ["negative_feedback", "positive_feedback", "positive_feedback_best_response", "no_feedback"]


def _model(mechanism: str, **overrides: object) -> mf.MeanField:
    return mf.model(load("paper", {"mechanism.name": mechanism, **overrides}), measured=RATES)


@pytest.mark.parametrize("mechanism", COLUMNED)
def test_a_mechanisms_column_method_is_its_probability_value_for_value(mechanism: str) -> None:
    m = registry.build(mechanism, {})
    rng = np.random.default_rng(3)
    n = np.floor(rng.uniform(0, 25, 4000))
    theta = rng.uniform(-0.2, 1.2, 4000)
    present = np.floor(rng.uniform(1, 26, 4000))
    theta[:40] = m.cost - m.kappa  # the dominance boundary itself
    expected = [m.probability(float(a), float(b), int(c)) for a, b, c in zip(n, theta, present, strict=True)]
    assert m.probability_columns(n, theta, present).tolist() == expected


def test_the_column_legs_and_decisions_are_the_scalar_ones_exactly() -> None:
    model = _model("negative_feedback")
    n = np.concatenate([np.linspace(0.0, 12.0, 97), [0.5, 1.0, 4.0, 12.0, 13.5]])
    legs = batch.legs(model.rates, n, model.dt)
    for k, v in enumerate(n):
        assert [float(c[k]) for c in legs] == list(model.legs(float(v)))
    theta = np.linspace(0.0, 0.95, n.size)
    present = np.full(n.size, 12.0)
    for redecide in (True, False):
        draft, stay = batch.decisions(model.rule, n, theta, present, redecide)
        for k in range(n.size):
            assert (float(draft[k]), float(stay[k])) == model.rule.decisions(float(n[k]), float(theta[k]), 12.0,
                                                                              redecide)


@pytest.mark.parametrize("mechanism", COLUMNED)
@pytest.mark.parametrize("choice", ["random", "foragers_first", "idle_first"])
def test_every_lane_ends_as_its_scalar_run_bit_for_bit(mechanism: str, choice: str) -> None:
    model = _model(mechanism, **{"human.recruitments": [{"time": 600.0, "count": 5, "choice": choice}]})
    kappas = np.linspace(-0.25, 0.75, 6)
    stack = batch.stacked(model.rule.mechanism, {"kappa": kappas})
    stacked_model = mf.MeanField(model.scenario, mf.Rule(stack, False), model.rates, model.redecide)
    start = np.repeat(model.initial()[:, None], kappas.size, axis=1)
    steps = mf._removal_steps(model, mf.scheduled(model.scenario))
    lanes = batch.simulate(stacked_model, start, np.full(kappas.size, 12.0), 0, steps)
    for lane, kappa in enumerate(kappas):
        one = mf.MeanField(model.scenario, mf.Rule.of(batch.stacked(model.rule.mechanism, {"kappa": float(kappa)})),
                           model.rates, model.redecide)
        run = mf.simulate(one, record=False)
        assert bool(lanes.survived[lane]) == run.survived
        assert tuple(lanes.final[:, lane].tolist()) == run.final[0]
        assert float(lanes.present[lane]) == run.final[1]
    assert 0 < lanes.survived.sum() < kappas.size or mechanism == "no_feedback"  # both outcomes are in the test


def test_the_phase_map_is_the_one_cell_at_a_time_map(monkeypatch) -> None:
    model = _model("negative_feedback")
    axes = ("kappa", np.linspace(-0.25, 0.75, 5), "lambda", np.linspace(0.5, 15.0, 5))
    columns = mf.phase_map(model, *axes)
    monkeypatch.setattr(batch, "supports", lambda rule: False)
    one_by_one = mf.phase_map(model, *axes)
    assert columns.equals(one_by_one)
    assert 0 < columns.survived.sum() < len(columns)


def test_quenched_and_root_finding_rules_keep_the_scalar_loop() -> None:
    assert not batch.supports(_model("response_threshold").rule)      # per-robot thresholds
    assert not batch.supports(_model("monotone_utility").rule)        # no column method
    assert batch.supports(_model("negative_feedback").rule)


def test_the_column_illinois_method_takes_the_scalar_methods_iterates_bracket_for_bracket() -> None:
    rng = np.random.default_rng(5)
    shift = rng.uniform(-3.0, 3.0, 200)
    power = rng.integers(1, 4, 200)
    lo, hi = shift - rng.uniform(0.0, 4.0, 200), shift + rng.uniform(0.0, 4.0, 200)
    lo[:5] = shift[:5]  # a root at an end

    def f(x: np.ndarray, lanes: np.ndarray) -> np.ndarray:
        return (x - shift[lanes]) ** power[lanes] + 0.1 * (x - shift[lanes])

    found = batch.illinois(f, lo, hi)
    for k in range(200):
        one = mf._illinois(lambda v, k=k: float(f(np.array([v]), np.array([k]))[0]), float(lo[k]), float(hi[k]))
        assert float(found[k]) == one


@pytest.mark.parametrize("mechanism", ["negative_feedback", "positive_feedback", "positive_feedback_best_response"])
def test_the_fixed_points_found_in_columns_are_the_scalar_scans(mechanism: str, monkeypatch) -> None:
    model = _model(mechanism)
    columns = mf.bifurcation(model)
    monkeypatch.setattr(batch, "supports", lambda rule: False)
    assert columns.equals(mf.bifurcation(model)) and len(columns) > 0
