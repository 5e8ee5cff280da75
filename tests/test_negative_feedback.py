"""The paper's mechanism: marginal utility, its equilibrium and its branches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from colony_abm.mechanisms import MechanismError, NegativeFeedback, checked_probability

PAPER = NegativeFeedback(cost=1.0, kappa=0.25, lam=5.5)


def test_marginal_utility_is_the_papers_formula():
    assert PAPER.marginal_utility(2, 0.3) == pytest.approx(-1 + 0.25 + 5.5 * math.exp(-3) + 0.3)


def test_expected_foragers_solve_pi_equal_zero():
    theta = 0.4
    n_star = PAPER.expected_foragers(theta)
    assert n_star == pytest.approx(-math.log((0.75 - theta) / 5.5) - 1)
    assert PAPER.marginal_utility(n_star, theta) == pytest.approx(0.0, abs=1e-12)


def test_no_robot_starts_when_pi_is_not_positive():
    theta = 0.2
    n = math.ceil(PAPER.expected_foragers(theta))
    assert PAPER.marginal_utility(n, theta) <= 0
    assert PAPER.probability(n, theta, 12) == 0.0


def test_every_idle_robot_starts_when_foraging_is_strictly_dominant():
    assert PAPER.probability(11, 0.75, 12) == 1.0
    assert PAPER.probability(0, 3.0, 12) == 1.0


def test_mixed_region_probability_is_the_closed_form():
    n, theta, N = 1, 0.3, 12
    n_star = -math.log((0.75 - theta) / 5.5) - 1
    assert PAPER.probability(n, theta, N) == pytest.approx((n_star - n) / (N - n))


def test_probability_is_clipped_to_one_when_n_star_exceeds_the_robots():
    assert PAPER.probability(0, 0.749, 3) == 1.0


@given(n=st.integers(0, 11), share=st.floats(0.001, 0.999))
def test_expected_number_after_one_decision_is_n_star(n, share):
    N = 12
    theta = 0.75 - 5.5 * math.exp(-(n + share * (N - n) + 1.0))  # inside the mixed region, n < n* < N
    n_star = PAPER.expected_foragers(theta)
    assume(n < n_star < N)  # not so only where rounding moves n* across an integer end
    p = PAPER.probability(n, theta, N)
    assert n + (N - n) * p == pytest.approx(n_star)


@given(n=st.integers(0, 12), theta=st.floats(-5, 5), N=st.integers(1, 50))
def test_probability_is_finite_and_in_the_unit_interval(n, theta, N):
    p = PAPER.probability(min(n, N), theta, N)
    assert 0.0 <= p <= 1.0


def test_equilibrium_is_capped_by_the_robots_present():
    assert PAPER.equilibrium(0.8, 6) == 6.0
    assert PAPER.equilibrium(-3.0, 6) == 0.0


def test_lemma_1_bounds():
    assert PAPER.theta_high == pytest.approx(0.75)
    assert PAPER.theta_low == pytest.approx(0.75 - 5.5 / math.e)


def test_the_paper_values_break_assumption_2_and_the_user_is_told():
    (note,) = PAPER.notes()
    assert "Assumption 2 fails" in note and "never strictly dominant" in note
    assert NegativeFeedback(cost=1.0, kappa=0.25, lam=2.0).notes() == []


def test_the_published_slip_takes_the_real_part_of_a_negative_logarithm():
    slip = NegativeFeedback(log_of_negative=True)
    theta = 0.9  # past c_a - kappa = 0.75
    n_star = -math.log(abs(0.75 - theta) / 5.5) - 1
    assert slip.probability(2, theta, 12) == pytest.approx(min(1.0, (n_star - 2) / 10))
    assert PAPER.probability(2, theta, 12) == 1.0


class Broken:
    name = "broken"

    def probability(self, n, theta, n_present, cost=None):
        return math.nan


def test_the_framework_rejects_a_probability_that_is_not_one_naming_the_mechanism():
    with pytest.raises(MechanismError, match="'broken' returned p = nan"):
        checked_probability(Broken(), 0, 0.5, 12)


def test_the_compiled_logarithm_of_n_star_is_pythons_value_for_value():
    # n* for a table is -ln(x) - 1 in compiled code: it must be math.log's bits, not NumPy's.
    from colony_abm.mechanisms.numeric import minus_log_minus_one

    rng = np.random.default_rng(12)
    ratios = np.concatenate([rng.uniform(1e-6, 1.0, 200_000), rng.uniform(0.0, 2.0, 200_000),
                             np.exp(rng.uniform(-700.0, 700.0, 100_000)),
                             (PAPER.cost - PAPER.kappa - np.linspace(-0.5, 1.0, 100_001)) / PAPER.lam])
    ratios = ratios[ratios > 0.0]
    compiled = minus_log_minus_one(ratios)
    assert compiled.tolist() == [-math.log(x) - 1.0 for x in ratios.tolist()]


def test_the_paper_column_of_n_star_is_equilibrium_row_by_row():
    theta = np.linspace(-0.2, 1.0, 5_001)
    n_present = np.arange(theta.size) % 13
    expected = [PAPER.equilibrium(t, int(n)) for t, n in zip(theta.tolist(), n_present.tolist(), strict=True)]
    assert PAPER.equilibria(theta, n_present).tolist() == expected


def _numpy_column(m: NegativeFeedback, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
    """The column's NumPy formula (what equilibria computed before its compiled loop)."""
    gap = m.cost - m.kappa - np.asarray(theta, dtype=np.float64)
    if m.log_of_negative:
        gap = np.abs(gap)
    n = np.full(gap.shape, np.inf)
    ratio = gap / m.lam if m.lam > 0.0 else np.zeros(gap.shape)
    finite = (gap > 0.0) & (ratio > 0.0)
    n[finite] = [-math.log(x) - 1.0 for x in ratio[finite].tolist()]
    return np.minimum(np.asarray(n_present, dtype=np.float64), np.maximum(n, 0.0))


@pytest.mark.parametrize("slip", [False, True])
@pytest.mark.parametrize("lam", [5.5, 0.0, 1e-300])
def test_the_compiled_column_is_the_numpy_formula_value_for_value(slip, lam):
    m = NegativeFeedback(lam=lam, log_of_negative=slip)
    rng = np.random.default_rng(3)
    theta = np.concatenate([np.linspace(-3.0, 3.0, 4_001), rng.uniform(-1.0, 2.0, 4_000),
                            [m.cost - m.kappa, math.nan, math.inf, -math.inf, 0.0, -0.0]])
    n_present = rng.integers(0, 13, theta.size)
    got, want = m.equilibria(theta, n_present), _numpy_column(m, theta, n_present)
    assert np.array_equal(got, want, equal_nan=True) and np.array_equal(np.signbit(got), np.signbit(want))
    assert m.equilibria(theta.tolist(), 12).tolist() == _numpy_column(m, theta, np.full(theta.size, 12)).tolist()
