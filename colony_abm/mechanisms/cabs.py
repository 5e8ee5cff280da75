"""NumPy's ``np.abs`` of a complex array, in compiled code, value for value.

NumPy's array loop does not call the C library's ``hypot`` (as a Python
``abs``, a NumPy scalar and Numba's ``abs`` do): it computes, with
L = max(|re|, |im|) and S = min(|re|, |im|),

    |z| = L * sqrt(S / L * S / L + 1)        (0 when L = 0)

with the square and the sum one fused multiply-add where the CPU's NumPy
loop has FMA (AVX2 and later), separately where it does not. Both
differ from ``hypot`` in the last bit for about one value in six.
:func:`numpy_form` is the form this process's NumPy uses, found by asking it
once (on values where the forms differ); -1 when it is neither (then a
caller needing NumPy's values must ask NumPy). Finite values only.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from llvmlite import ir
from numba import njit
from numba.core import types
from numba.extending import intrinsic

UNFUSED, FUSED = 0, 1


@intrinsic
def _fma(typingctx, x, y, z):
    """x * y + z rounded once (LLVM's fma, the CPU's instruction where it has one)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def absolute(z: complex, form: int) -> float:
    """|z| as NumPy's complex array loop computes it (``form`` FUSED or UNFUSED; z finite)."""
    re, im = abs(z.real), abs(z.imag)
    larger, smaller = max(re, im), min(re, im)
    ratio = smaller / larger if larger != 0.0 else 0.0
    # (the intrinsic's first argument, the typing context, is Numba's to pass)
    inner = _fma(ratio, ratio, 1.0) if form == FUSED else ratio * ratio + 1.0  # type: ignore[call-arg]
    return math.sqrt(inner) * larger


@njit(cache=True)
def _all(z: np.ndarray, form: int) -> np.ndarray:
    out = np.empty(z.size)
    for i in range(z.size):
        out[i] = absolute(z[i], form)
    return out


@functools.cache
def numpy_form() -> int:
    """Which form NumPy's ``np.abs`` takes here (FUSED, UNFUSED), -1 if neither gives its values."""
    rng = np.random.default_rng(0)
    probe = rng.uniform(-30.0, 30.0, 512) + 1j * rng.uniform(-30.0, 30.0, 512)
    probe[:8] = [0.0, 3.0, 4.0j, -2.0 + 1.0j, 1.0 - 1.0j, 5.0 + 5.0j, -0.0, 1e-300 + 1.0j]
    expected = np.abs(probe)
    for form in (FUSED, UNFUSED):
        if np.array_equal(_all(probe, form), expected):
            return form
    return -1

