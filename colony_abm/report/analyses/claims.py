"""The paper's testable claims, each framed so that the data could refute it.

Every row has a statistic with its 95 % interval, a verdict (``supported``,
``not supported``, ``inconclusive``, or ``not tested`` when the experiment has
no data for it) from a rule stated in advance, and the reason for its verdict.
Verdicts are written by :mod:`colony_abm.report.verdicts`, as in every section
that prints claims: only an inconclusive row shows power, as the smallest
effect detectable with 80 % power at its runs; a decided row shows none; a
rule that decides by excluding effects beyond a margin is named the
equivalence rule, with its margin. A row without its data says what is
missing. The rules (``RULES``) are printed in the report's notes section. A comparison is never pooled over
regimes or tunings (``slice``) nor over the positive-feedback variants.

Recipe options, ``[options.claims]``: ``survive`` (0.8), ``cascade_effect``
(0.10, the cascade rows' equivalence margin).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd

from colony_abm.report.analyses.effects import robots_total
from colony_abm.report.analyses.failure import regression_table
from colony_abm.report.base import Context, Section
from colony_abm.report.cascade import excess
from colony_abm.report.controls import extra_foragers, per_replicate
from colony_abm.report.data import MECHANISM, RECRUITED, SLICE, TUNING, ResultSet, once_per_runs
from colony_abm.report.format import format_p, p_equals
from colony_abm.report.verdicts import (
    DETECTABLE,
    INCONCLUSIVE,
    NOT_SUPPORTED,
    NOT_TESTED,
    SUPPORTED,
    decide,
    detectable_text,
    equivalence_rule,
    undecided_note,
)
from colony_abm.stats.bootstrap import bootstrap_ci
from colony_abm.stats.power import detectable, detectable_mean, one_proportion_power
from colony_abm.stats.proportions import wilson

__all__ = ["INCONCLUSIVE", "NOT_SUPPORTED", "NOT_TESTED", "SUPPORTED", "Claim", "Claims", "evaluate"]
NEGATIVE = "negative_feedback"
POSITIVE = ("positive_feedback", "positive_feedback_best_response")

RULES = {
    "survival": ("Negative feedback survives the loss of half the robots",
                 "Negative-feedback runs that recruited N/2 robots (or the nearest count above), per regime, "
                 "default tuning: survival fraction with its Wilson interval. Supported if the lower bound is "
                 ">= `survive`; not supported if the upper bound is below it. Inconclusive: the smallest "
                 "departure from `survive` detectable with 80 % power (arcsine approximation)."),
    "cascade": ("A positive-feedback variant cascades: more failures than negative feedback after removals",
                "Per slice (regime, tuning) and per positive variant, never pooled: runs that recruited at "
                "least one robot (foragers first when the experiment has that policy), pre-removal failures "
                "left out; the outcome is a coordination failure where failures are attributed, else any "
                "failure. Statistic: the excess P(outcome | positive) - P(outcome | negative) over all counts "
                "(balanced cells: the mean over counts), with Newcombe's paired score interval when runs are "
                "paired by common random numbers (test: exact McNemar), else his independent one (test: "
                "Fisher). Supported if the lower bound is > 0 (an excess); not supported by the equivalence "
                "rule (margin `cascade_effect`) if the upper bound is < `cascade_effect` (the data exclude "
                "an excess that large). Where theory excludes a "
                "cascade for the variant in that regime (`cascade_possible` false), the expected verdict is "
                "not supported; where it allows one, supported. The mechanism x count model (Firth's "
                "logistic regression of the outcome on positive, the centred count and their product) shows "
                "whether the excess grows with the count (a term whose estimate comes from separation is "
                "flagged, not printed as an effect). Inconclusive: the smallest excess detectable with 80 % "
                "power, McNemar's (Connor) or the two-proportion test's (arcsine)."),
    "hysteresis": ("More robots forage than the equilibrium predicts (hysteresis)",
                   "Negative feedback, per regime, default tuning: mean over runs of (time-mean n_active - "
                   "time-mean n*), percentile bootstrap interval. Supported if the lower bound is > 0; not "
                   "supported if the upper bound is <= 0. Inconclusive: the smallest gap detectable with 80 % "
                   "power, at the observed spread."),
    "compensation": ("After a removal the remaining robots forage more than they would have (negative "
                     "feedback compensates); under positive feedback, less",
                     "Absolute foragers against no-removal controls (colony_abm/report/controls.py): per "
                     "removal run, E = A - C (N - k) / N, with A its mean active robots after the removal "
                     "and C that of the count-0 run of the same mechanism, slice, choice and replicate over "
                     "the same window. Mean of the per-replicate means of E, percentile bootstrap over "
                     "replicates. Negative feedback: supported if the lower bound is > 0, not supported if "
                     "the upper bound is <= 0. A positive variant: supported if the upper bound is < 0, not "
                     "supported if the lower bound is >= 0. Inconclusive: the smallest |E| detectable with 80 % "
                     "power."),
    "capable": ("Heterogeneous robots: the capable (lower-cost) forage first",
                "Runs with a `cost_start_correlation` (Spearman correlation of a robot's cost with when it "
                "first foraged): mean with a bootstrap interval. Supported if the lower bound is > 0; not "
                "supported if the upper bound is <= 0. Inconclusive: the smallest mean detectable with 80 % "
                "power."),
}


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str
    statistic: str
    estimate: float
    interval: tuple[float, float]
    verdict: str
    evidence: str
    rule: str = ""
    detectable: float = float("nan")  # the smallest effect detectable with 80 % power at its runs
    reason: str = ""
    model: pd.DataFrame | None = None  # the cascade rows' mechanism x count model (Firth), term by term
    unit: str = ""  # of ``detectable``

    @property
    def shown_detectable(self) -> str:
        """The detectable column: a value only when the claim is undecided."""
        return detectable_text(self.verdict, self.detectable, self.unit)


def reason(result: str, interval: tuple[float, float], smallest: float, units: str, unit: str = "") -> str:
    """Why the verdict is what it is; an undecided one adds the smallest effect detectable with 80 % power."""
    lo, hi = interval
    if result == INCONCLUSIVE:
        return (f"the interval [{lo:.3f}, {hi:.3f}] decides neither way with {units}"
                + undecided_note(result, smallest, unit))
    return f"the interval [{lo:.3f}, {hi:.3f}] decides it ({units})"


def missing(claim: str, why: str, rule: str = "") -> Claim:
    """A claim the experiment cannot test (verdict ``not tested``), and why."""
    return Claim(claim, "-", np.nan, (np.nan, np.nan), NOT_TESTED, f"no data: {why}", rule, np.nan,
                 f"not tested: {why}")


def _label(text: str, slice_: str, twins: dict[str, list[str]] | None = None) -> str:
    same = (twins or {}).get(slice_)
    where = slice_ + (f"; the same runs as {', '.join(same)}" if same else "")
    return text if slice_ == "all" else f"{text} [{where}]"


def _once(runs: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, list[str]]]:
    """The runs with each slice whose runs are another's left out, and {kept slice: the slices it stands for}.

    A claim on the same runs is one claim: negative feedback's calibrated runs are its viable ones.
    """
    kept, same = once_per_runs(runs)
    twins: dict[str, list[str]] = {}
    for dropped, slice_ in same.items():
        twins.setdefault(slice_, []).append(dropped)
    return kept, twins


def _default_tuning(s: pd.DataFrame) -> pd.DataFrame:
    return s[s[TUNING] == "default"] if TUNING in s and (s[TUNING] == "default").any() else s


def survives_half(data: ResultSet, context: Context) -> list[Claim]:
    text, _ = RULES["survival"]
    threshold = context.option("claims", "survive", 0.8)
    s = _default_tuning(data.summary.assign(N=robots_total(data).to_numpy()))
    s, twins = _once(s[s[MECHANISM] == NEGATIVE])
    negative = s[s[RECRUITED] >= s["N"] / 2]
    if negative.empty:
        return [missing(text, "no negative-feedback runs that recruited half the robots",
                        "survival >= survive")]
    out = []
    for slice_, part in negative.groupby(SLICE):
        runs = part[part[RECRUITED] == part[RECRUITED].min()]  # exactly half, or the nearest level above
        k, total = int(runs["survived"].sum()), len(runs)
        lo, hi = wilson(k, total, context.level)
        result = decide(lo >= threshold, hi < threshold)
        smallest = detectable(lambda e, n=total: one_proportion_power(threshold, e, n, sides=2),
                              upper=1.0 - threshold)
        why = reason(result, (lo, hi), smallest, f"{total} runs")
        out.append(Claim(_label(text, slice_, twins), f"survival fraction at {int(runs[RECRUITED].iloc[0])} recruited "
                         f"(Wilson), threshold {threshold}", k / total, (lo, hi), result,
                         f"{k} of {total} runs survived; {why}", f"lower >= {threshold}; upper < {threshold}",
                         smallest, why))
    return out


def cascades(data: ResultSet, context: Context) -> list[Claim]:
    text, _ = RULES["cascade"]
    effect = context.option("claims", "cascade_effect", 0.10)
    s = data.summary
    variants = [v for v in POSITIVE if v in data.mechanisms]
    if not variants or NEGATIVE not in data.mechanisms:
        return [missing(text, "needs positive- and negative-feedback runs that recruited robots",
                        f"lower > 0; {equivalence_rule(effect)}: upper < {effect}")]
    out = []
    compared = {v: _once(s[s[MECHANISM].isin([v, NEGATIVE])]) for v in variants}
    for slice_, part in s.groupby(SLICE):
        for variant in variants:
            runs, twins = compared[variant]
            if slice_ in set(runs[SLICE]) or not part[MECHANISM].isin([variant, NEGATIVE]).any():
                out.append(_cascade_row(part, variant, slice_, effect, context, twins))
    return out


def _cascade_row(part: pd.DataFrame, variant: str, slice_: str, effect: float, context: Context,
                 twins: dict[str, list[str]] | None = None) -> Claim:
    claim = _label(f"{variant} cascades: more failures than negative feedback after removals", slice_, twins)
    rule = f"lower > 0; {equivalence_rule(effect)}: upper < {effect}"
    e = excess(part, variant, effect, context.level)
    if e is None:
        return missing(claim, f"no {variant} and negative-feedback runs that recruited robots here", rule)
    result = decide(e.lower > 0, e.upper < effect)
    units = f"{e.n_positive} vs {e.n_negative} runs" + (" (paired)" if e.paired else "")
    why = reason(result, (e.lower, e.upper), e.detectable, units)
    expected = {"allows": SUPPORTED, "excludes": NOT_SUPPORTED}.get(e.theory)
    evidence = [f"outcome {e.outcome}: {e.events_positive}/{e.n_positive} {variant} against "
                f"{e.events_negative}/{e.n_negative} negative feedback ({e.choices}; "
                f"{'McNemar' if e.paired else 'Fisher'} {p_equals(e.p_value)})"]
    if e.outcome == "coordination failure":
        shares = []
        for who, k, n in ((variant, e.events_positive, e.failures_positive),
                          ("negative feedback", e.events_negative, e.failures_negative)):
            lo, hi = wilson(k, n, context.level)
            shares.append(f"{who} {k}/{n}" + (f" [{lo:.2f}, {hi:.2f}]" if n else ""))
        evidence.append("failures attributed to coordination: " + ", ".join(shares))
    separated = e.model is not None and bool(e.model.table.get("separated", pd.Series(False)).any())
    if separated:
        evidence.append("Firth log-OR: from separation (one mechanism's runs all had the outcome or none did), "
                        "no finite effect")
    elif e.model is not None:
        t = e.model.table
        evidence.append("Firth log-OR at the mean count "
                        f"{t.loc['positive', 'coef']:+.2f} [{t.loc['positive', 'lower']:.2f}, "
                        f"{t.loc['positive', 'upper']:.2f}], p {format_p(t.loc['positive', 'p_value'])}")
        if "positive:count" in t.index:
            evidence.append(f"x count {t.loc['positive:count', 'coef']:+.2f} per robot, "
                            f"p {format_p(t.loc['positive:count', 'p_value'])}")
    if e.excluded_pre_removal:
        evidence.append(f"{e.excluded_pre_removal} pre-removal failures left out")
    if expected is not None:
        evidence.append(f"theory {e.theory} a cascade: expected {expected}, "
                        f"{'as found' if result == expected else 'found ' + result}")
    evidence.append(why)
    statistic = f"excess P({e.outcome}), {variant} - negative ({'paired ' if e.paired else ''}Newcombe)"
    terms = None if e.model is None else regression_table(e.model)
    return Claim(claim, statistic, e.excess, (e.lower, e.upper), result, "; ".join(evidence), rule, e.detectable,
                 why, terms)


def more_than_equilibrium(data: ResultSet, context: Context) -> list[Claim]:
    text, _ = RULES["hysteresis"]
    s = _default_tuning(data.summary)
    runs, twins = _once(s[s[MECHANISM] == NEGATIVE])
    if runs.empty or not {"mean_n_active", "mean_n_star"} <= set(s):
        return [missing(text, "no negative-feedback runs with n_active and n*", "lower > 0; upper <= 0")]
    out = []
    for i, (slice_, part) in enumerate(runs.groupby(SLICE)):
        gap = (part["mean_n_active"] - part["mean_n_star"]).dropna().to_numpy()
        if gap.size < 2:
            out.append(missing(_label(text, slice_, twins), "fewer than 2 runs with n*", "lower > 0; upper <= 0"))
            continue
        out.append(_mean_claim(_label(text, slice_, twins), "mean of time-mean n_active - n* (bootstrap)", gap,
                               " robots", context.seed + 11 + i, positive=True,
                               extra=f"{np.mean(gap > 0):.0%} of {gap.size} runs above n*"))
    return out


def _mean_claim(claim: str, statistic: str, values: np.ndarray, unit: str, seed: int,
                positive: bool, extra: str, units: str = "runs") -> Claim:
    """A claim on the sign of a mean: bootstrap interval; undecided, the smallest mean detectable at its spread."""
    est, lo, hi = bootstrap_ci((values,), np.mean, seed=seed)
    result = decide(lo > 0, hi <= 0) if positive else decide(hi < 0, lo >= 0)
    smallest = detectable_mean(float(np.std(values, ddof=1)), values.size)
    why = reason(result, (lo, hi), smallest, f"{values.size} {units}", unit)
    rule = "lower > 0; upper <= 0" if positive else "upper < 0; lower >= 0"
    return Claim(claim, statistic, est, (lo, hi), result, f"{extra}; {why}", rule, smallest, why, unit=unit)


def compensation(data: ResultSet, context: Context) -> list[Claim]:
    text, _ = RULES["compensation"]
    s = data.summary
    if "recruitment0_after_mean_n_active" not in s or NEGATIVE not in data.mechanisms:
        return [missing(text, "needs negative-feedback runs with recruitments", "lower > 0; upper <= 0")]
    if not (s[RECRUITED] == 0).any():
        return [missing(text, "no no-removal controls (runs with count 0)", "lower > 0; upper <= 0")]
    units = per_replicate(extra_foragers(s, robots_total(data)))
    once = {m: _once(s[s[MECHANISM] == m]) for m in (NEGATIVE, *POSITIVE)}
    out = []
    for i, ((slice_, mech), part) in enumerate(units.groupby([SLICE, MECHANISM])):
        if mech not in once or slice_ not in set(once[mech][0][SLICE]):
            continue  # not a feedback mechanism, or the same runs as another slice's
        twins = once[mech][1]
        claim = ("Negative feedback compensates: the remaining robots forage more than they would have"
                 if mech == NEGATIVE else f"{mech}: the remaining robots forage less than they would have")
        values = part["E"].dropna().to_numpy()
        if values.size < 2:
            out.append(missing(_label(claim, slice_, twins), "fewer than 2 replicates with a control",
                               "lower > 0; upper <= 0"))
            continue
        out.append(_mean_claim(_label(claim, slice_, twins), "extra foragers E = A - C (N - k)/N, mean per "
                               "replicate (bootstrap)", values, " robots", context.seed + 13 + i,
                               positive=mech == NEGATIVE,
                               extra=f"foragers lost outright A - C {part['lost'].mean():+.2f}",
                               units="replicates"))
    return out or [missing(text, "no negative or positive feedback runs with controls", "lower > 0; upper <= 0")]


def capable_first(data: ResultSet, context: Context) -> list[Claim]:
    text, _ = RULES["capable"]
    s = data.summary
    if "cost_start_correlation" not in s or s["cost_start_correlation"].notna().sum() < 2:
        return [missing(text, "no heterogeneous-cost runs (column cost_start_correlation)",
                        "lower > 0; upper <= 0")]
    rho = s["cost_start_correlation"].dropna().to_numpy()
    return [_mean_claim(text, "mean Spearman(cost, first start time) (bootstrap)", rho, "",
                        context.seed + 19, positive=True, extra=f"{rho.size} runs")]


CLAIMS: tuple[Callable[[ResultSet, Context], list[Claim]], ...] = (
    survives_half, cascades, more_than_equilibrium, compensation, capable_first)


def claims(data: ResultSet, context: Context) -> list[Claim]:
    """Every claim's rows."""
    return [row for claim in CLAIMS for row in claim(data, context)]


def table(rows: list[Claim]) -> pd.DataFrame:
    """The claims table: claim, statistic, estimate, interval, verdict, detectable (only where undecided),
    rule, evidence."""
    return pd.DataFrame([{
        "claim": c.claim, "statistic": c.statistic, "estimate": round(c.estimate, 4),
        "95% interval": "-" if np.isnan(c.interval[0]) else f"[{c.interval[0]:.4f}, {c.interval[1]:.4f}]",
        "verdict": c.verdict, DETECTABLE: c.shown_detectable, "rule": c.rule, "evidence": c.evidence}
        for c in rows])


def evaluate(data: ResultSet, context: Context) -> pd.DataFrame:
    """The claims table of ``data``."""
    return table(claims(data, context))


class Claims:
    """The paper's claims with verdicts computed from this experiment's data."""

    name: ClassVar[str] = "claims"
    title: ClassVar[str] = "The paper's claims, tested"

    def applies(self, data: ResultSet) -> bool:
        return "survived" in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        rows = claims(data, context)
        shown = table(rows)
        tables = [("Claims", shown)]
        models = [c.model.assign(claim=c.claim)[["claim", *c.model.columns]] for c in rows if c.model is not None]
        if models:
            tables.append(("The cascade rows' mechanism x count models: Firth's logistic regression of the outcome "
                           "on positive (0/1), the count recruited (centred) and their product",
                           pd.concat(models, ignore_index=True)))
        return Section(self.title, "Each verdict follows a rule stated in advance (section *Notes: the rules "
                       "of the claims*, at the end of this report): *supported* when the interval clears the "
                       "claim, *not supported* when it excludes it (the cascade rows by the equivalence rule, "
                       "margin `cascade_effect`), *inconclusive* otherwise, *not tested* where the experiment "
                       "has no data for it. Only an inconclusive row shows power: the smallest effect "
                       "detectable with 80 % power at its runs (a decided row shows none).",
                       tables, results={"table": shown, "claims": rows})
