"""Power of the report's tests, and the smallest effects they can detect.

Every verdict says how strong its test was: the power against a stated effect
(the smallest effect that matters, in the claim's own units) at the observed
numbers of runs, and the smallest effect detectable with 80 % power. The
approximations are the standard ones:

- two proportions (independent runs): Cohen's arcsine effect size
  h = 2 asin sqrt(p2) - 2 asin sqrt(p1), power = Phi(|h| sqrt(n1 n2 / (n1 + n2)) - z) + Phi(-|h| ... - z);
- one proportion against a threshold: the same with sqrt(n);
- paired proportions (McNemar): Connor (1987), with discordance psi = p10 + p01 and
  difference delta = p10 - p01: power = Phi((|delta| sqrt(n) - z sqrt(psi)) / sqrt(psi - delta^2));
- a mean (one sample, or mean of paired differences): Phi(|delta| sqrt(n) / sd - z).

z is the normal quantile of 1 - alpha / sides.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize, stats

from colony_abm.stats.proportions import newcombe_paired_difference


def _z(alpha: float, sides: int) -> float:
    return float(stats.norm.ppf(1 - alpha / sides))


def _normal_power(shift: float, alpha: float, sides: int) -> float:
    """P(reject) when the test statistic is N(shift, 1)."""
    z = _z(alpha, sides)
    power = stats.norm.cdf(abs(shift) - z)
    if sides == 2:
        power += stats.norm.cdf(-abs(shift) - z)
    return float(power)


def arcsine_h(p1: float, p2: float) -> float:
    """Cohen's effect size h between two proportions."""
    return float(2 * np.arcsin(np.sqrt(p2)) - 2 * np.arcsin(np.sqrt(p1)))


def two_proportions_power(p_ref: float, delta: float, n_ref: int, n_other: int,
                          alpha: float = 0.05, sides: int = 2) -> float:
    """Power to tell p_ref + delta from p_ref with n_ref and n_other independent runs."""
    p2 = min(1.0, max(0.0, p_ref + delta))
    n_eff = n_ref * n_other / (n_ref + n_other)
    return _normal_power(arcsine_h(p_ref, p2) * np.sqrt(n_eff), alpha, sides)


def one_proportion_power(p0: float, delta: float, n: int, alpha: float = 0.05, sides: int = 1) -> float:
    """Power to tell p0 + delta from the threshold p0 with n runs."""
    p1 = min(1.0, max(0.0, p0 + delta))
    return _normal_power(arcsine_h(p0, p1) * np.sqrt(n), alpha, sides)


def mcnemar_power(p10: float, p01: float, n: int, alpha: float = 0.05, sides: int = 2) -> float:
    """Connor's (1987) power of McNemar's test with n pairs and discordant probabilities p10, p01."""
    psi, delta = p10 + p01, p10 - p01
    if psi <= 0 or psi <= delta * delta:
        return 1.0 if delta != 0 else 0.0
    z = _z(alpha, sides)
    return float(stats.norm.cdf((abs(delta) * np.sqrt(n) - z * np.sqrt(psi)) / np.sqrt(psi - delta * delta)))


def paired_proportions_power(background: float, delta: float, n: int, alpha: float = 0.05,
                             sides: int = 2) -> float:
    """McNemar power against an excess ``delta`` over a symmetric discordance ``background``.

    The pairs then split p10 = background / 2 + delta, p01 = background / 2. Estimate the
    background from data by 2 min(b, c) / n, the discordance that is not excess.
    """
    return mcnemar_power(background / 2 + max(delta, 0.0), background / 2 + max(-delta, 0.0), n, alpha, sides)


def detectable(power_of, target: float = 0.8, upper: float = 1.0) -> float:
    """The smallest effect e in (0, upper] with power_of(e) >= target (NaN if none)."""
    if power_of(upper) < target:
        return float("nan")
    return float(optimize.brentq(lambda e: power_of(e) - target, 1e-9, upper, xtol=1e-9))


def detectable_mean(sd: float, n: int, target: float = 0.8, alpha: float = 0.05, sides: int = 2) -> float:
    """The smallest mean detectable with power ``target``: (z + z_power) sd / sqrt(n), closed form."""
    return float((_z(alpha, sides) + stats.norm.ppf(target)) * sd / np.sqrt(n))


def paired_failures(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> tuple[float, float, float, float]:
    """(P(a) - P(b), lower, upper, detectable) for paired binary outcomes ``a`` and ``b`` (run by run).

    Newcombe's paired interval, and the smallest excess McNemar's test detects with
    80 % power from the pairs' discordance (background 2 min(only a, only b) / pairs).
    """
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    both, only_a, only_b = int(np.sum(a & b)), int(np.sum(a & ~b)), int(np.sum(~a & b))
    d, lo, hi = newcombe_paired_difference(both, only_a, only_b, a.size - both - only_a - only_b, level)
    background = 2 * min(only_a, only_b) / a.size
    return d, lo, hi, detectable(lambda e: paired_proportions_power(background, e, a.size))
