"""Maximum-likelihood estimates, and profile-likelihood intervals for each identifiable parameter.

The estimate maximises log L (:mod:`colony_abm.fit.likelihood`) by Nelder-Mead from several
starting points (the likelihood has edges where some decision becomes impossible, so no
gradient is trusted), on the logarithm of the positive parameters, each within +-:data:`LIMIT`. The 95 % interval of a
parameter is the set of its values whose profile log-likelihood (the others maximised) lies
within chi2_1(0.95) / 2 = 1.92 of the maximum; each end is found by stepping out from the
estimate until the profile falls below that level, then bisecting. An end that is not reached
within :data:`REACH` is infinite (the record does not bound the parameter there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize
from scipy.stats import chi2

from colony_abm.fit.likelihood import Compressed, Rule, compressed, loglik, rule
from colony_abm.fit.observations import Observations

LEVEL = 0.95
DROP = float(chi2.ppf(LEVEL, 1)) / 2.0
REACH = 12  # steps out from the estimate, each twice the last
LIMIT = 12.0  # the search stays where every free coordinate (a value, or a positive one's log) is within +-LIMIT
_OPTIONS = {"xatol": 1e-5, "fatol": 1e-6, "maxiter": 4000, "maxfev": 8000}


@dataclass(frozen=True)
class Fit:
    """A rule fitted to a record: estimates, log L at them, and 95 % profile intervals (NaN when not asked)."""

    rule: Rule
    values: np.ndarray
    loglik: float
    low: np.ndarray
    high: np.ndarray
    decisions: int

    @property
    def k(self) -> int:
        """The number of parameters fitted."""
        return len(self.rule.parameters)

    @property
    def aic(self) -> float:
        """2 k - 2 log L."""
        return 2.0 * self.k - 2.0 * self.loglik

    @property
    def bic(self) -> float:
        """k log(decisions) - 2 log L (decisions: the robot decisions of the record)."""
        return self.k * math.log(max(self.decisions, 1)) - 2.0 * self.loglik


def data_for(r: Rule, obs: Observations) -> Compressed | Observations:
    """What the rule's likelihood reads: the per-robot rows for thresholds, else the merged counts."""
    return obs if r.name == "response_threshold" and obs.per_robot else compressed(obs)


def fit(name: str, obs: Observations, intervals: bool = True) -> Fit:
    """Fit mechanism ``name`` to ``obs``: the estimate and, if ``intervals``, each parameter's profile interval."""
    r = rule(name, obs)
    values, best = maximise(r, data_for(r, obs), [r.to_free(s) for s in r.starts(obs)])
    k = len(r.parameters)
    found = Fit(r, values, best, np.full(k, math.nan), np.full(k, math.nan), int(obs.deciders.sum()))
    return with_intervals(found, obs) if intervals else found


def with_intervals(found: Fit, obs: Observations) -> Fit:
    """``found`` (fitted to ``obs``) with each parameter's 95 % profile interval (NaN if log L is -inf)."""
    r, data, k = found.rule, data_for(found.rule, obs), found.k
    low, high = np.full(k, math.nan), np.full(k, math.nan)
    if math.isfinite(found.loglik):
        for j in range(k):
            low[j], high[j] = profile_interval(r, data, found.values, found.loglik, j)
    return Fit(r, found.values, found.loglik, low, high, found.decisions)


def maximise(r: Rule, data: Compressed | Observations, starts: list[np.ndarray],
             fixed: tuple[int, float] | None = None) -> tuple[np.ndarray, float]:
    """The best (parameters, log L) from ``starts`` (free coordinates); ``fixed`` = (index, value) holds one."""

    def full(free: np.ndarray) -> np.ndarray:
        if fixed is None:
            return r.from_free(free)
        j, v = fixed
        out = r.from_free(np.insert(free, j, 0.0))
        out[j] = v
        return out

    def cost(free: np.ndarray) -> float:
        if np.any(np.abs(free) > LIMIT):  # a flat direction (a constant p) is not followed to infinity
            return 1e300
        value = loglik(r, full(free), data)
        return -value if math.isfinite(value) else 1e300

    best_free, best = None, -math.inf
    for start in starts:
        x0 = start if fixed is None else np.delete(start, fixed[0])
        if x0.size == 0:
            value = loglik(r, full(x0), data)
            if value > best:
                best_free, best = x0, value
            continue
        found = minimize(cost, x0, method="Nelder-Mead", options=_OPTIONS)
        value = -float(found.fun) if found.fun < 1e299 else -math.inf
        if value > best:
            best_free, best = found.x, value
    if best_free is None:
        return np.full(len(r.parameters), math.nan), -math.inf
    if fixed is None and best_free.size and math.isfinite(best):  # polish from the best point
        found = minimize(cost, best_free, method="Nelder-Mead", options=_OPTIONS)
        if -found.fun > best:
            best_free, best = found.x, -float(found.fun)
    return full(best_free), best


def profile(r: Rule, data: Compressed | Observations, values: np.ndarray, j: int, v: float) -> float:
    """The profile log-likelihood of parameter j at ``v``: log L maximised over the others."""
    if len(r.parameters) == 1:
        return loglik(r, np.array([v]), data)
    return maximise(r, data, [r.to_free(values)], fixed=(j, v))[1]


def profile_interval(r: Rule, data: Compressed | Observations, values: np.ndarray, best: float,
                     j: int) -> tuple[float, float]:
    """The 95 % profile interval of parameter j (an end not reached is +-inf, or 0 for a positive parameter)."""
    level = best - DROP
    centre = float(values[j])

    def gap(v: float) -> float:
        value = profile(r, data, values, j, v)
        return (value if math.isfinite(value) else -1e12) - level

    ends = []
    for direction in (-1.0, 1.0):
        step = 0.02 * max(abs(centre), 0.05)
        inner, end = centre, math.nan
        for k in range(REACH):
            outer = centre + direction * step
            if r.positive[j] and outer <= 0.0:
                outer = centre * 2.0 ** -(k + 1)  # a positive parameter: halve towards 0 instead
            if gap(outer) < 0.0:
                end = brentq(gap, min(inner, outer), max(inner, outer), xtol=1e-4 * max(abs(centre), 1e-2))
                break
            inner, step = outer, step * 2.0
        if math.isnan(end):
            end = (0.0 if r.positive[j] else -math.inf) if direction < 0 else math.inf
        ends.append(float(end))
    return ends[0], ends[1]
