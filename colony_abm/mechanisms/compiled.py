"""Closed-form probabilities compiled, so that a kernel can take many steps without asking Python.

A uniform mechanism's probability depends on (n, theta, n_present) alone;
where it is a closed form, :func:`probability` computes it in compiled code
with the same floating-point operations in the same order as the
mechanism's own ``probability`` (so the same value, bit for bit: the tests
compare them on a grid). :func:`rule_of` names the rule of a mechanism, or
:data:`NONE` when only Python can answer (a numerical root, a CDF, a
subclass, a plug-in): the kernel then stops at each decision and asks.
A monotone utility of a built-in form is compiled too: its root is found by
SciPy's Brent iteration step for step (:mod:`.roots`), so the same value.
:func:`thresholds_of` names the one per-robot rule compiled (fixed response
thresholds).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.no_feedback import NoFeedback
from colony_abm.mechanisms.positive_feedback import PositiveFeedback, PositiveFeedbackBestResponse
from colony_abm.mechanisms.response_threshold import ResponseThreshold
from colony_abm.mechanisms.roots import FORM_CODES
from colony_abm.mechanisms.utilities import FORMS, MonotoneUtility, monotone_probability

NONE, NEGATIVE_FEEDBACK, NO_FEEDBACK, POSITIVE_FEEDBACK, BEST_RESPONSE, MONOTONE = 0, 1, 2, 3, 4, 5


def rule_of(mechanism: Any) -> tuple[int, np.ndarray]:
    """(rule code, parameters) of ``mechanism``; (NONE, []) unless its class is one compiled here exactly."""
    if type(mechanism) is NegativeFeedback:
        return NEGATIVE_FEEDBACK, np.array([mechanism.cost, mechanism.kappa, mechanism.lam,
                                            1.0 if mechanism.log_of_negative else 0.0])
    if type(mechanism) is NoFeedback:
        return NO_FEEDBACK, np.array([mechanism.cost, mechanism.kappa])
    for code, kind in ((POSITIVE_FEEDBACK, PositiveFeedback), (BEST_RESPONSE, PositiveFeedbackBestResponse)):
        if type(mechanism) is kind:
            return code, np.array([mechanism.cost, mechanism.kappa, mechanism.gamma, mechanism.sigma])
    if type(mechanism) is MonotoneUtility and mechanism.function is None:
        return MONOTONE, np.array([float(FORM_CODES[mechanism.form]), mechanism.cost, mechanism.kappa,
                                   mechanism.lam, FORMS[mechanism.form][1]])
    return NONE, np.zeros(0)


def thresholds_of(mechanism: Any) -> bool:
    """Whether each robot decides by its own fixed threshold, exactly as the kernel does it.

    ResponseThreshold: p_i = 1 when the signal 1 - theta is below robot i's
    threshold (the run's ``threshold`` attribute), else 0; the kernel compares
    the same numbers.
    """
    return type(mechanism) is ResponseThreshold


@njit(cache=True)
def probability(rule: int, params: np.ndarray, n: int, theta: float, n_present: int) -> float:
    """The chance that an idle robot starts foraging (the mechanism's ``probability(n, theta, n_present)``)."""
    if rule == NEGATIVE_FEEDBACK:
        return _negative_feedback(params[0], params[1], params[2], params[3] > 0.0, n, theta, n_present)
    if rule == NO_FEEDBACK:
        return 1.0 if -params[0] + params[1] + theta > 0.0 else 0.0
    if rule == POSITIVE_FEEDBACK:  # P(signal >= x*), x* = c_a - kappa - gamma (N - 1) / 2
        return _step_or_cdf(theta - (params[0] - params[1] - params[2] * (n_present - 1) / 2.0), params[3])
    if rule == BEST_RESPONSE:  # P(pi+(n, x_i) > 0)
        return _step_or_cdf(-params[0] + params[1] + theta + params[2] * n, params[3])
    if rule == MONOTONE:  # NaN where SciPy's brentq would raise (never inside its checked bracket)
        return monotone_probability(int(params[0]), params[1], params[2], params[3], params[4], n, theta,
                                    n_present)
    return math.nan


@njit(cache=True)
def _step_or_cdf(margin: float, sigma: float) -> float:
    """positive_feedback's step (sigma = 0) or Phi(margin / sigma), as it computes them."""
    if sigma <= 0.0:
        return 1.0 if margin > 0.0 else 0.0
    return 0.5 * math.erfc(-(margin / sigma) / math.sqrt(2.0))


@njit(cache=True)
def _negative_feedback(c: float, kappa: float, lam: float, log_of_negative: bool, n: int, theta: float,
                       n_present: int) -> float:
    """NegativeFeedback.probability, operation for operation."""
    if -c + kappa + lam * math.exp(-(n + 1.0)) + theta <= 0.0:
        return 0.0
    if theta >= c - kappa and not log_of_negative:
        return 1.0
    idle = n_present - n
    if idle <= 0:
        return 1.0
    gap = c - kappa - theta
    if log_of_negative:
        gap = abs(gap)
    expected = math.inf if gap <= 0.0 or lam <= 0.0 else -math.log(gap / lam) - 1.0
    return min(1.0, max(0.0, (expected - n) / idle))
