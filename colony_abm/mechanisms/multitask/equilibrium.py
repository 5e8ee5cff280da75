"""The mixed equilibrium of the multi-task negative-feedback game: which tasks, and with what probability.

K tasks; task k's marginal utility over idling, with m robots on it, is the
paper's utility with task k's own parameters and signal:

    pi_k(m, theta_k) = -c_k + kappa_k + lambda_k exp(-(m + 1)) + theta_k

n_k robots are on task k; the M = N - sum_k n_k idle robots each stay idle
with probability p_0 and start task k with p_k. As in the paper's
derivation, a robot judges an action by its marginal utility at the expected
count m_k = n_k + M p_k (idling is worth 0). A symmetric mixed equilibrium is
a p under which every action played has the same, highest, value u:

    pi_k(m_k, theta_k) = u   for every task k with p_k > 0,
    pi_k(n_k, theta_k) <= u  for every task k with p_k = 0,
    u = 0 if p_0 > 0, else u >= 0 and sum_k p_k = 1.

Each pi_k falls strictly in m_k (lambda_k > 0), so the equilibrium is unique:
it is water-filling at the level u. With m_k(u) = -ln((u + g_k) / lambda_k) - 1,
g_k = c_k - kappa_k - theta_k, the robots wanted on task k at level u:

1. **Enough idle robots** (closed form). If sum over the tasks with
   pi_k(n_k) > 0 of (n*_k - n_k) <= M, where n*_k = m_k(0) is task k's own
   single-task equilibrium count, then u = 0 and each task decouples:
   p_k = (n*_k - n_k) / M, exactly the single-task rule with the M idle robots
   of the whole colony; p_0 takes the rest.
2. **Too few** (numerical, Brent's method). Otherwise every idle robot works
   (p_0 = 0) and u > 0 solves sum_k max(0, m_k(u) - n_k) = M: a sum of
   logarithms of distinct affine terms, a polynomial equation of degree |support|
   in u with no closed form in general; the sum falls strictly and continuously
   in u, so it is bracketed between u_lo = max(0, max_k -g_k), where the demand is
   above M or infinite, and u_hi = max_k pi_k(n_k), where it is 0. With one task in
   the support the answer is closed: p_k = 1.

A task with pi_k(n_k, theta_k) <= 0 is out of the support; a task whose
urgency makes it dominant (theta_k >= c_k - kappa_k: n*_k infinite) puts the
game in case 2. With no idle robot left to decide (M <= 0) a robot plays its
best response: the task of largest pi_k(n_k) if positive (ties split equally).

For K = 1 every value is the single-task mechanism's, bit for bit: the
utilities and n* are computed by :class:`NegativeFeedback` itself, p by the
same expression in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from colony_abm.mechanisms.negative_feedback import NegativeFeedback

CLOSED, NUMERICAL = "closed form", "numerical (Brent)"
Numbers = Sequence[float] | np.ndarray  # one number per task


@dataclass(frozen=True)
class TaskEquilibrium:
    """The equilibrium of one decision.

    ``probabilities`` (K + 1,): idle first, then each task. ``counts`` (K,):
    the expected robots on each task after the decision, n_k + M p_k.
    ``support``: the tasks played (p_k > 0); ``level``: the common marginal
    utility u of the actions played (0 when idling is played); ``method``:
    how it was found.
    """

    probabilities: np.ndarray
    counts: np.ndarray
    support: tuple[int, ...]
    level: float
    method: str

    @property
    def idle_played(self) -> bool:
        """Whether idling is in the support (p_0 > 0)."""
        return bool(self.probabilities[0] > 0.0)


def solve(games: Sequence[NegativeFeedback], n: Numbers, theta: Numbers,
          n_present: float, cost: Numbers | None = None) -> TaskEquilibrium:
    """The equilibrium for tasks ``games`` (one single-task game per task) at counts ``n`` and urgencies ``theta``.

    ``cost`` is the deciding robot's own cost of each task (default: each game's).
    """
    nk = [float(v) for v in n]
    tk = [float(v) for v in theta]
    ck = [g.cost for g in games] if cost is None else [float(v) for v in cost]
    idle = n_present - sum(nk)  # M, the robots deciding (the one asking included)
    gain = [g.marginal_utility(x, t, c) for g, x, t, c in zip(games, nk, tk, ck, strict=True)]
    active = [k for k, v in enumerate(gain) if v > 0.0]
    if not active:
        return _result({}, nk, {}, 0.0, CLOSED)
    if idle <= 0:
        return _best_response(gain, nk)
    star = {k: games[k].expected_foragers(tk[k], ck[k]) for k in active}
    dominant = any(tk[k] >= ck[k] - games[k].kappa for k in active)
    if not dominant and sum(star[k] - nk[k] for k in active) <= idle:  # case 1 (an inf sum fails the test)
        share = {k: min(1.0, max(0.0, (star[k] - nk[k]) / idle)) for k in active}
        return _result(share, nk, {k: max(nk[k], star[k]) for k in active}, 0.0, CLOSED, idle_share=True)
    if len(active) == 1:
        k = active[0]
        return _result({k: 1.0}, nk, {k: nk[k] + idle}, gain[k], CLOSED)
    return _scarce(games, active, gain, nk, tk, ck, idle)


def _scarce(games: Sequence[NegativeFeedback], active: list[int], gain: list[float], nk: list[float],
            tk: list[float], ck: list[float], idle: float) -> TaskEquilibrium:
    """Case 2: every idle robot works; the level u at which the tasks' demands add up to M."""
    gap = {k: ck[k] - games[k].kappa - tk[k] for k in active}

    def wanted(u: float) -> dict[int, float]:
        out = {}
        for k in active:
            ratio = (u + gap[k]) / games[k].lam
            out[k] = math.inf if ratio <= 0.0 else max(0.0, -math.log(ratio) - 1.0 - nk[k])
        return out

    def excess(u: float) -> float:
        return sum(wanted(u).values()) - idle

    level = _root(excess, max(0.0, max(-g for g in gap.values())), max(gain[k] for k in active))
    want = wanted(level)
    total = sum(want.values())
    if not math.isfinite(total):  # the level sits within rounding of a dominant task's: it takes them all
        want = {k: 1.0 if math.isinf(w) else 0.0 for k, w in want.items()}
        total = sum(want.values())
    share = {k: w / total for k, w in want.items()}
    return _result(share, nk, {k: nk[k] + idle * share[k] for k in active}, level, NUMERICAL)


def _root(excess: Callable[[float], float], lo: float, hi: float) -> float:
    """The u in [lo, hi] where the falling ``excess`` crosses 0 (it may be +inf near ``lo``).

    Bisection while the lower end is infinite, then Brent's method.
    """
    from scipy.optimize import brentq  # at first use: a run that never solves here never loads scipy.optimize

    a, b = lo, hi  # excess(a) > 0 (perhaps inf), excess(b) <= 0
    for _ in range(2200):
        ea = excess(a)
        if math.isfinite(ea):
            if ea <= 0.0:
                return a
            return float(brentq(excess, a, b, xtol=1e-15, rtol=1e-15)) if excess(b) < 0.0 else b
        mid = 0.5 * (a + b)
        if mid in (a, b):
            break
        a, b = (mid, b) if excess(mid) > 0.0 else (a, mid)
    return b


def _best_response(gain: list[float], nk: list[float]) -> TaskEquilibrium:
    """No idle robot but the one asking: the best task, ties split equally."""
    best = max(gain)
    tied = [k for k, v in enumerate(gain) if v == best]
    return _result({k: 1.0 / len(tied) for k in tied}, nk, {}, best, CLOSED)


def _result(share: dict[int, float], nk: list[float], counts: dict[int, float], level: float,
            method: str, idle_share: bool = False) -> TaskEquilibrium:
    """Assemble the result; idling takes what the tasks leave when it is played (case 1), else nothing."""
    p = np.zeros(len(nk) + 1)
    for k, v in share.items():
        p[k + 1] = v
    p[0] = max(0.0, 1.0 - float(p[1:].sum())) if idle_share or not share else 0.0
    m = np.array([counts.get(k, x) for k, x in enumerate(nk)], dtype=np.float64)
    support = tuple(k for k in range(len(nk)) if p[k + 1] > 0.0)
    return TaskEquilibrium(p, m, support, level, method)
