"""Every registered mechanism keeps the contract; the game theory holds as the paper states it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from colony_abm import check_mechanism, run
from colony_abm.mechanisms import (
    Decentralised,
    Decision,
    MechanismError,
    NegativeFeedback,
    build,
    checked_assignment,
    checked_probabilities,
    names,
)
from colony_abm.mechanisms.centralised import solve_assignment
from colony_abm.mechanisms.positive_feedback import PositiveFeedback, PositiveFeedbackBestResponse
from colony_abm.mechanisms.utilities import MonotoneUtility

DECENTRALISED = [n for n in names() if build(n, {}).kind == "decentralised"]
GAMES = [n for n in DECENTRALISED if hasattr(build(n, {}), "marginal_utility")]


def test_the_registry_holds_every_mechanism_of_the_comparison():
    assert set(names()) >= {"negative_feedback", "monotone_utility", "positive_feedback",
                            "positive_feedback_best_response", "no_feedback", "response_threshold",
                            "centralised"}


@pytest.mark.parametrize("name", names())
def test_every_registered_mechanism_passes_the_checker(name):
    check_mechanism(name)


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(DECENTRALISED), N=st.integers(1, 60), frac=st.floats(0, 1),
       theta=st.floats(-10, 10), cost=st.floats(0.0, 3.0))
def test_p_is_finite_and_a_probability_everywhere_including_n_equal_to_robots(name, N, frac, theta, cost):
    mech = build(name, {})
    n = round(frac * N)  # n = N included
    p = mech.probability(n, theta, N, cost)
    assert math.isfinite(p) and 0.0 <= p <= 1.0


@settings(max_examples=150, deadline=None)
@given(kappa=st.floats(0.0, 0.9), lam=st.floats(0.01, 10.0), N=st.integers(2, 40),
       frac=st.floats(0, 0.99), share=st.floats(0.001, 0.999))
def test_negative_feedback_expected_foragers_after_one_decision_is_n_star(kappa, lam, N, frac, share):
    # theta drawn inside the mixed region, where n < n* < N: there p solves n + (N - n) p = n*
    mech = NegativeFeedback(cost=1.0, kappa=kappa, lam=lam)
    n = min(int(frac * N), N - 1)
    theta = mech.theta_high - lam * math.exp(-(n + share * (N - n) + 1.0))
    n_star = mech.expected_foragers(theta)
    assume(n < n_star < N)  # not so only where rounding moves n* across an integer end
    # the region's edge decided the same way by both formulas: a marginal utility (a sum of terms of
    # theta's size) within a few ulps of theta of zero is rounding's to sign, not the rule's
    assume(mech.marginal_utility(n, theta, 1.0) > 4 * math.ulp(1.0))
    p = mech.probability(n, theta, N)
    assert n + (N - n) * p == pytest.approx(n_star, rel=1e-12, abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(lam=st.floats(0.1, 10.0), N=st.integers(2, 40), n=st.integers(0, 38),
       t1=st.floats(-2, 1.5), t2=st.floats(-2, 1.5))
def test_negative_feedback_p_increases_with_theta_and_falls_with_n(lam, N, n, t1, t2):
    mech = NegativeFeedback(lam=lam)
    n = min(n, N - 2)
    lo, hi = sorted((t1, t2))
    assert mech.probability(n, lo, N) <= mech.probability(n, hi, N) + 1e-15
    assert mech.probability(n + 1, hi, N) <= mech.probability(n, hi, N) + 1e-15


@pytest.mark.parametrize("N", [2, 6, 12, 20])  # past ~35 robots lambda e^-N is below float resolution
def test_lemma_2_removing_robots_lowers_the_threshold_where_foraging_dominates(N):
    neg = NegativeFeedback(lam=2.0)
    assert neg.bounds(N - 1)[1] < neg.bounds(N)[1] < neg.bounds()[1] + 1e-12


@pytest.mark.parametrize("N", [2, 6, 12, 40])
def test_remark_5_for_positive_feedback_removing_robots_raises_the_lower_threshold(N):
    for pos in (PositiveFeedback(), PositiveFeedbackBestResponse()):
        assert pos.bounds(N - 1)[0] > pos.bounds(N)[0]
    assert PositiveFeedback().threshold(N - 1) > PositiveFeedback().threshold(N)


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 30), theta=st.floats(-1, 2))
def test_lemma_3_recruiting_a_forager_raises_pi_under_negative_and_lowers_it_under_positive(n, theta):
    neg, pos = NegativeFeedback(), PositiveFeedbackBestResponse()
    assert neg.marginal_utility(n - 1, theta) > neg.marginal_utility(n, theta)
    assert pos.marginal_utility(n - 1, theta) < pos.marginal_utility(n, theta)


@given(n=st.integers(1, 11), theta=st.floats(-1, 2))
def test_positive_best_response_p_falls_when_foragers_are_recruited(n, theta):
    pos = PositiveFeedbackBestResponse()
    assert pos.probability(n - 1, theta, 12) <= pos.probability(n, theta, 12)


def test_the_numeric_solver_agrees_with_the_closed_form_to_1e9_on_the_papers_utility():
    closed, numeric = NegativeFeedback(), MonotoneUtility(form="exponential")
    worst = 0.0
    for N in (1, 2, 6, 12, 30):
        for n, theta in itertools.product(range(N + 1), np.linspace(-2, 1.5, 141)):
            worst = max(worst, abs(closed.probability(n, theta, N) - numeric.probability(n, theta, N)))
        for theta in np.linspace(-2, 0.74, 50):
            assert numeric.equilibrium(theta, N) == pytest.approx(closed.equilibrium(theta, N), abs=1e-9)
    assert worst <= 1e-9


@pytest.mark.parametrize("form", ["log", "linear"])
def test_other_monotone_forms_solve_their_own_equilibrium(form):
    mech = MonotoneUtility(form=form, kappa=0.9, lam=0.3)
    n, theta, N = 1, 0.7, 12
    p = mech.probability(n, theta, N)
    assert 0 < p < 1
    assert mech.marginal_utility(n + (N - n) * p, theta) == pytest.approx(0.0, abs=1e-10)


def test_a_user_function_is_a_mechanism():
    mech = MonotoneUtility(function=lambda n: 1.0 / (1.0 + n), lam=1.0)
    p = mech.probability(0, 0.5, 12)
    assert mech.marginal_utility(12 * p, 0.5) == pytest.approx(0.0, abs=1e-10)


def test_positive_feedback_threshold_is_the_laplacian_belief_indifference():
    pos = PositiveFeedback(cost=1.0, kappa=0.25, gamma=0.05, sigma=0.05)
    x = pos.threshold(12)
    assert np.mean([pos.marginal_utility(k, x) for k in range(12)]) == pytest.approx(0.0, abs=1e-12)
    assert pos.probability(0, x, 12) == pytest.approx(0.5)


def test_vectorised_probabilities_are_validated_naming_the_mechanism():
    class Bad(Decentralised):
        name = "bad"

        def probabilities(self, decision):
            return np.full(decision.robots.size, 1.5)

    d = Decision(np.arange(3), np.zeros(3), np.zeros(3), 3, np.ones(3))
    with pytest.raises(MechanismError, match=r"'bad' returned p = 1\.5 for robot 0"):
        checked_probabilities(Bad(), d)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(0.01, 5.0), st.floats(0.0, 12.0), st.booleans(),
       st.lists(st.floats(-2.0, 3.0, allow_nan=False), min_size=1, max_size=40))
def test_negative_feedback_n_star_for_a_column_equals_it_value_by_value(kappa, lam, cost, slip, thetas):
    mech = NegativeFeedback(cost=cost, kappa=kappa, lam=lam, log_of_negative=slip)
    theta = np.array(thetas)
    n_present = np.arange(theta.size) % 13
    expected = [mech.equilibrium(t, int(n)) for t, n in zip(thetas, n_present, strict=True)]
    np.testing.assert_array_equal(mech.equilibria(theta, n_present), expected)


def test_the_checker_rejects_an_n_star_column_that_disagrees_with_n_star():
    class Drifting(NegativeFeedback):
        name = "drifting"

        def equilibria(self, theta, n_present):
            return super().equilibria(theta, n_present) + 1e-12

    with pytest.raises(MechanismError, match="'drifting': equilibria disagrees with equilibrium"):
        check_mechanism(Drifting(), simulate=False)


def test_a_centralised_assignment_must_send_distinct_idle_robots():
    mech = build("centralised", {})
    with pytest.raises(MechanismError, match="not idle"):
        checked_assignment(mech, [5], np.array([1, 2]))
    with pytest.raises(MechanismError, match="twice"):
        checked_assignment(mech, [1, 1], np.array([1, 2]))


@pytest.mark.parametrize("solver", ["assignment", "milp"])
def test_the_assignment_program_finds_the_cheapest_assignment(solver):
    rng = np.random.default_rng(3)
    robots = rng.uniform(-5, 5, 6) + 1j * rng.uniform(-5, 5, 6)
    sources = rng.uniform(-20, 20, 3) + 1j * rng.uniform(-20, 20, 3)
    cost = rng.uniform(0.5, 1.5, 6)
    rows, cols = solve_assignment(robots, sources, cost, 3, solver=solver)
    got = sum(cost[i] * abs(robots[i] - sources[j]) for i, j in zip(rows, cols, strict=True))
    best = min(sum(cost[i] * abs(robots[i] - sources[j]) for i, j in zip(pick, perm, strict=True))
               for pick in itertools.combinations(range(6), 3) for perm in itertools.permutations(range(3)))
    assert got == pytest.approx(best, rel=1e-9)


@pytest.mark.parametrize("name", names())
def test_each_mechanism_runs_the_paper_scenario_end_to_end_into_its_tables(name, tmp_path):
    # the figures draw the tables whatever the mechanism: test_api and test_cli write them once
    result = run("paper", seed=1, overrides={"mechanism.name": name})
    assert result.summary["t_end"] > 0 and len(result.events) > 0
    result.write(tmp_path, figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["events.parquet", "run.json", "timeseries.parquet"]
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "timeseries.parquet"), result.timeseries)


def test_switching_mechanism_starts_from_the_new_mechanisms_defaults(paper):
    s = paper.replace({"mechanism.name": "positive_feedback", "mechanism.params.gamma": 0.1})
    assert s.mechanism.params == {"gamma": 0.1}


@pytest.mark.parametrize("params", [{}, {"shift": 0.13, "low": 0.1, "high": 0.9}, {"low": 0.5, "high": 0.5}])
def test_response_thresholds_column_of_equilibria_is_its_equilibrium_value_for_value(params):
    mech = build("response_threshold", params)
    rng = np.random.default_rng(7)
    theta, present = rng.uniform(-0.5, 1.5, 3000), rng.integers(0, 14, 3000)
    ours = mech.equilibria(theta, present).tolist()
    assert ours == [mech.equilibrium(t, n) for t, n in zip(theta.tolist(), present.tolist(), strict=True)]
    assert 0.0 in ours and max(ours) == 13.0 and len(set(ours)) > (2 if params.get("low") != 0.5 else 1)


@pytest.mark.parametrize(("name", "params"), [
    ("positive_feedback", {}), ("positive_feedback", {"sigma": 0.0}), ("positive_feedback", {"gamma": 0.2}),
    ("positive_feedback_best_response", {}), ("positive_feedback_best_response", {"sigma": 0.0}),
    ("positive_feedback_best_response", {"gamma": 0.1, "sigma": 0.3}), ("no_feedback", {}),
    ("no_feedback", {"kappa": 0.1})])
def test_the_games_columns_of_equilibria_are_their_equilibrium_value_for_value(name, params):
    mech = build(name, params)
    rng = np.random.default_rng(11)
    theta, present = rng.uniform(-0.5, 1.5, 3000), rng.integers(0, 14, 3000)
    ours = mech.equilibria(theta, present).tolist()
    assert ours == [mech.equilibrium(t, n) for t, n in zip(theta.tolist(), present.tolist(), strict=True)]
    assert len(set(ours)) > 2


def test_the_best_responses_column_keeps_each_rows_slow_iteration():
    mech = build("positive_feedback_best_response", {})
    theta = np.linspace(0.1, 0.9, 4001)  # through the region where the iteration from N takes long
    present = np.full(theta.size, 12)
    steps = []
    for t in theta.tolist():
        k, n = 12.0, 0
        while n < 200:
            n += 1
            nxt = 12 * mech.probability(max(k - 1.0, 0.0), t, 12)
            if abs(nxt - k) < 1e-9:
                break
            k = nxt
        steps.append(n)
    assert max(steps) > 50 and sum(s > 16 for s in steps) > 16  # the tail is long and wider than TAIL rows
    assert mech.equilibria(theta, present).tolist() == [mech.equilibrium(t, 12) for t in theta.tolist()]
