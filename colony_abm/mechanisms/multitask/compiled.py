"""The multi-task negative-feedback rule compiled, so that a kernel can take many steps without asking Python.

:func:`probabilities` is :meth:`TasksNegativeFeedback.probabilities` in
compiled code. Where the equilibrium has a closed form (no task in the support,
one, or idle robots to spare) it uses the same floating-point operations in
the same order, so the same row bit for bit. Where robots are scarce the level
u is found by bisection to the last bit of a double instead of scipy's Brent
(to 1e-15): the rows then agree within about 1e-12 (tested). A simulation uses
this one function for every decision of the mechanism, in the kernel and in
Python alike, so that a run is the same however its steps are taken.
:func:`rule_of` gives the parameters of a mechanism whose class is exactly
``TasksNegativeFeedback``, else None. :func:`closed_counts` gives the
equilibrium's expected robots per task where they have a closed form (the
central authority's targets, bit for bit), and says when they have not.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from colony_abm.mechanisms import roots
from colony_abm.mechanisms.multitask.negative_feedback import TasksNegativeFeedback

# what the kernel's start of step decides by (core/tasks/allocation.py: the first entry of its rule's array)
NEGATIVE, THRESHOLDS, CENTRAL, POSITIVE = 1.0, 2.0, 3.0, 4.0


def rule_of(mechanism: Any) -> np.ndarray | None:
    """(c_k, kappa_k, lambda_k) of every task, flattened, for :func:`probabilities`; None if not compiled."""
    if type(mechanism) is not TasksNegativeFeedback:
        return None
    return np.array([v for t in mechanism.tasks for v in (t.cost, t.kappa, t.lam)], dtype=np.float64)


@njit(cache=True)
def _gain(c: float, kappa: float, lam: float, n: float, theta: float) -> float:
    return -c + kappa + lam * math.exp(-(n + 1.0)) + theta


@njit(cache=True)
def _star(c: float, kappa: float, lam: float, theta: float) -> float:
    """NegativeFeedback.expected_foragers, operation for operation."""
    gap = c - kappa - theta
    ratio = gap / lam if lam > 0.0 else 0.0
    if gap <= 0.0 or ratio <= 0.0:
        return math.inf
    return -math.log(ratio) - 1.0


@njit(cache=True)
def _wanted(params: np.ndarray, gain: np.ndarray, n: np.ndarray, theta: np.ndarray, u: float,
            out: np.ndarray) -> float:
    """Each active task's robots wanted at level u beyond those on it (``out``); return their sum."""
    total = 0.0
    for k in range(n.size):
        out[k] = 0.0
        if gain[k] > 0.0:
            c, kappa, lam = params[3 * k], params[3 * k + 1], params[3 * k + 2]
            ratio = (u + (c - kappa - theta[k])) / lam
            out[k] = math.inf if ratio <= 0.0 else max(0.0, -math.log(ratio) - 1.0 - n[k])
            total += out[k]
    return total


@njit(cache=True)
def probabilities(params: np.ndarray, n: np.ndarray, theta: np.ndarray, n_present: float,
                  out: np.ndarray) -> None:
    """Fill ``out`` (K + 1,): idle, then each task, at the game's equilibrium (see the module docstring)."""
    _solve(params, n, theta, n_present, out, np.empty(n.size))


@njit(cache=True)
def equilibria(params: np.ndarray, theta: np.ndarray, n_present: np.ndarray, out: np.ndarray) -> None:
    """``TasksNegativeFeedback.equilibria``: the expected robots per task from nobody active, capped at N.

    ``theta`` (T, K), ``n_present`` (T,), ``out`` (T, K).
    """
    k_count = theta.shape[1]
    row, zero = np.empty(k_count + 1), np.zeros(k_count)
    for t in range(theta.shape[0]):
        counts = out[t]
        _solve(params, zero, theta[t], n_present[t], row, counts)
        for k in range(k_count):
            counts[k] = min(n_present[t], max(0.0, counts[k]))


@njit(cache=True)
def closed_counts(params: np.ndarray, n: np.ndarray, theta: np.ndarray, n_present: float,
                  counts: np.ndarray) -> bool:
    """The equilibrium's expected robots per task into ``counts``, as ``equilibrium.solve`` gives them, bit for bit.

    Where robots are scarce the level is found as ``equilibrium.solve`` finds
    it: bisection while the demand is infinite, then SciPy's Brent iteration
    (:func:`colony_abm.mechanisms.roots.brent`). False where that would raise
    (then ask ``equilibrium.solve``).
    """
    return _solve(params, n, theta, n_present, np.empty(n.size + 1), counts, True)


@njit(cache=True)
def _solve(params: np.ndarray, n: np.ndarray, theta: np.ndarray, n_present: float, out: np.ndarray,
           counts: np.ndarray, exact: bool = False) -> bool:
    """The equilibrium's row (``out``) and expected robots per task (``counts``), as ``equilibrium.solve``.

    Robots scarce: the row by bisection, or (``exact``) only the counts, by
    ``equilibrium.solve``'s own iteration; returns False where that fails.
    """
    k_count = n.size
    for k in range(k_count):
        counts[k] = n[k]
    gain = np.empty(k_count)
    idle = n_present
    taken = 0.0
    for k in range(k_count):
        taken += n[k]
    idle = n_present - taken
    active, best = 0, -math.inf
    for k in range(k_count):
        gain[k] = _gain(params[3 * k], params[3 * k + 1], params[3 * k + 2], n[k], theta[k])
        out[k + 1] = 0.0
        if gain[k] > 0.0:
            active += 1
        best = max(best, gain[k])
    out[0] = 0.0
    if active == 0:
        out[0] = 1.0
        return True
    if idle <= 0.0:  # best response, ties split equally
        tied = 0
        for k in range(k_count):
            tied += 1 if gain[k] == best else 0
        for k in range(k_count):
            out[k + 1] = 1.0 / tied if gain[k] == best else 0.0
        return True
    demand, dominant = 0.0, False
    for k in range(k_count):
        if gain[k] > 0.0:
            c, kappa, lam = params[3 * k], params[3 * k + 1], params[3 * k + 2]
            demand += _star(c, kappa, lam, theta[k]) - n[k]
            dominant = dominant or theta[k] >= c - kappa
    if not dominant and demand <= idle:  # idle robots to spare: the single-task rule per task
        shares = 0.0
        for k in range(k_count):
            if gain[k] > 0.0:
                star = _star(params[3 * k], params[3 * k + 1], params[3 * k + 2], theta[k])
                out[k + 1] = min(1.0, max(0.0, (star - n[k]) / idle))
                counts[k] = max(n[k], star)
            shares += out[k + 1]
        out[0] = max(0.0, 1.0 - shares)
        return True
    if active == 1:
        for k in range(k_count):
            out[k + 1] = 1.0 if gain[k] > 0.0 else 0.0
            counts[k] = n[k] + idle if gain[k] > 0.0 else n[k]
        return True
    if exact:
        return _scarce_counts(params, gain, n, theta, idle, best, counts)
    _scarce(params, gain, n, theta, idle, best, out)
    for k in range(k_count):
        if gain[k] > 0.0:
            counts[k] = n[k] + idle * out[k + 1]
    return True


@njit(cache=True)
def _scarce(params: np.ndarray, gain: np.ndarray, n: np.ndarray, theta: np.ndarray, idle: float,
            best: float, out: np.ndarray) -> None:
    """Every idle robot works: the level u where the demands add up to the idle robots, by bisection."""
    k_count = n.size
    want = np.empty(k_count)
    lo = 0.0
    for k in range(k_count):
        if gain[k] > 0.0:
            lo = max(lo, -(params[3 * k] - params[3 * k + 1] - theta[k]))
    a, b = lo, best
    total = _wanted(params, gain, n, theta, a, want)
    if not total - idle <= 0.0:
        for _ in range(2200):
            mid = 0.5 * (a + b)
            if mid in (a, b):
                break
            if _wanted(params, gain, n, theta, mid, want) - idle > 0.0:
                a = mid
            else:
                b = mid
        total = _wanted(params, gain, n, theta, b, want)
    if not math.isfinite(total):  # within rounding of a dominant task's level: it takes them all
        total = 0.0
        for k in range(k_count):
            want[k] = 1.0 if math.isinf(want[k]) else 0.0
            total += want[k]
    for k in range(k_count):
        out[k + 1] = want[k] / total


@njit(cache=True)
def _scarce_counts(params: np.ndarray, gain: np.ndarray, n: np.ndarray, theta: np.ndarray, idle: float,
                   best: float, counts: np.ndarray) -> bool:
    """equilibrium._scarce's counts, operation for operation (its _root: bisection, then Brent); False if it fails."""
    k_count = n.size
    active = 0
    for k in range(k_count):
        active += 1 if gain[k] > 0.0 else 0
    p = np.empty(1 + 3 * active)
    p[0] = idle
    at, low = 1, -math.inf
    for k in range(k_count):
        if gain[k] > 0.0:
            gap = params[3 * k] - params[3 * k + 1] - theta[k]
            p[at], p[at + 1], p[at + 2] = gap, params[3 * k + 2], n[k]
            low = -gap if at == 1 or -gap > low else low
            at += 3
    a, b = (low if low > 0.0 else 0.0), best
    level, found = b, False
    for _ in range(2200):  # equilibrium._root: bisection while the demand at a is infinite, then Brent
        ea = roots.excess(a, p)
        if math.isfinite(ea):
            if ea <= 0.0:
                level = a
            elif roots.excess(b, p) < 0.0:
                level = roots.brent(roots.EXCESS, p, a, b, 1e-15, 1e-15)
                if math.isnan(level):
                    return False
            else:
                level = b
            found = True
            break
        mid = 0.5 * (a + b)
        if mid in (a, b):
            break
        if roots.excess(mid, p) > 0.0:
            a = mid
        else:
            b = mid
    if not found:
        level = b
    want = np.empty(active)
    total = 0.0
    for m in range(active):
        ratio = (level + p[1 + 3 * m]) / p[2 + 3 * m]
        if ratio <= 0.0:
            want[m] = math.inf
        else:
            w = -math.log(ratio) - 1.0 - p[3 + 3 * m]
            want[m] = w if w > 0.0 else 0.0
        total += want[m]
    if not math.isfinite(total):
        total = 0.0
        for m in range(active):
            want[m] = 1.0 if math.isinf(want[m]) else 0.0
            total += want[m]
    m = 0
    for k in range(k_count):
        if gain[k] > 0.0:
            counts[k] = n[k] + idle * (want[m] / total)
            m += 1
    return True
