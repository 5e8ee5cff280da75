"""Kaplan-Meier survival curves and the log-rank test.

A run is a duration ``time`` (when the colony failed, or the horizon) and an
``event`` flag (True: it failed; False: censored, it was still alive).

The Kaplan-Meier estimate is S(t) = prod over failure times t_i <= t of
(1 - d_i / n_i), with n_i the runs still at risk just before t_i and d_i the
failures at t_i; its variance is Greenwood's, and the confidence band is the
log(-log) one (it stays within [0, 1]). The log-rank test compares the
observed failures of each group with those expected if all groups shared one
hazard: chi-square with (groups - 1) degrees of freedom.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats


@dataclass(frozen=True)
class LogRank:
    """The log-rank test of equal survival between groups."""

    statistic: float
    df: int
    p_value: float
    observed: dict
    expected: dict


def kaplan_meier(time: np.ndarray, event: np.ndarray, level: float = 0.95) -> pd.DataFrame:
    """The Kaplan-Meier curve: one row per distinct failure time, with a confidence band.

    Columns: ``time, at_risk, failures, survival, se, lower, upper``; a first row
    at time 0 has survival 1.
    """
    time = np.asarray(time, dtype=np.float64)
    event = np.asarray(event, dtype=bool)
    z = stats.norm.ppf(0.5 + level / 2)
    rows = [(0.0, time.size, 0, 1.0, 0.0, 1.0, 1.0)]
    survival, greenwood = 1.0, 0.0
    for t in np.unique(time[event]):
        at_risk = int(np.count_nonzero(time >= t))
        failures = int(np.count_nonzero((time == t) & event))
        survival *= 1.0 - failures / at_risk
        if at_risk > failures:
            greenwood += failures / (at_risk * (at_risk - failures))
        se = survival * np.sqrt(greenwood)
        lower, upper = _loglog_band(survival, greenwood, z)
        rows.append((float(t), at_risk, failures, survival, se, lower, upper))
    return pd.DataFrame(rows, columns=["time", "at_risk", "failures", "survival", "se", "lower", "upper"])


def _loglog_band(s: float, greenwood: float, z: float) -> tuple[float, float]:
    if s <= 0.0 or s >= 1.0 or greenwood == 0.0:
        return s, s
    spread = z * np.sqrt(greenwood) / abs(np.log(s))
    return float(s ** np.exp(spread)), float(s ** np.exp(-spread))


def log_rank(time: np.ndarray, event: np.ndarray, group: np.ndarray) -> LogRank:
    """The log-rank test across the groups in ``group``."""
    time = np.asarray(time, dtype=np.float64)
    event = np.asarray(event, dtype=bool)
    group = np.asarray(group)
    labels = list(pd.unique(group))
    k = len(labels)
    observed = np.zeros(k)
    expected = np.zeros(k)
    covariance = np.zeros((k, k))
    for t in np.unique(time[event]):
        at_risk = np.array([np.count_nonzero((time >= t) & (group == g)) for g in labels], dtype=float)
        dead = np.array([np.count_nonzero((time == t) & event & (group == g)) for g in labels], dtype=float)
        n, d = at_risk.sum(), dead.sum()
        observed += dead
        expected += d * at_risk / n
        if n > 1:
            frac = at_risk / n
            covariance += d * (n - d) / (n - 1) * (np.diag(frac) - np.outer(frac, frac))
    diff = (observed - expected)[:-1]
    cov = covariance[:-1, :-1]
    statistic = float(diff @ np.linalg.pinv(cov) @ diff) if k > 1 else 0.0
    df = k - 1
    p = float(stats.chi2.sf(statistic, df)) if df > 0 else 1.0
    return LogRank(statistic, df, p, dict(zip(labels, observed, strict=True)),
                   dict(zip(labels, expected, strict=True)))
