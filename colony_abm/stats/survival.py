"""Kaplan-Meier survival curves and the log-rank test.

A run is a duration ``time`` (when the colony failed, or the horizon) and an
``event`` flag (True: it failed; False: censored, it was still alive).

The Kaplan-Meier estimate is S(t) = prod over failure times t_i <= t of
(1 - d_i / n_i), with n_i the runs still at risk just before t_i and d_i the
failures at t_i; its variance is Greenwood's, and the confidence band is the
log(-log) one (it stays within [0, 1]); the curve and the band are scipy's. The
log-rank test compares the observed failures of each group with those expected
if all groups shared one hazard: chi-square with (groups - 1) degrees of
freedom (two groups: scipy's ``logrank``; more: written here, as scipy has none).
"""

from __future__ import annotations

import warnings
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
    at time 0 has survival 1. The curve and its log(-log) band are scipy's (``ecdf``);
    where the band is undefined (the curve at 0) it is the curve itself.
    """
    time = np.asarray(time, dtype=np.float64)
    event = np.asarray(event, dtype=bool)
    columns = ["time", "at_risk", "failures", "survival", "se", "lower", "upper"]
    first = pd.DataFrame([(0.0, time.size, 0, 1.0, 0.0, 1.0, 1.0)], columns=columns)
    failed = np.unique(time[event])
    if failed.size == 0:
        return first
    curve = stats.ecdf(stats.CensoredData.right_censored(time, ~event)).sf
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="The confidence interval is undefined", category=RuntimeWarning)
        band = curve.confidence_interval(level, method="log-log")
    at = np.isin(curve.quantiles, failed)
    survival = curve.probabilities[at]
    at_risk = np.count_nonzero(time[None, :] >= failed[:, None], axis=1)
    failures = np.count_nonzero((time[None, :] == failed[:, None]) & event[None, :], axis=1)
    alive = at_risk > failures
    greenwood = np.cumsum(np.divide(failures, at_risk * (at_risk - failures), out=np.zeros(failed.size),
                                    where=alive))
    lower, upper = band.low.probabilities[at], band.high.probabilities[at]
    rows = pd.DataFrame({"time": failed, "at_risk": at_risk, "failures": failures, "survival": survival,
                         "se": survival * np.sqrt(greenwood), "lower": np.where(np.isnan(lower), survival, lower),
                         "upper": np.where(np.isnan(upper), survival, upper)})
    return pd.concat([first, rows], ignore_index=True)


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
    df = k - 1
    if k == 2 and covariance[0, 0] > 0:  # scipy's two-group test: its normal score, squared to the chi-square
        a, b = (group == labels[0]), (group == labels[1])
        test = stats.logrank(stats.CensoredData.right_censored(time[a], ~event[a]),
                             stats.CensoredData.right_censored(time[b], ~event[b]))
        statistic, p = float(test.statistic) ** 2, float(test.pvalue)
    else:  # k groups (or no variance): observed - expected's quadratic form in the k - 1 first's covariance
        diff = (observed - expected)[:-1]
        statistic = float(diff @ np.linalg.pinv(covariance[:-1, :-1]) @ diff) if k > 1 else 0.0
        p = float(stats.chi2.sf(statistic, df)) if df > 0 else 1.0
    return LogRank(statistic, df, p, dict(zip(labels, observed, strict=True)),
                   dict(zip(labels, expected, strict=True)))
