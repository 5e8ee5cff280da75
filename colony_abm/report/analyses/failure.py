"""Failure probability against the number of robots recruited, with Wilson intervals and tests.

The mechanism effect is estimated by a binomial (logistic) regression of
failure on mechanism (negative feedback as reference), the number recruited
and the choice policy, fitted by Firth's penalised likelihood
(:mod:`colony_abm.stats.firth`) always: cells where a mechanism never (or
always) fails are common here, where maximum likelihood has no finite estimate
and used to print a standard error of 0; with many runs per cell Firth's
estimate is the maximum likelihood one to within its O(1/n) bias correction, so
one method serves both. Intervals are profile penalised likelihood intervals
and p-values penalised likelihood ratio tests; and, design point by design point, by Fisher's exact
test of each mechanism against negative feedback, Holm-adjusted over all
those comparisons.
"""

from __future__ import annotations

import itertools
from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
from matplotlib.artist import Artist

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, SLICE, ResultSet, shown_once
from colony_abm.report.separation import separated_terms
from colony_abm.stats.firth import firth_logistic
from colony_abm.stats.proportions import fisher_exact, holm, wilson

REFERENCE = "negative_feedback"


def failure_table(summary: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Runs, failures, failure probability and its Wilson interval per (slice, mechanism, choice, recruited)."""
    if SLICE not in summary:
        summary = summary.assign(**{SLICE: "all"})
    groups = summary.assign(failed=~summary["survived"]).groupby([SLICE, MECHANISM, CHOICE, RECRUITED])
    out = groups["failed"].agg(runs="size", failures="sum").reset_index()
    out["p_fail"] = out["failures"] / out["runs"]
    bounds = [wilson(int(f), int(n), level) for f, n in zip(out["failures"], out["runs"], strict=True)]
    out["lower"], out["upper"] = zip(*bounds, strict=True) if bounds else ((), ())
    return out


class FailureProbability:
    """P(failure) per mechanism, policy and number recruited; regression and exact tests."""

    name: ClassVar[str] = "failure"
    title: ClassVar[str] = "Failure probability against robots recruited"

    def applies(self, data: ResultSet) -> bool:
        return "survived" in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        table = failure_table(data.summary, context.level)
        section = Section(self.title, results={"table": table})
        section.figures.append(self._plot(table, data, context))
        once, repeated = shown_once(table, data.summary)
        section.tables.append(("Failure probability [Wilson 95%] per design point; columns: robots recruited."
                               + repeated, pivot(once)))
        text = ["Each point is the fraction of colonies that failed, with its Wilson score interval."]
        fit = self._regression(data.summary)
        if fit is not None:
            s = data.summary
            first = sorted(s[MECHANISM].unique(), key=lambda n: (n != REFERENCE, n))[0]
            reference = [first, f"choice {sorted(s[CHOICE].unique(), key=lambda c: (c != 'random', c))[0]}"]
            if s[SLICE].nunique() > 1:
                reference.append(sorted(s[SLICE].unique())[0])
            section.tables.append((f"Logistic regression of failure, Firth-penalised (log-odds; reference: "
                                   f"{', '.join(reference)}; profile 95% intervals, penalised likelihood ratio p)",
                                   regression_table(fit)))
            section.results["regression"] = fit
            text.append("The regression is Firth's penalised logistic regression: its estimates stay finite "
                        "where a mechanism never or always failed (separation), and no standard error is 0.")
        exact = self._exact_tests(table)
        if exact is not None and len(exact):
            significant = exact[exact["p (Holm)"] < 0.05].sort_values("p (Holm)")
            section.tables.append((f"Design points where a mechanism differs from negative feedback "
                                   f"(Fisher's exact test, Holm-adjusted p < 0.05): {len(significant)} of "
                                   f"{len(exact)}", significant.head(40)))
            section.results["exact"] = exact
            text.append(f"Multiple comparisons: Holm's step-down correction over all {len(exact)} "
                        "mechanism-versus-reference comparisons controls the family-wise error at 5%.")
        section.text = " ".join(text)
        return section

    def _plot(self, table: pd.DataFrame, data: ResultSet, context: Context) -> Figure:
        choices = sorted(table[CHOICE].unique())
        slices = sorted(table[SLICE].unique())
        fig = matplotlib.figure.Figure(figsize=(3.6 * len(choices) + 2.6, 2.6 * len(slices) + 0.6),
                                       layout="constrained")
        axes = fig.subplots(len(slices), len(choices), squeeze=False, sharex=True, sharey=True)
        handles: dict[str, Artist] = {}
        for (row, slice_), (col, choice) in itertools.product(enumerate(slices), enumerate(choices)):
            ax = axes[row, col]
            for i, mech in enumerate(data.mechanisms):
                part = table[(table[MECHANISM] == mech) & (table[CHOICE] == choice)
                             & (table[SLICE] == slice_)].sort_values(RECRUITED)
                if part.empty:
                    continue
                colour = context.palette.get(mech)
                dodge = 0.12 * (i - (len(data.mechanisms) - 1) / 2)  # intervals side by side, not on top
                drawn = ax.errorbar(part[RECRUITED] + dodge, part["p_fail"],
                                    yerr=np.maximum(0.0, [part["p_fail"] - part["lower"],
                                                          part["upper"] - part["p_fail"]]),
                                    marker="o", ms=4, capsize=2, lw=1.3, color=colour, label=mech)
                handles.setdefault(mech, drawn)
            label = "" if slice_ == "all" else slice_.replace("regime=", "").replace("tuning=", "") + ", "
            ax.set_title(f"{label}{choice.replace('_', ' ')}", fontsize=8)
            ax.set_ylim(-0.03, 1.03)
            if row == len(slices) - 1:
                ax.set_xlabel("robots recruited")
            if col == 0:
                ax.set_ylabel("P(colony fails)")
        fig.legend(list(handles.values()), list(handles), loc="outside right center", frameon=False, fontsize=8)
        return Figure("failure_probability", fig,
                      f"Failure probability with {context.level:.0%} Wilson intervals, a panel per slice and choice "
                      "(mechanisms drawn a little apart at each count).")

    def _regression(self, summary: pd.DataFrame):
        grouped = summary.assign(failed=~summary["survived"]).groupby([SLICE, MECHANISM, CHOICE, RECRUITED])["failed"]
        agg = grouped.agg(["sum", "size"]).reset_index()
        if agg["sum"].sum() == 0 or agg["sum"].sum() == agg["size"].sum():
            return None
        design = pd.DataFrame({"intercept": 1.0}, index=agg.index)
        mechs = sorted(agg[MECHANISM].unique(), key=lambda n: (n != REFERENCE, n))
        for mech in mechs[1:]:
            design[f"mechanism={mech}"] = (agg[MECHANISM] == mech).astype(float)
        choices = sorted(agg[CHOICE].unique(), key=lambda c: (c != "random", c))
        for choice in choices[1:]:
            design[f"choice={choice}"] = (agg[CHOICE] == choice).astype(float)
        for slice_ in sorted(agg[SLICE].unique())[1:]:
            design[slice_] = (agg[SLICE] == slice_).astype(float)
        if agg[RECRUITED].nunique() > 1:
            design["recruited"] = agg[RECRUITED].astype(float)
        fit = firth_logistic(design, agg["sum"].to_numpy(), agg["size"].to_numpy())
        if fit is not None:
            fit.table["separated"] = [term in separated_terms(design, agg["sum"], agg["size"])
                                      for term in fit.table.index]
        return fit

    def _exact_tests(self, table: pd.DataFrame) -> pd.DataFrame | None:
        if REFERENCE not in set(table[MECHANISM]):
            return None
        ref = table[table[MECHANISM] == REFERENCE].set_index([SLICE, CHOICE, RECRUITED])
        rows = []
        for _, row in table[table[MECHANISM] != REFERENCE].iterrows():
            key = (row[SLICE], row[CHOICE], row[RECRUITED])
            if key not in ref.index:
                continue
            r = ref.loc[key]
            p = fisher_exact(int(row["failures"]), int(row["runs"]), int(r["failures"]), int(r["runs"]))
            rows.append({SLICE: key[0], MECHANISM: row[MECHANISM], CHOICE: key[1], RECRUITED: key[2],
                         "P(fail)": row["p_fail"], "P(fail) reference": r["p_fail"],
                         "difference": row["p_fail"] - r["p_fail"], "p": p})
        if not rows:
            return None
        out = pd.DataFrame(rows)
        out["p (Holm)"] = holm(out["p"].tolist())
        return out.round({"P(fail)": 3, "P(fail) reference": 3, "difference": 3})


def regression_table(fit) -> pd.DataFrame:
    """A Firth fit as a table: term, coefficient, its standard error, interval and p-value; a term whose
    estimate comes from separation is flagged, its coefficient not printed as an effect."""
    t = fit.table
    separated = t["separated"].to_numpy(bool) if "separated" in t else np.zeros(len(t), bool)
    flag = "separation: every run of this term's rows failed or survived; no finite effect"
    return pd.DataFrame({"term": t.index,
                         "coef": [flag if s else f"{c:.4g}" for s, c in zip(separated, t["coef"], strict=True)],
                         "se": t["se"].round(4).to_numpy(),
                         "95% interval": ["-" if s else f"[{lo:.3f}, {hi:.3f}]"
                                          for s, lo, hi in zip(separated, t["lower"], t["upper"], strict=True)],
                         "p": t["p_value"].to_numpy()})


def pivot(table: pd.DataFrame) -> pd.DataFrame:
    """One row per (mechanism, choice), one column per number recruited: "p [lower, upper]" (runs)."""
    cells = table.assign(cell=[f"{p:.2f} [{lo:.2f}, {hi:.2f}]" for p, lo, hi in
                               zip(table["p_fail"], table["lower"], table["upper"], strict=True)])
    wide = cells.pivot_table(index=[SLICE, MECHANISM, CHOICE], columns=RECRUITED, values="cell", aggfunc="first")
    runs = table.groupby([SLICE, MECHANISM, CHOICE])["runs"].min().rename("runs per cell")
    out = wide.join(runs).reset_index().rename(columns=str)
    return out.drop(columns=SLICE) if table[SLICE].nunique() == 1 else out
