"""The statistics, against worked textbook examples and their formulas."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from colony_abm.stats.bootstrap import bootstrap_ci, mean_difference
from colony_abm.stats.proportions import fisher_exact, holm, wilson
from colony_abm.stats.regression import logistic
from colony_abm.stats.survival import kaplan_meier, log_rank

# Freireich et al. (1963) remission times of leukaemia patients (weeks), the worked example of
# Kleinbaum & Klein, "Survival Analysis" (ch. 2) and of Collett; a trailing 0 flag is censoring.
SIX_MP = [(6, 1), (6, 1), (6, 1), (6, 0), (7, 1), (9, 0), (10, 1), (10, 0), (11, 0), (13, 1), (16, 1),
          (17, 0), (19, 0), (20, 0), (22, 1), (23, 1), (25, 0), (32, 0), (32, 0), (34, 0), (35, 0)]
PLACEBO = [(t, 1) for t in (1, 1, 2, 2, 3, 4, 4, 5, 5, 8, 8, 8, 8, 11, 11, 12, 12, 15, 17, 22, 23)]


def _arrays(rows):
    t, e = zip(*rows, strict=True)
    return np.array(t, float), np.array(e, bool)


def test_kaplan_meier_reproduces_the_textbook_table():
    curve = kaplan_meier(*_arrays(SIX_MP)).set_index("time")
    expected = {6: (0.857, 0.0764), 7: (0.807, 0.0869), 10: (0.753, 0.0963), 13: (0.690, 0.1068),
                16: (0.627, 0.1141), 22: (0.538, 0.1282), 23: (0.448, 0.1346)}
    assert list(curve.index) == [0.0, *expected]
    for t, (s, se) in expected.items():
        assert curve.loc[t, "survival"] == pytest.approx(s, abs=5e-4)
        assert curve.loc[t, "se"] == pytest.approx(se, abs=5e-4)
    assert (curve["lower"] <= curve["survival"]).all() and (curve["survival"] <= curve["upper"]).all()


def test_log_rank_reproduces_the_textbook_statistic():
    t1, e1 = _arrays(SIX_MP)
    t2, e2 = _arrays(PLACEBO)
    result = log_rank(np.r_[t1, t2], np.r_[e1, e2], np.r_[["6-MP"] * 21, ["placebo"] * 21])
    assert result.statistic == pytest.approx(16.79, abs=0.01)
    assert result.df == 1 and result.p_value < 1e-4
    assert result.observed["6-MP"] == 9 and result.expected["6-MP"] == pytest.approx(19.25, abs=0.01)


def test_log_rank_of_identical_groups_is_zero():
    t, e = _arrays(SIX_MP)
    assert log_rank(np.r_[t, t], np.r_[e, e], np.r_[["a"] * 21, ["b"] * 21]).statistic == pytest.approx(0)


@pytest.mark.parametrize(("k", "n", "low", "high"), [  # Newcombe (1998), Table I, score method
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)])
def test_wilson_interval_matches_newcombes_table(k, n, low, high):
    lo, hi = wilson(k, n)
    assert lo == pytest.approx(low, abs=5e-5) and hi == pytest.approx(high, abs=5e-5)


def test_wilson_interval_is_its_formula():
    k, n, z = 7, 40, 1.959963984540054
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    assert wilson(k, n) == pytest.approx((centre - half, centre + half), abs=1e-12)


def test_fisher_exact_and_holm():
    assert fisher_exact(10, 10, 0, 10) < 1e-4
    assert fisher_exact(5, 10, 5, 10) == pytest.approx(1.0)
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])


def test_logistic_regression_on_one_binary_factor_recovers_the_group_log_odds():
    design = pd.DataFrame({"intercept": [1.0, 1.0], "treated": [0.0, 1.0]})
    fit = logistic(design, np.array([20, 45]), np.array([100, 100]))
    assert fit.converged and not fit.separated
    assert fit.table.loc["intercept", "coef"] == pytest.approx(np.log(20 / 80), abs=1e-8)
    assert fit.table.loc["treated", "coef"] == pytest.approx(np.log(45 / 55) - np.log(20 / 80), abs=1e-8)
    se = np.sqrt(1 / 20 + 1 / 80 + 1 / 45 + 1 / 55)  # Woolf's standard error of a log odds ratio
    assert fit.table.loc["treated", "se"] == pytest.approx(se, abs=1e-6)


def test_logistic_regression_reports_separation():
    design = pd.DataFrame({"intercept": [1.0, 1.0], "treated": [0.0, 1.0]})
    assert logistic(design, np.array([0, 30]), np.array([30, 30])).separated


def test_bootstrap_is_reproducible_by_seed_and_covers_the_truth():
    rng = np.random.default_rng(5)
    a, b = rng.normal(1.0, 1.0, 200), rng.normal(0.0, 1.0, 200)
    first = bootstrap_ci((a, b), mean_difference, seed=11)
    assert first == bootstrap_ci((a, b), mean_difference, seed=11)
    assert first != bootstrap_ci((a, b), mean_difference, seed=12)
    estimate, lower, upper = first
    assert lower < 1.0 < upper and lower < estimate < upper
    assert upper - lower == pytest.approx(2 * 1.96 * np.sqrt(2 / 200), rel=0.15)
