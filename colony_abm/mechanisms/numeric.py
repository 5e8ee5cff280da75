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
