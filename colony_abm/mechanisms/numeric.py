"""Compiled elementwise numerics of the mechanisms' column methods, imported when a column is computed.

Kept apart so that building or asking a mechanism one value at a time (a
scenario's validation, the mean-field model) never imports Numba.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def minus_log_minus_one(ratio: np.ndarray) -> np.ndarray:
    """-ln(x) - 1 for each x: Numba's ``math.log`` is the C library's ``log``, as Python's is (tested equal)."""
    out = np.empty(ratio.size)
    for k in range(ratio.size):
        out[k] = -math.log(ratio[k]) - 1.0
    return out


@njit(cache=True)
def negative_feedback_equilibria(bias: float, lam: float, absolute: bool, theta: np.ndarray,
                                 n_present: np.ndarray) -> np.ndarray:
    """NegativeFeedback.equilibria's NumPy formula for one column, element by element, value for value.

    ``bias`` is c - kappa (as Python computes it): gap = bias - theta (its absolute value when
    ``absolute``), ratio = gap / lambda (0 when lambda <= 0), n = -ln(ratio) - 1 where gap and ratio
    are positive, else infinity; the result min(n_present, max(n, 0)). n is never NaN (a NaN gap is
    not positive), so NumPy's maximum and minimum are the comparisons.
    """
    out = np.empty(theta.size)
    for k in range(theta.size):
        gap = bias - theta[k]
        if absolute:
            gap = abs(gap)
        ratio = gap / lam if lam > 0.0 else 0.0
        n = -math.log(ratio) - 1.0 if gap > 0.0 and ratio > 0.0 else math.inf
        if n < 0.0:
            n = 0.0
        cap = n_present[k]
        out[k] = cap if cap < n or cap != cap else n
    return out
