"""The paper's testable claims, each with its statistic, interval and a verdict computed from the data.

Verdicts are ``supported``, ``not supported`` or ``inconclusive`` (also when
the experiment lacks the data: then the reason is given). The rules, with
intervals at the report's level (95 percent):

1. *Negative feedback survives the loss of half the robots.* Runs of
   negative feedback that recruited N/2 robots (or the nearest level above): survival fraction
   with its Wilson interval. Supported if the lower bound is >= ``survive``
   (0.8), not supported if the upper bound is below it.
2. *Positive feedback cascades into failure when foragers are recruited.*
   Positive-feedback runs with choice ``foragers_first``: failure fraction at
   the largest number recruited (Wilson) and the difference from negative
   feedback there (bootstrap). Supported if the difference's lower bound is
   > 0 and the failure fraction rises with the number recruited; not supported
   if the difference's upper bound is <= 0.
3. *More robots forage than the equilibrium predicts.* Negative feedback:
   mean of (time-mean n_active - time-mean n*) with a bootstrap interval.
   Supported if the lower bound is > 0; not supported if the upper bound is <= 0.
4. *After a recruitment the remaining robots forage more under negative
   feedback and less under positive feedback.* Change in the share of robots
   present that forage, after minus before (runs that recruited someone),
   bootstrap interval per family. Supported if negative's lower bound > 0 and
   positive's upper bound < 0; not supported if negative's upper bound <= 0 or
   positive's lower bound >= 0.
5. *Heterogeneous robots: the capable forage first.* Runs with a
   ``cost_start_correlation`` column (Spearman correlation of a robot's cost
   with when it first foraged): mean with a bootstrap interval. Supported if the
   lower bound is > 0; not supported if the upper bound is <= 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd

from colony_abm.report.analyses.effects import share_change
from colony_abm.report.base import Context, Section
from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, ResultSet
from colony_abm.stats.bootstrap import bootstrap_ci, mean_difference
from colony_abm.stats.proportions import wilson

SUPPORTED, NOT_SUPPORTED, INCONCLUSIVE = "supported", "not supported", "inconclusive"
NEGATIVE = "negative_feedback"


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str
    statistic: str
    estimate: float
    interval: tuple[float, float]
    verdict: str
    evidence: str


def _verdict(supported: bool, refuted: bool) -> str:
    return SUPPORTED if supported else NOT_SUPPORTED if refuted else INCONCLUSIVE


def _missing(claim: str, why: str) -> Claim:
    return Claim(claim, "-", np.nan, (np.nan, np.nan), INCONCLUSIVE, f"no data: {why}")


def _positive(data: ResultSet) -> list[str]:
    return [m for m in data.mechanisms if m.startswith("positive_feedback")]


def survives_half(data: ResultSet, context: Context) -> Claim:
    text = "Negative feedback survives the loss of half the robots"
    threshold = context.option("claims", "survive", 0.8)
    s = data.summary
    n = s["robots.count"] if "robots.count" in s else (data.manifest.get("base_scenario") or {}).get(
        "robots", {}).get("count", 12)
    negative = s[s[MECHANISM] == NEGATIVE]
    half = negative[negative[RECRUITED] >= np.asarray(n)[negative.index] / 2 if np.ndim(n) else
                    negative[RECRUITED] >= n / 2]
    if half.empty:
        return _missing(text, "no negative-feedback runs that recruited half the robots")
    runs = half[half[RECRUITED] == half[RECRUITED].min()]  # exactly half, or the nearest level above
    k, total = int(runs["survived"].sum()), len(runs)
    lo, hi = wilson(k, total, context.level)
    return Claim(text, f"survival fraction (Wilson), threshold {threshold}", k / total, (lo, hi),
                 _verdict(lo >= threshold, hi < threshold), f"{k} of {total} runs survived")


def positive_cascades(data: ResultSet, context: Context) -> Claim:
    text = "Positive feedback cascades into failure when foragers are recruited"
    s = data.summary
    pos = _positive(data)
    chosen = s[s[CHOICE] == "foragers_first"]
    if not pos or chosen.empty or NEGATIVE not in data.mechanisms:
        return _missing(text, "needs positive- and negative-feedback runs recruiting foragers first")
    part = chosen[chosen[MECHANISM].isin(pos)]
    top = part[RECRUITED].max()
    at_top = part[part[RECRUITED] == top]
    ref = chosen[(chosen[MECHANISM] == NEGATIVE) & (chosen[RECRUITED] == top)]
    if at_top.empty or ref.empty:
        return _missing(text, f"no runs of both families with {top} recruited")
    fail_pos = (~at_top["survived"]).to_numpy(float)
    fail_neg = (~ref["survived"]).to_numpy(float)
    est, lo, hi = bootstrap_ci((fail_pos, fail_neg), mean_difference, seed=context.seed + 7)
    by_k = part.groupby(RECRUITED)["survived"].apply(lambda v: 1 - v.mean())
    rising = len(by_k) < 2 or float(np.polyfit(by_k.index.to_numpy(float), by_k.to_numpy(float), 1)[0]) > 0
    return Claim(text, f"P(fail) positive - negative at {top} recruited (bootstrap)", est, (lo, hi),
                 _verdict(lo > 0 and rising, hi <= 0),
                 f"P(fail) {fail_pos.mean():.3f} ({len(fail_pos)} runs) vs {fail_neg.mean():.3f} "
                 f"({len(fail_neg)} runs); rises with recruited: {'yes' if rising else 'no'}")


def more_than_equilibrium(data: ResultSet, context: Context) -> Claim:
    text = "More robots forage than the equilibrium predicts (hysteresis)"
    s = data.summary
    runs = s[s[MECHANISM] == NEGATIVE]
    if runs.empty or not {"mean_n_active", "mean_n_star"} <= set(s):
        return _missing(text, "no negative-feedback runs with n_active and n*")
    gap = (runs["mean_n_active"] - runs["mean_n_star"]).dropna().to_numpy()
    est, lo, hi = bootstrap_ci((gap,), np.mean, seed=context.seed + 11)
    return Claim(text, "mean of time-mean n_active - n* (bootstrap)", est, (lo, hi),
                 _verdict(lo > 0, hi <= 0), f"{np.mean(gap > 0):.0%} of {gap.size} runs above n*")


def foraging_share_after_recruitment(data: ResultSet, context: Context) -> Claim:
    text = ("After a recruitment the remaining robots forage more under negative feedback "
            "and less under positive feedback")
    s = data.summary
    pos = _positive(data)
    if "recruitment0_after_mean_n_active" not in s or not pos or NEGATIVE not in data.mechanisms:
        return _missing(text, "needs recruitments under both negative and positive feedback")
    change = share_change(data)
    took = s[RECRUITED] > 0
    neg = change[took & (s[MECHANISM] == NEGATIVE)].dropna().to_numpy()
    posv = change[took & s[MECHANISM].isin(pos)].dropna().to_numpy()
    if neg.size == 0 or posv.size == 0:
        return _missing(text, "no runs where someone was recruited in both families")
    e1, l1, h1 = bootstrap_ci((neg,), np.mean, seed=context.seed + 13)
    e2, l2, h2 = bootstrap_ci((posv,), np.mean, seed=context.seed + 17)
    return Claim(text, "change in foraging share, negative (positive in evidence)", e1, (l1, h1),
                 _verdict(l1 > 0 and h2 < 0, h1 <= 0 or l2 >= 0),
                 f"negative {e1:+.3f} [{l1:+.3f}, {h1:+.3f}]; positive {e2:+.3f} [{l2:+.3f}, {h2:+.3f}]")


def capable_first(data: ResultSet, context: Context) -> Claim:
    text = "Heterogeneous robots: the capable (lower-cost) forage first"
    s = data.summary
    if "cost_start_correlation" not in s or s["cost_start_correlation"].notna().sum() == 0:
        return _missing(text, "no heterogeneous-cost runs (column cost_start_correlation)")
    rho = s["cost_start_correlation"].dropna().to_numpy()
    est, lo, hi = bootstrap_ci((rho,), np.mean, seed=context.seed + 19)
    return Claim(text, "mean Spearman(cost, first start time) (bootstrap)", est, (lo, hi),
                 _verdict(lo > 0, hi <= 0), f"{rho.size} runs")


CLAIMS = (survives_half, positive_cascades, more_than_equilibrium, foraging_share_after_recruitment,
          capable_first)


def evaluate(data: ResultSet, context: Context) -> pd.DataFrame:
    """The claims table."""
    rows = [claim(data, context) for claim in CLAIMS]
    return pd.DataFrame([{
        "claim": c.claim, "statistic": c.statistic, "estimate": round(c.estimate, 4),
        "95% interval": "-" if np.isnan(c.interval[0]) else f"[{c.interval[0]:.4f}, {c.interval[1]:.4f}]",
        "verdict": c.verdict, "evidence": c.evidence} for c in rows])


class Claims:
    """The paper's claims with verdicts computed from this experiment's data."""

    name: ClassVar[str] = "claims"
    title: ClassVar[str] = "The paper's claims, tested"

    def applies(self, data: ResultSet) -> bool:
        return "survived" in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        table = evaluate(data, context)
        return Section(self.title, "Each verdict follows a rule stated in advance (see the report's "
                       "notes): *supported* when the interval clears the claim, *not supported* when it "
                       "excludes it, *inconclusive* otherwise or when the data are missing.",
                       [("Claims", table)], results={"table": table})
