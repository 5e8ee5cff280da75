"""The C library's exp, log and erfc over arrays: Python's ``math`` functions, element by element.

NumPy's own ``exp`` and ``log`` differ from the C library's in the last bit
for a few per cent of inputs (measured: 4.6 % of exponentials on this
project's machine), so a column method that must equal its scalar twin bit
for bit takes these instead. Each costs about 0.1 us an element, without
Numba's import (see :mod:`colony_abm.mechanisms.numeric` for the compiled ones).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

_EXP = np.frompyfunc(math.exp, 1, 1)
_LOG = np.frompyfunc(math.log, 1, 1)
_ERFC = np.frompyfunc(math.erfc, 1, 1)


def _floats(ufunc: np.ufunc) -> Callable[[np.ndarray], np.ndarray]:
    def apply(x: np.ndarray) -> np.ndarray:
        return np.asarray(ufunc(np.asarray(x, dtype=np.float64)), dtype=np.float64)
    return apply


exp = _floats(_EXP)
log = _floats(_LOG)      # a domain error (x <= 0) raises ValueError, as math.log does
erfc = _floats(_ERFC)
