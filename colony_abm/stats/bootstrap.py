"""Percentile bootstrap intervals, reproducible by seed."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def bootstrap_ci(samples: tuple[np.ndarray, ...], statistic: Callable[..., float], seed: int = 0,
                 resamples: int = 2000, level: float = 0.95) -> tuple[float, float, float]:
    """(estimate, lower, upper) of ``statistic(*samples)``, each sample resampled independently.

    The generator is ``default_rng(SeedSequence(seed))``: the same seed gives the same interval.
    An empty sample has no estimate: all three are NaN.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    arrays = [np.asarray(s, dtype=np.float64) for s in samples]
    if any(a.size == 0 for a in arrays):
        return math.nan, math.nan, math.nan
    estimate = float(statistic(*arrays))
    draws = np.empty(resamples)
    for b in range(resamples):
        draws[b] = statistic(*(a[rng.integers(0, a.size, a.size)] for a in arrays))
    return (estimate, *_percentiles(draws, level))


def bootstrap_mean_ci(values: np.ndarray, seed: int = 0, resamples: int = 2000,
                      level: float = 0.95) -> tuple[float, float, float]:
    """:func:`bootstrap_ci` of the mean of one sample, its resamples drawn as one array (the same draws).

    The generator's integers for ``resamples`` rows of n are those of ``resamples``
    calls of n, so the interval is the loop's (to rounding of the row means).
    """
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    draws = a[rng.integers(0, a.size, (resamples, a.size))].mean(axis=1)
    return (float(np.mean(a)), *_percentiles(draws, level))


def _percentiles(draws: np.ndarray, level: float) -> tuple[float, float]:
    """The percentile interval of the bootstrap ``draws`` at ``level``."""
    alpha = (1 - level) / 2
    lower, upper = np.quantile(draws, [alpha, 1 - alpha])
    return float(lower), float(upper)


def mean_difference(a: np.ndarray, b: np.ndarray) -> float:
    """mean(a) - mean(b)."""
    return float(np.mean(a) - np.mean(b))
