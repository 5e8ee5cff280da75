"""Brent's method in compiled code, step for step SciPy's ``brentq`` (its C ``brentq``).

:func:`brent` finds the zero of a compiled function ``f(x, params)`` in
[lo, hi] with the same function evaluations and the same floating-point
operations in the same order as ``scipy.optimize.brentq`` on the same
function in Python (the same root, bit for bit: tests compare them). It
returns NaN where SciPy would raise (no sign change, a NaN value, or no
convergence within its 100 iterations): the caller then asks SciPy, which
raises as before. :func:`utility_root` is it on one of :mod:`.utilities`'
built-in marginal utilities along a line, pi(a + b x, theta) = 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EXPONENTIAL, LOG, LINEAR = 0, 1, 2  # the built-in forms of f, as :mod:`.utilities` names them
FORM_CODES = {"exponential": EXPONENTIAL, "log": LOG, "linear": LINEAR}
RTOL = 4.0 * 2.220446049250313e-16  # SciPy's default rtol, 4 machine epsilons
MAXITER = 100  # SciPy's default


@njit(cache=True)
def feedback(form: int, n: float) -> float:
    """f(n) of a built-in form, as :data:`.utilities.FORMS` computes it."""
    if form == EXPONENTIAL:
        return math.exp(-(n + 1.0))
    if form == LOG:
        return -math.log(n + 1.0)
    return -n


@njit(cache=True)
def utility(form: int, c: float, kappa: float, lam: float, n: float, theta: float) -> float:
    """pi(n, theta) = -c + kappa + theta + lambda f(n), in MonotoneUtility.marginal_utility's order."""
    return -c + kappa + theta + lam * feedback(form, n)


@njit(cache=True)
def _negative(x: float) -> bool:
    return math.copysign(1.0, x) < 0.0  # C's signbit


ON_LINE, EXCESS = 0, 1  # the functions :func:`evaluate` computes


@njit(cache=True)
def evaluate(function: int, x: float, p: np.ndarray) -> float:
    """ON_LINE: pi(a + b x, theta), p = (form, c, kappa, lambda, theta, a, b); EXCESS: :func:`excess`."""
    if function == ON_LINE:
        return utility(int(p[0]), p[1], p[2], p[3], p[5] + p[6] * x, p[4])
    return excess(x, p)


@njit(cache=True)
def excess(u: float, p: np.ndarray) -> float:
    """The multi-task game's robots wanted at level u beyond the idle ones, as equilibrium._scarce's excess(u).

    p = (idle robots, then (gap_k, lambda_k, n_k) for each task in the support).
    """
    total = 0.0
    for at in range(1, p.size, 3):
        ratio = (u + p[at]) / p[at + 1]
        if ratio <= 0.0:
            total += math.inf
        else:
            want = -math.log(ratio) - 1.0 - p[at + 2]
            total += want if want > 0.0 else 0.0
    return total - p[0]


@njit(cache=True)
def utility_root(form: int, c: float, kappa: float, lam: float, theta: float, a: float, b: float,
                 lo: float, hi: float, xtol: float, rtol: float) -> float:
    """The x in [lo, hi] with pi(a + b x, theta) = 0 by SciPy's Brent iteration (NaN where SciPy raises)."""
    return brent(ON_LINE, np.array([float(form), c, kappa, lam, theta, a, b]), lo, hi, xtol, rtol)


@njit(cache=True)
def brent(f: int, p: np.ndarray, lo: float, hi: float, xtol: float, rtol: float) -> float:
    """The x in [lo, hi] with evaluate(f, x, p) = 0 by SciPy's Brent iteration (NaN where SciPy raises)."""
    xpre, xcur = lo, hi
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = evaluate(f, xpre, p)
    fcur = evaluate(f, xcur, p)
    if math.isnan(fpre) or math.isnan(fcur):
        return math.nan
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if _negative(fpre) == _negative(fcur):
        return math.nan
    for _ in range(MAXITER):
        if fpre != 0.0 and fcur != 0.0 and _negative(fpre) != _negative(fcur):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):  # good short step
                spre = scur
                scur = stry
            else:  # bisect
                spre = sbis
                scur = sbis
        else:  # bisect
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = evaluate(f, xcur, p)
        if math.isnan(fcur):
            return math.nan
    return math.nan
