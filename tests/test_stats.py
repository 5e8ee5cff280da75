"""The statistics, against worked textbook examples and their formulas."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from colony_abm.stats import bootstrap
from colony_abm.stats.bootstrap import bootstrap_ci, mean_difference
from colony_abm.stats.proportions import fisher_exact, holm, wilson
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


def test_bootstrap_is_reproducible_by_seed_and_covers_the_truth():
    rng = np.random.default_rng(5)
    a, b = rng.normal(1.0, 1.0, 200), rng.normal(0.0, 1.0, 200)
    first = bootstrap_ci((a, b), mean_difference, seed=11)
    assert first == bootstrap_ci((a, b), mean_difference, seed=11)
    assert first != bootstrap_ci((a, b), mean_difference, seed=12)
    estimate, lower, upper = first
    assert lower < 1.0 < upper and lower < estimate < upper
    assert upper - lower == pytest.approx(2 * 1.96 * np.sqrt(2 / 200), rel=0.15)


def test_bootstrap_of_an_empty_sample_is_no_estimate_and_no_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = bootstrap_ci((np.array([]), np.array([1.0, 2.0])), mean_difference, seed=0)
    assert all(np.isnan(x) for x in out)


# Efron & Tibshirani (1993), "An Introduction to the Bootstrap", Table 2.1: days of survival of mice
# after surgery. The ideal (B = infinity) bootstrap standard error of the treatment mean is 23.36 (Table 2.2).
TREATMENT = np.array([94, 197, 16, 38, 99, 141, 23.0])
CONTROL = np.array([52, 104, 146, 10, 51, 30, 40, 27, 46.0])


def ideal_sums(x: np.ndarray) -> np.ndarray:
    """The ideal bootstrap distribution of a resample's sum, for integer data: P(sum = s), s = 0, 1, ..."""
    n = len(x)
    pmf = np.zeros(int(n * x.max()) + 1)
    for bars in itertools.combinations(range(2 * n - 1), n - 1):  # each resample as its counts per point
        k = np.diff((-1, *bars, 2 * n - 1)) - 1
        pmf[int(k @ x)] += math.factorial(n) / math.prod(math.factorial(int(j)) for j in k) / n**n
    return pmf


def ideal_difference() -> tuple[np.ndarray, np.ndarray]:
    """(values, P) of the ideal bootstrap distribution of mean(TREATMENT) - mean(CONTROL) = (9 s - 7 c) / 63."""
    sums, control_sums = ideal_sums(TREATMENT), ideal_sums(CONTROL)
    treatment, control = np.zeros(9 * sums.size - 8), np.zeros(7 * control_sums.size - 6)
    treatment[::9], control[::7] = sums, control_sums
    pmf = np.convolve(treatment, control[::-1])
    return (np.arange(pmf.size) - (control.size - 1)) / 63, pmf


def quantiles(values: np.ndarray, pmf: np.ndarray, level: float = 0.95) -> np.ndarray:
    """The exact percentile interval: the smallest values whose probability below reaches each tail."""
    return values[np.searchsorted(np.cumsum(pmf), [(1 - level) / 2, (1 + level) / 2])]


def test_the_ideal_bootstrap_of_the_mouse_data_has_efron_and_tibshiranis_standard_error():
    pmf = ideal_sums(TREATMENT)
    means = np.arange(pmf.size) / 7
    assert pmf.sum() == pytest.approx(1.0) and pmf @ means == pytest.approx(TREATMENT.mean())
    assert np.sqrt(pmf @ (means - TREATMENT.mean()) ** 2) == pytest.approx(23.36, abs=0.005)


def test_the_percentile_interval_is_the_ideal_bootstraps_quantiles_for_one_sample_and_two():
    """20,000 resamples put each bound within 1.5 days of the exact one (about 3 Monte Carlo
    standard deviations of a 2.5 % quantile here, where the bootstrap's standard error is 23 to 27)."""
    pmf = ideal_sums(TREATMENT)
    estimate, *interval = bootstrap_ci((TREATMENT,), np.mean, seed=0, resamples=20_000)
    assert estimate == pytest.approx(86.857, abs=5e-4)
    assert interval == pytest.approx(quantiles(np.arange(pmf.size) / 7, pmf), abs=1.5)
    estimate, *interval = bootstrap_ci((TREATMENT, CONTROL), mean_difference, seed=0, resamples=20_000)
    assert estimate == pytest.approx(30.63, abs=5e-3)
    assert interval == pytest.approx(quantiles(*ideal_difference()), abs=1.5)


def test_the_interval_is_scipys_percentile_bootstrap_on_the_seeds_generator():
    from scipy import stats as st

    rng = np.random.default_rng(np.random.SeedSequence(4))
    theirs = st.bootstrap((TREATMENT, CONTROL), mean_difference, n_resamples=2000, method="percentile", rng=rng)
    assert bootstrap_ci((TREATMENT, CONTROL), mean_difference, seed=4)[1:] == tuple(theirs.confidence_interval)


def test_a_one_point_sample_is_its_own_every_resample():
    a = np.random.default_rng(3).normal(size=50)
    _, low, high = bootstrap_ci((a,), np.mean, seed=2)
    assert bootstrap_ci((a, np.array([0.5])), mean_difference, seed=2) == pytest.approx(
        (a.mean() - 0.5, low - 0.5, high - 0.5), abs=1e-12)
    assert bootstrap_ci((np.array([4.0]),), np.mean) == (4.0, 4.0, 4.0)


def test_a_large_samples_resamples_drawn_in_batches_give_the_same_interval(monkeypatch):
    x = np.random.default_rng(1).normal(size=333)
    whole = bootstrap_ci((x,), np.mean, seed=4)
    monkeypatch.setattr(bootstrap, "MAX_DRAWS", 999)  # three resamples per batch
    assert bootstrap_ci((x,), np.mean, seed=4) == whole


# --- Firth's penalised logistic regression -------------------------------------------------------

def _separated():
    """Negative feedback never fails; the positive variant fails more as more robots are taken."""
    counts = np.arange(1, 6, dtype=float)
    design = pd.DataFrame({"intercept": 1.0, "positive": np.repeat([0.0, 1.0], 5),
                           "count": np.tile(counts - 3, 2)})
    design["positive:count"] = design["positive"] * design["count"]
    return design, np.array([0, 0, 0, 0, 0, 0, 1, 3, 6, 10]), np.full(10, 10)


def _jeffreys(X, y, m, beta):
    """The Jeffreys-penalised log-likelihood, written out independently of the module."""
    eta = X @ beta
    mu = 1 / (1 + np.exp(-eta))
    loglik = np.sum(y * np.log(mu) + (m - y) * np.log1p(-mu))
    return loglik + 0.5 * np.log(np.linalg.det(X.T @ np.diag(m * mu * (1 - mu)) @ X))


def test_firth_on_separated_data_is_finite_and_maximises_the_jeffreys_penalised_likelihood():
    from scipy import optimize

    from colony_abm.stats.firth import firth_logistic

    design, y, m = _separated()
    assert not y[design['positive'] == 0].any()  # no failure at all in one arm: the MLE does not exist
    fit = firth_logistic(design, y, m)
    assert fit.converged and np.isfinite(fit.table.to_numpy()).all()
    assert (fit.table["se"] > 0).all()
    X = design.to_numpy()
    direct = optimize.minimize(lambda b: -_jeffreys(X, y, m, b), np.zeros(4), method="BFGS",
                               options={"gtol": 1e-10})
    assert fit.table["coef"].to_numpy() == pytest.approx(direct.x, abs=1e-6)
    assert (fit.table["lower"] < fit.table["coef"]).all() and (fit.table["coef"] < fit.table["upper"]).all()


def test_firth_on_a_two_by_two_table_adds_a_half_to_every_cell():
    """Saturated model: Firth's estimate is the log odds ratio with 0.5 added to each cell (Haldane)."""
    from colony_abm.stats.firth import firth_logistic

    design = pd.DataFrame({"intercept": [1.0, 1.0], "treated": [0.0, 1.0]})
    fit = firth_logistic(design, np.array([0, 30]), np.array([30, 30]))
    assert fit.table.loc["treated", "coef"] == pytest.approx(np.log(30.5 * 30.5 / (0.5 * 0.5)), abs=1e-7)
    assert fit.table.loc["intercept", "coef"] == pytest.approx(np.log(0.5 / 30.5), abs=1e-7)
    fit = firth_logistic(design, np.array([20, 45]), np.array([100, 100]))
    assert fit.table.loc["treated", "coef"] == pytest.approx(np.log(45.5 * 80.5 / (55.5 * 20.5)), abs=1e-7)


def test_firth_profile_interval_is_where_the_penalised_deviance_reaches_the_chi_square_cut():
    from scipy import stats as st

    from colony_abm.stats.firth import _fit, firth_logistic, penalised_loglik

    design, y, m = _separated()
    fit = firth_logistic(design, y, m)
    X = design.to_numpy()
    best = penalised_loglik(X, y, m, fit.table["coef"].to_numpy())
    for bound in ("lower", "upper"):
        b = fit.table.loc["positive", bound]
        constrained, _, _ = _fit(X, y.astype(float), m.astype(float), {1: b})
        assert 2 * (best - penalised_loglik(X, y, m, constrained)) == pytest.approx(st.chi2.ppf(0.95, 1), abs=1e-5)
    assert fit.table.loc["positive", "p_value"] < 0.01


# --- intervals for differences ---------------------------------------------------------------------

@pytest.mark.parametrize(("args", "expected"), [  # Newcombe (1998), Table II, method 10
    ((56, 70, 48, 80), (0.0524, 0.3339)), ((9, 10, 3, 10), (0.1705, 0.8090)), ((0, 10, 0, 20), (-0.1611, 0.2775))])
def test_newcombe_difference_interval_matches_his_table(args, expected):
    from colony_abm.stats.proportions import newcombe_difference

    _, lo, hi = newcombe_difference(*args)
    assert (lo, hi) == pytest.approx(expected, abs=5e-5)


def test_paired_newcombe_interval_matches_altmans_worked_example():
    """Altman et al., Statistics with Confidence (2000), Table 6.2: pairs [[14, 5], [0, 22]].

    The limits are those of R's biostatUZH::confIntPairedProportion on that table.
    """
    from colony_abm.stats.proportions import newcombe_paired_difference

    d, lo, hi = newcombe_paired_difference(14, 5, 0, 22)
    assert d == pytest.approx(5 / 41)
    assert (lo, hi) == pytest.approx((0.01148324, 0.22649268), abs=2e-6)


def test_paired_newcombe_interval_reduces_to_the_margins_and_covers_the_truth():
    from colony_abm.stats.proportions import newcombe_paired_difference

    _, lo, hi = newcombe_paired_difference(4, 0, 0, 14)  # all concordant: the interval does not collapse
    assert lo < -0.1 and hi > 0.1

    d, lo, hi = newcombe_paired_difference(0, 0, 0, 40)
    assert d == 0 and lo < 0 < hi and hi == pytest.approx(wilson(0, 40)[1], abs=1e-12)
    rng = np.random.default_rng(3)
    covered = 0
    for _ in range(400):
        a = rng.random(60) < 0.3
        b = a & (rng.random(60) < 0.6)  # b fails only where a did: positively correlated, true d = 0.12
        table = (int(np.sum(a & b)), int(np.sum(a & ~b)), int(np.sum(~a & b)), int(np.sum(~a & ~b)))
        _, lo, hi = newcombe_paired_difference(*table)
        covered += lo <= 0.12 <= hi
    assert 0.92 <= covered / 400 <= 0.99


def test_mcnemar_exact_p_value():
    from colony_abm.stats.proportions import mcnemar

    assert mcnemar(0, 0) == 1.0
    assert mcnemar(10, 0) == pytest.approx(2 * 0.5**10)
    assert mcnemar(3, 3) == pytest.approx(1.0)


# --- power -----------------------------------------------------------------------------------------

@pytest.mark.parametrize(("h", "n"), [(0.2, 392), (0.5, 63)])  # Cohen (1988), Table 6.4.1
def test_two_proportion_power_reaches_80_percent_at_cohens_sample_sizes(h, n):
    from colony_abm.stats.power import two_proportions_power

    p1 = 0.5
    p2 = float(np.sin(np.arcsin(np.sqrt(p1)) + h / 2) ** 2)
    assert two_proportions_power(p1, p2 - p1, n, n) == pytest.approx(0.80, abs=0.006)
    assert two_proportions_power(p1, p2 - p1, n // 2, n // 2) < 0.6


def test_the_detectable_difference_is_the_inverse_of_the_power():
    from colony_abm.stats.power import detectable, two_proportions_power

    mde = detectable(lambda d: two_proportions_power(0.05, d, 24, 24), upper=0.95)
    assert two_proportions_power(0.05, mde, 24, 24) == pytest.approx(0.8, abs=1e-6)
    assert 0.2 < mde < 0.4
    assert np.isnan(detectable(lambda d: two_proportions_power(0.5, d, 2, 2), upper=0.5))


def test_the_detectable_mean_has_80_percent_power_under_the_normal_test():
    from colony_abm.stats.power import detectable_mean

    shift = detectable_mean(2.0, 50) * np.sqrt(50) / 2.0  # the test statistic's mean at that effect
    assert stats_norm_cdf(shift - 1.959964) + stats_norm_cdf(-shift - 1.959964) == pytest.approx(0.8, abs=1e-3)


def stats_norm_cdf(x: float) -> float:
    from scipy import stats as st

    return float(st.norm.cdf(x))


def test_mcnemar_power_agrees_with_simulated_mcnemar_tests():
    """Connor's formula against the rejection rate of the (uncorrected) McNemar chi-square test.

    The normal approximation is a little conservative (here 0.69 against about 0.73 simulated).
    """
    from scipy import stats as st

    from colony_abm.stats.power import mcnemar_power

    rng = np.random.default_rng(8)
    p10, p01, n = 0.15, 0.05, 120
    draws = rng.multinomial(n, [p10, p01, 1 - p10 - p01], size=4000)
    b, c = draws[:, 0], draws[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        chi2 = (b - c) ** 2 / (b + c)
    rejected = np.mean(np.nan_to_num(chi2) > st.chi2.ppf(0.95, 1))
    assert rejected - 0.06 < mcnemar_power(p10, p01, n) <= rejected + 0.01


