"""Which rule the record follows: every mechanism fitted to the same decisions, and negative against positive feedback.

The comparison ranks the fits by AIC (BIC alongside, with the record's robot decisions as its
sample size) and names the one with the smallest AIC. Negative and positive feedback are not
nested, so their likelihood ratio is judged by Vuong's test: with l_i the difference of the two
fits' log-likelihoods for decision i (negative minus the better positive game),
z = (sum l_i - (k_neg - k_pos) log(m) / 2) / (sqrt(m) sd(l_i)) is asymptotically standard
normal when both fit equally well; a large z favours negative feedback, a large -z positive.
A decision one fit finds impossible (log L = -inf) decides outright (z = +-inf).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from colony_abm.fit.estimate import Fit, fit
from colony_abm.fit.likelihood import NAMES, contributions, probabilities
from colony_abm.fit.observations import Observations

POSITIVE = ("positive_feedback", "positive_feedback_best_response")


@dataclass(frozen=True)
class FeedbackTest:
    """Vuong's test of negative against positive feedback on one record (see the module docstring)."""

    positive: str
    log_ratio: float
    z: float
    p_value: float

    @property
    def verdict(self) -> str:
        """Which feedback the test favours at the 5 % level, or neither."""
        if self.p_value >= 0.05:
            return "neither (p >= 0.05)"
        return "negative feedback" if self.z > 0 else "positive feedback"

    def line(self) -> str:
        """One line: the statistic, its p-value and the verdict."""
        return (f"negative vs positive feedback ({self.positive}): log LR = {self.log_ratio:.4g}, "
                f"Vuong z = {self.z:.3g}, p = {self.p_value:.3g}: {self.verdict}")


def compare(obs: Observations, names: tuple[str, ...] = NAMES, intervals: bool = True) -> list[Fit]:
    """Every mechanism of ``names`` fitted to ``obs``, best (smallest AIC) first."""
    fits = [fit(name, obs, intervals) for name in names]
    return sorted(fits, key=lambda f: (f.aic, f.rule.name))


def best(fits: list[Fit]) -> str:
    """The mechanism the comparison names: the smallest AIC (ties broken by name)."""
    return min(fits, key=lambda f: (f.aic, f.rule.name)).rule.name


def feedback_test(fits: list[Fit], obs: Observations) -> FeedbackTest | None:
    """Vuong's test of negative feedback against the better positive game, or None if either is missing."""
    by_name = {f.rule.name: f for f in fits}
    positives = [by_name[n] for n in POSITIVE if n in by_name]
    if "negative_feedback" not in by_name or not positives:
        return None
    neg, pos = by_name["negative_feedback"], max(positives, key=lambda f: f.loglik)
    diff = _pointwise(neg, obs) - _pointwise(pos, obs)
    m = diff.size
    finite = np.isfinite(diff)
    if not finite.all() or not (math.isfinite(neg.loglik) and math.isfinite(pos.loglik)):
        z = math.inf if neg.loglik > pos.loglik else -math.inf
        return FeedbackTest(pos.rule.name, neg.loglik - pos.loglik, z, 0.0)
    spread = float(diff.std())
    statistic = float(diff.sum()) - (neg.k - pos.k) * math.log(m) / 2.0
    z = statistic / (math.sqrt(m) * spread) if spread > 0 else 0.0
    return FeedbackTest(pos.rule.name, float(diff.sum()), z, float(2.0 * norm.sf(abs(z))))


def _pointwise(f: Fit, obs: Observations) -> np.ndarray:
    """Each decision row's log-likelihood under fit ``f``."""
    if not np.all(np.isfinite(f.values)):
        return np.full(len(obs), -math.inf)
    p = probabilities(f.rule, f.values, obs)
    return contributions(p, obs.deciders.astype(np.float64), obs.drafts.astype(np.float64))
