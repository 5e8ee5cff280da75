"""Proportions: Wilson score intervals, exact comparisons, multiple-comparison correction."""

from __future__ import annotations

import numpy as np
from scipy import stats


def wilson(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion.

    (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = successes/trials.
    """
    if trials <= 0:
        return (0.0, 1.0)
    z = stats.norm.ppf(0.5 + level / 2)
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def fisher_exact(a_successes: int, a_trials: int, b_successes: int, b_trials: int) -> float:
    """Two-sided p-value of Fisher's exact test of equal proportions."""
    table = [[a_successes, a_trials - a_successes], [b_successes, b_trials - b_successes]]
    return float(stats.fisher_exact(table)[1])


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjustment: family-wise error control, uniformly stronger than Bonferroni."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p)
    adjusted = np.empty_like(p)
    running = 0.0
    m = p.size
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted.tolist()
