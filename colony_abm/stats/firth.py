"""Firth's penalised logistic regression for grouped binomial data.

The estimate maximises the Jeffreys-penalised log-likelihood

    l*(beta) = sum_i [y_i eta_i - m_i log(1 + e^eta_i)] + 1/2 log det(X' W X),
    eta = X beta, W = diag(m_i mu_i (1 - mu_i)),

(Firth 1993). It exists and is finite even when the groups separate (a cell
with all or no successes), where the maximum likelihood estimate is infinite,
and it removes the O(1/n) bias of the MLE. For a saturated model it is the
MLE with half a success and half a failure added to each group (Haldane's
correction); for example, the log odds ratio of a 2 x 2 table with 0.5 added
to every cell.

Inference follows Heinze and Schemper (2002), as in R's ``logistf``: a term's
p-value is the penalised likelihood ratio test of beta_j = 0 (the other
coefficients refitted under the full model's penalty), and its interval is the
profile penalised likelihood interval, {b : 2 [l*(hat beta) - max l*(beta_j = b)]
<= chi2_1(level)}. Wald standard errors from (X' W X)^-1 at the estimate are
reported too; they are never 0, because the penalised estimate is finite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize, stats


@dataclass(frozen=True)
class FirthFit:
    """Coefficients (log-odds): ``coef, se, lower, upper, p_value`` per term, and the fit's state."""

    table: pd.DataFrame
    converged: bool
    iterations: int
    penalised_loglik: float


def penalised_loglik(X: np.ndarray, y: np.ndarray, m: np.ndarray, beta: np.ndarray) -> float:
    """l(beta) + 1/2 log det(X' W X) for grouped binomial data (``y`` successes of ``m``)."""
    eta = X @ beta
    loglik = float(np.sum(y * eta - m * np.logaddexp(0.0, eta)))
    mu = _expit(eta)
    sign, logdet = np.linalg.slogdet((X.T * (m * mu * (1 - mu))) @ X)
    return loglik + 0.5 * logdet if sign > 0 else -np.inf


def _expit(eta: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * eta))  # exact in both tails, no overflow


def _fit(X: np.ndarray, y: np.ndarray, m: np.ndarray, fixed: dict[int, float],
         start: np.ndarray | None = None, max_iter: int = 200, tol: float = 1e-10) -> tuple[np.ndarray, bool, int]:
    """Maximise l* over the coefficients not in ``fixed`` (index -> value): Newton with step halving."""
    beta = np.zeros(X.shape[1]) if start is None else start.copy()
    for j, v in fixed.items():
        beta[j] = v
    free = np.array([j for j in range(X.shape[1]) if j not in fixed], dtype=int)
    current = penalised_loglik(X, y, m, beta)
    for iteration in range(1, max_iter + 1):
        mu = _expit(X @ beta)
        w = m * mu * (1 - mu)
        info = (X.T * w) @ X
        root_w_x = X * np.sqrt(w)[:, None]
        hat = np.einsum("ij,ij->i", root_w_x @ np.linalg.pinv(info), root_w_x)
        score = X.T @ (y - m * mu + hat * (0.5 - mu))  # Firth's modified score
        if free.size == 0:
            return beta, True, iteration
        step = np.linalg.lstsq(info[np.ix_(free, free)], score[free], rcond=None)[0]
        largest = np.max(np.abs(step))
        if largest > 5.0:  # no log-odds moves more than 5 a step (logistf's maxstep), direction kept
            step = step * (5.0 / largest)
        for _ in range(60):
            trial = beta.copy()
            trial[free] += step
            value = penalised_loglik(X, y, m, trial)
            if value >= current - 1e-12:
                break
            step = step / 2
        beta, previous, current = trial, current, value
        if np.max(np.abs(step)) < tol or (abs(current - previous) < 1e-14 and np.max(np.abs(step)) < 1e-7):
            return beta, True, iteration
    return beta, False, max_iter


def firth_logistic(design: pd.DataFrame, successes: np.ndarray, trials: np.ndarray,
                   level: float = 0.95, profile: bool = True) -> FirthFit:
    """Fit the grouped logistic regression of successes/trials on ``design`` by Firth's method.

    With ``profile`` (the default), ``lower``/``upper`` are profile penalised likelihood
    limits and ``p_value`` the penalised likelihood ratio test; without it, Wald's.
    """
    X = design.to_numpy(dtype=np.float64)
    y = np.asarray(successes, dtype=np.float64)
    m = np.asarray(trials, dtype=np.float64)
    beta, converged, iterations = _fit(X, y, m, {})
    best = penalised_loglik(X, y, m, beta)
    mu = _expit(X @ beta)
    cov = np.linalg.pinv((X.T * (m * mu * (1 - mu))) @ X)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    zq = float(stats.norm.ppf(0.5 + level / 2))
    lower, upper = beta - zq * se, beta + zq * se
    p = 2 * stats.norm.sf(np.abs(beta / se))
    if profile:
        cut = float(stats.chi2.ppf(level, 1))
        for j in range(X.shape[1]):
            def deviance(b: float, j: int = j) -> float:
                constrained, _, _ = _fit(X, y, m, {j: b}, start=beta)
                return 2.0 * (best - penalised_loglik(X, y, m, constrained))

            p[j] = float(stats.chi2.sf(max(deviance(0.0), 0.0), 1))
            lower[j] = _profile_limit(deviance, beta[j], -1.0, max(se[j], 0.1), cut)
            upper[j] = _profile_limit(deviance, beta[j], 1.0, max(se[j], 0.1), cut)
    table = pd.DataFrame({"coef": beta, "se": se, "lower": lower, "upper": upper, "p_value": p},
                         index=design.columns)
    return FirthFit(table, converged, iterations, best)


def _profile_limit(deviance, centre: float, direction: float, scale: float, cut: float) -> float:
    """The b on the ``direction`` side of ``centre`` where the profile deviance reaches ``cut``."""
    far = centre + direction * 2.0 * scale
    for _ in range(40):
        if deviance(far) >= cut:
            break
        far = centre + 2.0 * (far - centre)
    else:
        return float(direction * np.inf)
    return float(optimize.brentq(lambda b: deviance(b) - cut, centre, far, xtol=1e-8))

