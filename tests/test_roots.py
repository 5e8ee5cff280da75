"""The compiled Brent iteration is SciPy's brentq: the same roots of the monotone utilities, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from colony_abm.mechanisms import roots
from colony_abm.mechanisms.utilities import FORMS, MonotoneUtility


def scipy_twin(mechanism: MonotoneUtility) -> MonotoneUtility:
    """The same utility given as a Python function: solved by scipy.optimize.brentq."""
    f, f_inf = FORMS[mechanism.form]
    return MonotoneUtility(form=mechanism.form, cost=mechanism.cost, kappa=mechanism.kappa, lam=mechanism.lam,
                           function=f, f_infinity=f_inf)


@pytest.mark.parametrize("form", sorted(FORMS))
def test_the_probability_and_n_star_are_scipy_s_bit_for_bit(form):
    rng = np.random.default_rng(5)
    mixed = 0
    for _ in range(150):
        ours = MonotoneUtility(form=form, cost=1.0 + rng.uniform(-0.3, 0.3), kappa=rng.uniform(-0.2, 0.6),
                               lam=rng.uniform(0.1, 8.0))
        theirs = scipy_twin(ours)
        for _ in range(12):
            n_present = int(rng.integers(1, 40))
            low, high = ours.bounds(n_present)  # mostly between Lemma 1's bounds, where the root is found
            theta = float(rng.uniform(low - 0.2, min(high, low + 2.0) + 0.2))
            for n in (int(rng.integers(0, n_present + 1)), float(rng.uniform(0.0, n_present))):
                p = ours.probability(n, theta, n_present)
                assert p == theirs.probability(n, theta, n_present)
                mixed += 0.0 < p < 1.0
            assert ours.expected_foragers(theta) == theirs.expected_foragers(theta)
    assert mixed > 200  # the roots themselves were compared, not only the dominant ends


def test_the_compiled_column_of_n_star_is_the_equilibrium_value_for_value():
    ours = MonotoneUtility(form="log", lam=0.7)
    theta = np.linspace(-0.3, 1.2, 401)
    present = np.where(theta > 0.5, 6, 12)
    expected = [scipy_twin(ours).equilibrium(t, int(n)) for t, n in zip(theta.tolist(), present.tolist(), strict=True)]
    assert ours.equilibria(theta, present).tolist() == expected


def test_the_iteration_is_brentq_on_a_plain_bracket():
    mu = MonotoneUtility()
    for theta in np.linspace(-0.4, 0.7, 23).tolist():
        ours = roots.utility_root(roots.EXPONENTIAL, 1.0, 0.25, 5.5, theta, 2.0, 10.0, 0.0, 1.0, 1e-14, 1e-15)
        bracketed = mu.marginal_utility(2.0, theta) > 0.0 > mu.marginal_utility(12.0, theta)
        if bracketed:
            assert ours == brentq(lambda p, t=theta: mu.marginal_utility(2.0 + 10.0 * p, t), 0.0, 1.0,
                                  xtol=1e-14, rtol=1e-15)
        else:  # no sign change: NaN, where SciPy raises
            assert math.isnan(ours)
