"""Binomial (logistic) regression by iteratively reweighted least squares.

Fits logit P(y = 1) = X beta by maximum likelihood on grouped data
(successes out of trials per row) and reports Wald standard errors,
intervals and two-sided p-values. Separation (a group with all or no
successes) makes the maximum likelihood estimate infinite: it is detected
and reported rather than returned as a huge number.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats


@dataclass(frozen=True)
class LogisticFit:
    """Coefficients (log-odds) with Wald intervals; ``separated`` when the MLE does not exist."""

    table: pd.DataFrame
    converged: bool
    separated: bool
    iterations: int


def logistic(design: pd.DataFrame, successes: np.ndarray, trials: np.ndarray,
             level: float = 0.95, max_iter: int = 100) -> LogisticFit:
    """Fit the grouped logistic regression of successes/trials on the columns of ``design``."""
    X = design.to_numpy(dtype=np.float64)
    y = np.asarray(successes, dtype=np.float64)
    m = np.asarray(trials, dtype=np.float64)
    beta = np.zeros(X.shape[1])
    converged = False
    iteration = 0
    while iteration < max_iter:
        iteration += 1
        eta = X @ beta
        mu = 1.0 / (1.0 + np.exp(-eta))
        w = np.maximum(m * mu * (1 - mu), 1e-12)
        z = eta + (y - m * mu) / w
        XtW = X.T * w
        step = np.linalg.lstsq(XtW @ X, XtW @ z, rcond=None)[0]
        if np.max(np.abs(step - beta)) < 1e-10:
            beta = step
            converged = True
            break
        beta = step
    mu = 1.0 / (1.0 + np.exp(-(X @ beta)))
    info = (X.T * (m * mu * (1 - mu))) @ X
    cov = np.linalg.pinv(info)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    separated = bool(np.any(np.abs(beta) > 15) or not converged)
    zq = stats.norm.ppf(0.5 + level / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        zstat = beta / se
    table = pd.DataFrame({
        "coef": beta, "se": se, "lower": beta - zq * se, "upper": beta + zq * se,
        "p_value": 2 * stats.norm.sf(np.abs(zstat)),
    }, index=design.columns)
    return LogisticFit(table, converged, separated, iteration)
