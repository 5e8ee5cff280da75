"""The two-task positive-feedback row compiled, so that a kernel can take many steps without asking Python.

:func:`row` is :meth:`TasksPositiveFeedback.probabilities` for K = 2 in
compiled code: the same utilities, the same pieces of the integral (cut at
the bell's middle and where the tasks' utilities meet), each integrated by
adaptive Gauss-Kronrod (21 points, the interval of largest error bisected)
to the same tolerances SciPy's ``quad`` is given (1e-13 absolute, 1e-11
relative). ``quad`` (QUADPACK's QAGS) adds an extrapolation this does not,
so the two agree to about 1e-13, not bit for bit (tested within 1e-11). A
simulation uses this one function for every decision of the mechanism, in
the kernel and in Python alike, and for its n* columns
(:func:`equilibria`), so that a run is the same however its steps are taken.
:func:`rule_of` gives the parameters of a two-task ``TasksPositiveFeedback``,
else None.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from colony_abm.mechanisms.multitask.positive_feedback import LIMIT, TasksPositiveFeedback

# the 21-point Kronrod nodes (x >= 0, the last the centre), their weights, and the 10-point Gauss weights
_X = np.array([0.995657163025808080735527280689003, 0.973906528517171720077964012084452,
               0.930157491355708226001207180059508, 0.865063366688984510732096688423493,
               0.780817726586416897063717578345042, 0.679409568299024406234327365114874,
               0.562757134668604683339000099272694, 0.433395394129247190799265943165784,
               0.294392862701460198131126603103866, 0.148874338981631210884826001129720, 0.0])
_K = np.array([0.011694638867371874278064396062192, 0.032558162307964727478818972459390,
               0.054755896574351996031381300244580, 0.075039674810919952767043140916190,
               0.093125454583697605535065465083366, 0.109387158802297641899210590325805,
               0.123491976262065851077958109831074, 0.134709217311473325928054001771707,
               0.142775938577060080797094273138717, 0.147739104901338491374841515972068,
               0.149445554002916905664936468389821])
_G = np.array([0.066671344308688137593568809893332, 0.149451349150580593145776339657697,
               0.219086362515982043995534934228163, 0.269266719309996355091226921569469,
               0.295524224714752870173892994651338])
EPSABS, EPSREL, PIECES = 1e-13, 1e-11, 200  # quad's epsabs, epsrel and limit, as the mechanism asks


def rule_of(mechanism: Any) -> np.ndarray | None:
    """(c_k, kappa_k, gamma_k, sigma_k) of both tasks, flattened; None unless exactly two-task positive feedback."""
    if type(mechanism) is not TasksPositiveFeedback or mechanism.task_count != 2:
        return None
    return np.array([v for t in mechanism.tasks for v in (t.cost, t.kappa, t.gamma, t.sigma)], dtype=np.float64)


@njit(cache=True)
def _integrand(z: float, a_k: float, sigma_k: float, a_j: float, sigma_j: float) -> float:
    """phi(z) P(U_j < a_k + sigma_k z): the density of task k winning at its noise z."""
    u = a_k + sigma_k * z
    if sigma_j <= 0.0:
        return math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi) * (1.0 if a_j < u else 0.0)
    other = 0.5 * math.erfc(-((u - a_j) / sigma_j) / math.sqrt(2.0))
    return math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi) * other


@njit(cache=True)
def _kronrod(lo: float, hi: float, a_k: float, sigma_k: float, a_j: float, sigma_j: float) -> tuple[float, float]:
    """(integral, error estimate) of :func:`_integrand` on [lo, hi] by the 21-point Kronrod rule."""
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    f0 = _integrand(centre, a_k, sigma_k, a_j, sigma_j)
    kronrod, gauss = _K[10] * f0, 0.0
    for m in range(10):
        both = (_integrand(centre - half * _X[m], a_k, sigma_k, a_j, sigma_j)
                + _integrand(centre + half * _X[m], a_k, sigma_k, a_j, sigma_j))
        kronrod += _K[m] * both
        if m % 2 == 1:
            gauss += _G[m // 2] * both
    return kronrod * half, abs((kronrod - gauss) * half)


@njit(cache=True)
def _adaptive(lo: float, hi: float, a_k: float, sigma_k: float, a_j: float, sigma_j: float) -> float:
    """The integral on [lo, hi]: bisect the piece of largest error until the errors meet the tolerance."""
    los, his, values, errors = np.empty(PIECES), np.empty(PIECES), np.empty(PIECES), np.empty(PIECES)
    los[0], his[0] = lo, hi
    values[0], errors[0] = _kronrod(lo, hi, a_k, sigma_k, a_j, sigma_j)
    count = 1
    while count < PIECES:
        total, error, worst = 0.0, 0.0, 0
        for m in range(count):
            total += values[m]
            error += errors[m]
            if errors[m] > errors[worst]:
                worst = m
        if error <= max(EPSABS, EPSREL * abs(total)):
            return total
        mid = 0.5 * (los[worst] + his[worst])
        if not los[worst] < mid < his[worst]:
            return total
        los[count], his[count] = mid, his[worst]
        his[worst] = mid
        values[worst], errors[worst] = _kronrod(los[worst], mid, a_k, sigma_k, a_j, sigma_j)
        values[count], errors[count] = _kronrod(mid, his[count], a_k, sigma_k, a_j, sigma_j)
        count += 1
    total = 0.0
    for m in range(count):
        total += values[m]
    return total


@njit(cache=True)
def _noisy(a_k: float, sigma_k: float, a_j: float, sigma_j: float) -> float:
    """P(task k chosen) with noise on k: positive_feedback._noisy's pieces, each integrated adaptively."""
    start, end = max(-a_k / sigma_k, -LIMIT), LIMIT
    if start >= end:
        return 0.0
    turns = np.array([-8.0, 0.0, 8.0, (a_j - a_k) / sigma_k])
    turns.sort()
    total, edge = 0.0, start
    for m in range(turns.size):
        point = turns[m]
        if start < point < end and (m == 0 or point != turns[m - 1]) and point - edge > 1e-9:
            total += _adaptive(edge, point, a_k, sigma_k, a_j, sigma_j)
            edge = point
    total += _adaptive(edge, end, a_k, sigma_k, a_j, sigma_j)
    return min(1.0, max(0.0, total))


@njit(cache=True)
def _point(a_k: float, a_j: float, sigma_j: float) -> float:
    """P(task k chosen) with no noise on k: positive_feedback._point for two tasks."""
    if a_k <= 0.0:
        return 0.0
    if sigma_j <= 0.0:
        if a_j > a_k:
            return 0.0
        return 1.0 / (2 if a_j == a_k else 1)
    return 0.5 * math.erfc(-((a_k - a_j) / sigma_j) / math.sqrt(2.0))


@njit(cache=True)
def row(params: np.ndarray, n: np.ndarray, theta: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` (3,): idle, then each task's chance of being the robot's best response."""
    a, sigma = np.empty(2), np.empty(2)
    for k in range(2):
        c, kappa, gamma = params[4 * k], params[4 * k + 1], params[4 * k + 2]
        a[k] = -c + kappa + theta[k] + gamma * n[k]
        sigma[k] = params[4 * k + 3]
    for k in range(2):
        j = 1 - k
        out[k + 1] = _point(a[k], a[j], sigma[j]) if sigma[k] <= 0.0 else _noisy(a[k], sigma[k], a[j], sigma[j])
    out[0] = max(0.0, 1.0 - (out[1] + out[2]))


@njit(cache=True)
def equilibria(params: np.ndarray, theta: np.ndarray, n_present: np.ndarray, out: np.ndarray) -> None:
    """TasksPositiveFeedback.equilibrium row by row: m = N P(m - 1), iterated from N / 2 on each task."""
    probabilities, shifted = np.empty(3), np.empty(2)
    for t in range(theta.shape[0]):
        big = n_present[t]
        m0, m1 = big / 2.0, big / 2.0
        for _ in range(200):
            shifted[0], shifted[1] = max(m0 - 1.0, 0.0), max(m1 - 1.0, 0.0)
            row(params, shifted, theta[t], probabilities)
            n0, n1 = big * probabilities[1], big * probabilities[2]
            if max(abs(n0 - m0), abs(n1 - m1)) < 1e-9:
                break
            m0, m1 = n0, n1
        out[t, 0], out[t, 1] = m0, m1
