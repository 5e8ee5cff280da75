"""The exact log-likelihood of a record's decisions under each single-task mechanism.

Each deciding robot starts foraging with its mechanism's probability p(theta, n, N), given what
it knew (:mod:`colony_abm.fit.observations`), independently of the others given the step: so

    log L = sum over decisions of  d log p + (m - d) log(1 - p)

for a row of m deciders of whom d started: the likelihood of *who* started. (The binomial
likelihood of the counts alone adds sum log C(m, d), the same for every mechanism.) A draft
where p = 0, or a robot that stays where p = 1, makes log L = -inf: that record is impossible
under those parameters.

The parameters are those the record can identify (each rule's ``identifiable``). Observation
noise (a record whose robots saw theta + e, n + e', e and e' normal) is integrated out of p,
robot by robot, on equally weighted normal quantiles (:data:`QUADRATURE`: within 1/101 of the
exact mean even where p is a step in theta). Response thresholds
are fixed per robot, so their likelihood is not a product over decisions: see
:func:`thresholds_loglik`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from colony_abm.fit.observations import FitInputError, Observations

QUADRATURE = (101, 21)  # nodes for the noise on theta, on n
COMBINED = "cost - kappa"


@dataclass(frozen=True)
class Rule:
    """A mechanism's probability as a function of its identifiable parameters.

    ``positive`` marks parameters that are > 0 (searched on their logarithm); ``starts`` gives
    starting points for the search from a record; ``scenario`` turns estimates into the
    mechanism's own parameters (``mechanism.params``) for a simulation, the unidentified part
    set to the mechanism's default.
    """

    name: str
    feedback: str
    parameters: tuple[str, ...]
    positive: tuple[bool, ...]
    identifiable: str
    probability: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None
    starts: Callable[[Observations], list[np.ndarray]]
    scenario: Callable[[np.ndarray], dict[str, float]]

    def to_free(self, values: np.ndarray) -> np.ndarray:
        """Parameters to the unconstrained search space (log of the positive ones)."""
        return np.array([math.log(v) if pos else v for v, pos in zip(values, self.positive, strict=True)])

    def from_free(self, free: np.ndarray) -> np.ndarray:
        """The search space back to parameters."""
        return np.array([math.exp(min(u, 700.0)) if pos else u for u, pos in zip(free, self.positive, strict=True)])


# ---------------------------------------------------------------- the rules, vectorised


def negative_p(values: np.ndarray, theta: np.ndarray, n: np.ndarray, present: np.ndarray) -> np.ndarray:
    """The paper's rule with a = c_a - kappa: 0 where pi <= 0, 1 where theta >= a, else (n* - n)/(N - n)."""
    lam, a = values
    gap = a - theta
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        pi = lam * np.exp(-(n + 1.0)) - gap
        n_star = np.where(gap > 0.0, -np.log(np.where(gap > 0.0, gap, 1.0) / lam) - 1.0, np.inf)
        idle = present - n
        mixed = np.clip((n_star - n) / np.where(idle > 0, idle, 1.0), 0.0, 1.0)
    return np.where(pi <= 0.0, 0.0, np.where((theta >= a) | (idle <= 0), 1.0, mixed))


def threshold_strategy_p(values: np.ndarray, theta: np.ndarray, n: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Positive feedback, the global game's threshold: Phi((theta - x*)/sigma), x* = a - gamma (N - 1)/2."""
    a, gamma, sigma = values
    return ndtr((theta - (a - gamma * (present - 1.0) / 2.0)) / sigma)


def threshold_only_p(values: np.ndarray, theta: np.ndarray, n: np.ndarray, present: np.ndarray) -> np.ndarray:
    """The threshold strategy when N never changes: only x* and sigma are identifiable."""
    x_star, sigma = values
    return ndtr((theta - x_star) / sigma)


def best_response_p(values: np.ndarray, theta: np.ndarray, n: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Positive feedback, best response to the broadcast n: Phi((theta + gamma n - a)/sigma)."""
    a, gamma, sigma = values
    return ndtr((theta + gamma * n - a) / sigma)


def no_feedback_p(values: np.ndarray, theta: np.ndarray, n: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Remark 3: 1 where theta > a, else 0."""
    return (theta > values[0]).astype(np.float64)


def population_p(values: np.ndarray, theta: np.ndarray, n: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Thresholds uniform on [L, L + w]: the fraction that responds at the signal 1 - theta."""
    low, width = values
    return np.clip((low + width - (1.0 - theta)) / width, 0.0, 1.0)


def _spread(obs: Observations) -> tuple[float, float]:
    return float(np.quantile(obs.theta, 0.1)), float(np.quantile(obs.theta, 0.9))


def _negative_starts(obs: Observations) -> list[np.ndarray]:
    """Points where no decision is impossible, when there are: lambda between its limits for each a.

    A robot that stays needs theta < a (p = 1 above); for theta < a a draft needs n* > n, i.e.
    lambda > (a - theta) e^(n + 1), and a robot that stays needs n* - n < N - n, i.e.
    lambda < (a - theta) e^(N + 1).
    """
    started, stayed = obs.drafts > 0, obs.drafts < obs.deciders
    lowest = float(np.max(obs.theta[stayed], initial=float(obs.theta.min())))
    feasible, other = [], []
    for a in lowest + np.array([1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 0.01, 0.05, 0.2, 1.0]):
        gap = a - obs.theta
        below = started & (gap > 0)
        floor = float(np.max(gap[below] * np.exp(obs.n[below] + 1.0), initial=1e-3))
        ceiling = float(np.min(gap[stayed] * np.exp(obs.n_present[stayed] + 1.0), initial=1e6))
        if floor < ceiling:
            feasible.append(np.array([math.sqrt(floor * ceiling), float(a)]))
        else:
            other.append(np.array([floor * 1.01, float(a)]))
    return feasible[:5] if feasible else other[:5]


def _positive_starts(obs: Observations) -> list[np.ndarray]:
    lo, hi = _spread(obs)
    return [np.array([a, 0.03, s]) for a in (lo, hi, hi + 0.3) for s in (0.05, 0.2)]


def _threshold_only_starts(obs: Observations) -> list[np.ndarray]:
    lo, hi = _spread(obs)
    return [np.array([x, s]) for x in (lo, (lo + hi) / 2, hi, hi + 0.3) for s in (0.02, 0.2)]


def _no_feedback_starts(obs: Observations) -> list[np.ndarray]:
    return [np.array([float(q)]) for q in np.quantile(obs.theta, [0.05, 0.5, 0.95])] + [
        np.array([float(obs.theta.max()) + 0.01])]


def _population_starts(obs: Observations) -> list[np.ndarray]:
    """Per robot: ranges [L, H] that meet every robot's interval (A_i, B_i]; else quantiles of the signal."""
    s = 1.0 - obs.theta
    out = [np.array([float(np.quantile(s, q)), w]) for q in (0.05, 0.3) for w in (0.1, 0.5)]
    if not obs.per_robot:
        return out
    a, b = _threshold_bounds(obs)
    low = float(np.min(b[np.isfinite(b)], initial=float(s.min())))
    high = float(np.max(a[np.isfinite(a)], initial=float(s.max())))
    return [np.array([low - d, max(high - low, 0.0) + 2 * d]) for d in (1e-3, 0.02, 0.1)] + out


def _negative_scenario(v: np.ndarray) -> dict[str, float]:
    return {"lambda": float(v[0]), "kappa": 0.25, "cost": float(v[1]) + 0.25}


def _positive_scenario(v: np.ndarray) -> dict[str, float]:
    return {"kappa": 0.25, "cost": float(v[0]) + 0.25, "gamma": float(v[1]), "sigma": float(v[2])}


def rule(name: str, obs: Observations | None = None) -> Rule:
    """The likelihood rule of mechanism ``name``, as the record ``obs`` identifies it."""
    if name == "negative_feedback":
        return Rule(name, "negative", ("lambda", COMBINED), (True, False),
                    "lambda and c_a - kappa; c_a and kappa apart are not (only their difference enters p)",
                    negative_p, _negative_starts, _negative_scenario)
    if name in ("positive_feedback", "positive_feedback_best_response"):
        best = name == "positive_feedback_best_response"
        if not best and obs is not None and np.unique(obs.n_present).size == 1:
            n = int(obs.n_present[0])
            return Rule(name, "positive", (f"x* = {COMBINED} - gamma ({n} - 1)/2", "sigma"), (False, True),
                        "with N constant only x* = c_a - kappa - gamma (N - 1)/2 and sigma; c_a - kappa and "
                        "gamma apart need N to change (a recruitment)", threshold_only_p, _threshold_only_starts,
                        lambda v: {"kappa": 0.25, "cost": float(v[0]) + 0.25, "gamma": 0.0, "sigma": float(v[1])})
        return Rule(name, "positive", (COMBINED, "gamma", "sigma"), (False, True, True),
                    "c_a - kappa, gamma (> 0) and sigma" + ("" if best else
                                                            ", gamma through the change of N (a recruitment)"),
                    best_response_p if best else threshold_strategy_p, _positive_starts, _positive_scenario)
    if name == "no_feedback":
        return Rule(name, "none", (COMBINED,), (False,), "c_a - kappa only", no_feedback_p, _no_feedback_starts,
                    lambda v: {"kappa": 0.5, "cost": float(v[0]) + 0.5})
    if name == "response_threshold":
        return Rule(name, "thresholds", ("low + shift", "high - low"), (False, True),
                    "the thresholds' range [low + shift, high + shift]; shift apart from low and high is not",
                    population_p, _population_starts,
                    lambda v: {"low": float(v[0]), "high": float(v[0] + v[1]), "shift": 0.0})
    raise FitInputError(f"fit: mechanism {name!r} has no likelihood (fit knows: {', '.join(NAMES)})")


NAMES = ("negative_feedback", "positive_feedback", "positive_feedback_best_response", "no_feedback",
         "response_threshold")


# ---------------------------------------------------------------- the log-likelihood


@dataclass(frozen=True)
class Compressed:
    """A record's decisions merged where they share (theta, n, N): the counts are all a uniform rule needs."""

    theta: np.ndarray
    n: np.ndarray
    present: np.ndarray
    deciders: np.ndarray
    drafts: np.ndarray
    noise: tuple[float, float]


def compressed(obs: Observations) -> Compressed:
    """``obs`` with rows of the same (theta, n, N) summed (the likelihood is unchanged)."""
    keys = np.stack([obs.theta, obs.n, obs.n_present.astype(np.float64)])
    unique, inverse = np.unique(keys, axis=1, return_inverse=True)
    inverse = inverse.ravel()
    m = np.bincount(inverse, weights=obs.deciders, minlength=unique.shape[1])
    d = np.bincount(inverse, weights=obs.drafts, minlength=unique.shape[1])
    return Compressed(unique[0], unique[1], unique[2], m, d, obs.noise)


def probabilities(r: Rule, values: np.ndarray, data: Compressed | Observations) -> np.ndarray:
    """p per row, the observation noise integrated out when the record has some."""
    assert r.probability is not None
    theta = data.theta
    n = data.n
    present = data.present if isinstance(data, Compressed) else data.n_present.astype(np.float64)
    s_theta, s_n = data.noise
    if s_theta <= 0 and s_n <= 0:
        return r.probability(values, theta, n, present)
    zt, wt = _nodes(QUADRATURE[0]) if s_theta > 0 else (np.zeros(1), np.ones(1))
    zn, wn = _nodes(QUADRATURE[1]) if s_n > 0 else (np.zeros(1), np.ones(1))
    out = np.zeros(theta.size)
    for a, wa in zip(zt, wt, strict=True):
        for b, wb in zip(zn, wn, strict=True):
            out += wa * wb * r.probability(values, theta + s_theta * a, np.maximum(n + s_n * b, 0.0), present)
    return np.clip(out, 0.0, 1.0)


def _nodes(k: int) -> tuple[np.ndarray, np.ndarray]:
    """k standard normal quantiles at (j - 1/2)/k, weight 1/k each: within 1/k of E[f] for a step f."""
    return ndtri((np.arange(k) + 0.5) / k), np.full(k, 1.0 / k)


def contributions(p: np.ndarray, deciders: np.ndarray, drafts: np.ndarray) -> np.ndarray:
    """Each row's d log p + (m - d) log(1 - p), with 0 log 0 = 0 (-inf for an impossible row)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        started = np.where(drafts > 0, drafts * np.log(p), 0.0)
        stayed = np.where(deciders - drafts > 0, (deciders - drafts) * np.log1p(-p), 0.0)
    return started + stayed


def loglik(r: Rule, values: np.ndarray, data: Compressed | Observations) -> float:
    """log L of the record under rule ``r`` at ``values`` (see the module docstring)."""
    if r.name == "response_threshold" and isinstance(data, Observations) and data.per_robot:
        return thresholds_loglik(values, data)
    p = probabilities(r, values, data)
    deciders = data.deciders.astype(np.float64)
    total = float(contributions(p, deciders, data.drafts.astype(np.float64)).sum())
    return total if not math.isnan(total) else -math.inf


def thresholds_loglik(values: np.ndarray, obs: Observations) -> float:
    """Fixed thresholds T_i, uniform on [L, L + w]: log of prod_i P(T_i in the interval its decisions allow).

    Robot i starts when the signal s = 1 - theta is below T_i, so each draft at s says T_i > s
    and each decision to stay says T_i <= s: T_i lies in (A_i, B_i], A_i the largest s it started
    at, B_i the smallest it stayed at. Its factor is |(A_i, B_i] and [L, L + w]| / w; an empty
    interval (a robot that stayed at a lower signal than one it started at) gives -inf.
    """
    low, width = float(values[0]), float(values[1])
    a, b = _threshold_bounds(obs)
    length = np.minimum(b, low + width) - np.maximum(a, low)
    if (length <= 0.0).any():
        return -math.inf
    return float(np.sum(np.log(length / width)))


def _threshold_bounds(obs: Observations) -> tuple[np.ndarray, np.ndarray]:
    """(A_i, B_i) per robot that decided: the bounds its decisions put on its threshold."""
    robots, inverse = np.unique(obs.robot, return_inverse=True)
    s = 1.0 - obs.theta
    a = np.full(robots.size, -np.inf)
    b = np.full(robots.size, np.inf)
    started = obs.drafts > 0
    np.maximum.at(a, inverse[started], s[started])
    np.minimum.at(b, inverse[~started], s[~started])
    return a, b
