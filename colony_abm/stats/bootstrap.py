"""Percentile bootstrap intervals, reproducible by seed: ``scipy.stats.bootstrap(method="percentile")``.

The generator is ``default_rng(SeedSequence(seed))``, passed to scipy as ``rng``: the same seed
gives the same interval. The statistic is vectorised (it takes ``axis``, as ``np.mean`` does),
so each sample's resamples are drawn as one array, sample after sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import stats

MAX_DRAWS = 2**22  # resampled values held at once (32 MB of float64); more are drawn in batches


def bootstrap_ci(samples: tuple[np.ndarray, ...], statistic: Callable[..., Any], seed: int = 0,
                 resamples: int = 2000, level: float = 0.95) -> tuple[float, float, float]:
    """(estimate, lower, upper) of ``statistic(*samples)``, each sample resampled independently.

    An empty sample has no estimate: all three are NaN. A sample of one point is its own every
    resample (scipy asks for two or more, so it is held fixed); if every sample has one point,
    the interval is the estimate.
    """
    arrays = [np.asarray(s, dtype=np.float64) for s in samples]
    if any(a.size == 0 for a in arrays):
        return math.nan, math.nan, math.nan
    estimate = float(statistic(*arrays))
    varying = [a for a in arrays if a.size > 1]
    if not varying:
        return estimate, estimate, estimate
    points = sum(a.size for a in varying)  # values drawn per resample
    result = stats.bootstrap(varying, _holding(statistic, arrays), n_resamples=resamples, vectorized=True,
                             batch=None if resamples * points <= MAX_DRAWS else max(1, MAX_DRAWS // points),
                             confidence_level=level, method="percentile",
                             rng=np.random.default_rng(np.random.SeedSequence(seed)))
    lower, upper = result.confidence_interval
    return estimate, float(lower), float(upper)


def _holding(statistic: Callable[..., Any], arrays: list[np.ndarray]) -> Callable[..., Any]:
    """``statistic`` of the resampled samples, the one-point samples among ``arrays`` held fixed."""
    if all(a.size > 1 for a in arrays):
        return statistic

    def held(*drawn: np.ndarray, axis: int = -1) -> Any:
        given = iter(drawn)
        return statistic(*(next(given) if a.size > 1 else a for a in arrays), axis=axis)

    return held


def mean_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> Any:
    """mean(a) - mean(b) (along ``axis``: one value per resample)."""
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)
