"""The cascade comparison: excess failures of a positive-feedback variant over negative feedback.

For one slice (regime, tuning) and one positive variant, against negative
feedback, over the runs that recruited at least one robot (foragers first
when the experiment has that policy, else every policy):

- the outcome is a coordination failure (``failure_kind == "coordination"``)
  where the result set attributes failures, else any failure after the
  recruitment (a capacity failure then counts too; the claim says so);
- pre-removal failures (``failure_kind == "pre_removal"``, or a failure time
  before the recruitment) are left out: nothing was removed yet;
- the excess is P(outcome | positive) - P(outcome | negative), pooled over the
  counts recruited (the cells are balanced, so this is the mean over counts).
  When runs are paired by common random numbers (the same seed in the same
  (choice, count, replicate)), its interval is Newcombe's paired score interval
  and the test McNemar's exact test; otherwise Newcombe's independent one;
- its power is that against an excess of the stated effect: McNemar's over the
  symmetric discordance seen (2 min(b, c) / n pairs), or the two-proportion
  test's at negative feedback's rate;
- the mechanism x count model: Firth's logistic regression of the outcome on
  positive (0/1), the count (centred) and their product; its ``positive`` term
  is the log odds ratio at the mean count, its product term how the excess
  grows with the count. Where one mechanism's runs all had the outcome or none
  did, both terms come from separation (report/separation.py) and are flagged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED
from colony_abm.report.separation import separated_terms
from colony_abm.stats.firth import FirthFit, firth_logistic
from colony_abm.stats.power import detectable, paired_proportions_power, two_proportions_power
from colony_abm.stats.proportions import fisher_exact, mcnemar, newcombe_difference, newcombe_paired_difference

NEGATIVE = "negative_feedback"
PAIR = (CHOICE, RECRUITED, "replicate")


@dataclass(frozen=True)
class Excess:
    """The comparison's numbers: the excess with its interval, its power, the model, the theory."""

    outcome: str            # "coordination failure" or "failure after the recruitment"
    excess: float
    lower: float
    upper: float
    p_value: float
    paired: bool
    n_positive: int
    n_negative: int
    events_positive: int
    events_negative: int
    power: float            # against the stated effect
    detectable: float       # smallest excess detectable with 80 % power
    model: FirthFit | None
    excluded_pre_removal: int
    choices: str
    theory: str             # "allows", "excludes" or "unknown"
    failures_positive: int  # failures of any kind after the recruitment (the outcome's denominator
    failures_negative: int  # when the outcome is the coordination failures among them)


def runs_for(summary: pd.DataFrame, variant: str) -> tuple[pd.DataFrame, int, str]:
    """The runs compared (variant and negative feedback, someone recruited), pre-removal failures out."""
    part = summary[summary[MECHANISM].isin([variant, NEGATIVE]) & (summary[RECRUITED] > 0)]
    choices = "foragers_first" if (part[CHOICE] == "foragers_first").any() else "every policy"
    if choices == "foragers_first":
        part = part[part[CHOICE] == "foragers_first"]
    early = pre_removal(part)
    return part[~early], int(early.sum()), choices


def pre_removal(summary: pd.DataFrame) -> pd.Series:
    """Runs that failed before their first recruitment."""
    if "failure_kind" in summary:
        return summary["failure_kind"].astype(str).eq("pre_removal")
    if {"failure_time", "recruitment0_time"} <= set(summary):
        return (~summary["survived"]) & (summary["failure_time"] < summary["recruitment0_time"])
    return pd.Series(False, index=summary.index)


def outcome(summary: pd.DataFrame) -> tuple[pd.Series, str]:
    """Per run, 1 for the outcome counted, and its name."""
    if "failure_kind" in summary:
        return summary["failure_kind"].astype(str).eq("coordination").astype(int), "coordination failure"
    return (~summary["survived"]).astype(int), "failure after the recruitment"


def theory(summary: pd.DataFrame, variant: str) -> str:
    """What theory says of a cascade for ``variant`` in these runs ("allows", "excludes", "unknown")."""
    if "cascade_possible" not in summary:
        return "unknown"
    flags = summary.loc[summary[MECHANISM] == variant, "cascade_possible"].dropna().astype(bool)
    if flags.empty:
        return "unknown"
    return "allows" if flags.any() else "excludes"


def pairs(part: pd.DataFrame, y: pd.Series, variant: str) -> pd.DataFrame | None:
    """(positive, negative) outcomes per common-random-number pair; None if the runs are not paired."""
    if "seed" not in part or not set(PAIR) <= set(part):
        return None
    frame = part.assign(y=y)
    pos = frame[frame[MECHANISM] == variant].set_index(list(PAIR))
    neg = frame[frame[MECHANISM] == NEGATIVE].set_index(list(PAIR))
    if pos.index.has_duplicates or neg.index.has_duplicates or len(pos) != len(neg):
        return None
    joined = pos[["y", "seed"]].add_suffix("_pos").join(neg[["y", "seed"]].add_suffix("_neg"), how="inner")
    if len(joined) != len(pos) or not (joined["seed_pos"] == joined["seed_neg"]).all():
        return None
    return joined


def excess(summary: pd.DataFrame, variant: str, effect: float, level: float = 0.95) -> Excess | None:
    """The comparison of ``variant`` with negative feedback in ``summary`` (one slice); None without runs."""
    part, early, choices = runs_for(summary, variant)
    is_pos = part[MECHANISM] == variant
    if not is_pos.any() or is_pos.all():
        return None
    y, name = outcome(part)
    joined = pairs(part, y, variant)
    k_pos, n_pos = int(y[is_pos].sum()), int(is_pos.sum())
    k_neg, n_neg = int(y[~is_pos].sum()), int((~is_pos).sum())
    if joined is not None:
        a, b = joined["y_pos"].to_numpy(bool), joined["y_neg"].to_numpy(bool)
        table = (int(np.sum(a & b)), int(np.sum(a & ~b)), int(np.sum(~a & b)), int(np.sum(~a & ~b)))
        d, lo, hi = newcombe_paired_difference(*table, level=level)
        p = mcnemar(table[1], table[2])
        background, n_pairs = 2 * min(table[1], table[2]) / len(joined), len(joined)

        def power_of(e: float) -> float:
            return paired_proportions_power(background, e, n_pairs)
    else:
        d, lo, hi = newcombe_difference(k_pos, n_pos, k_neg, n_neg, level)
        p = fisher_exact(k_pos, n_pos, k_neg, n_neg)
        p_ref = k_neg / n_neg

        def power_of(e: float) -> float:
            return two_proportions_power(p_ref, e, n_neg, n_pos)
    failed = ~part["survived"].astype(bool)
    return Excess(name, d, lo, hi, p, joined is not None, n_pos, n_neg, k_pos, k_neg, power_of(effect),
                  detectable(power_of, upper=1.0 - k_neg / n_neg if joined is None else 1.0),
                  model(part, y, variant), early, choices, theory(part, variant),
                  int(failed[is_pos].sum()), int(failed[~is_pos].sum()))


def model(part: pd.DataFrame, y: pd.Series, variant: str) -> FirthFit | None:
    """Firth's logistic regression of the outcome on positive, count (centred) and their product."""
    grouped = part.assign(y=y, positive=(part[MECHANISM] == variant).astype(float)).groupby(
        ["positive", RECRUITED])["y"].agg(["sum", "size"]).reset_index()
    design = pd.DataFrame({"intercept": 1.0, "positive": grouped["positive"]}, index=grouped.index)
    if grouped[RECRUITED].nunique() > 1:
        centre = grouped[RECRUITED].astype(float).mean()
        design["count"] = grouped[RECRUITED].astype(float) - centre
        design["positive:count"] = design["positive"] * design["count"]
    fit = firth_logistic(design, grouped["sum"].to_numpy(), grouped["size"].to_numpy())
    if fit is not None:
        separated = separated_terms(design, grouped["sum"], grouped["size"])
        if "positive" in separated and "positive:count" in design:
            separated.add("positive:count")  # the reference's slope is not identified either
        fit.table["separated"] = [term in separated for term in fit.table.index]
    return fit
