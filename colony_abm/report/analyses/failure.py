"""Failure probability against the number of robots recruited, with Wilson intervals and tests.

The mechanism effect is estimated by a binomial (logistic) regression of
failure on mechanism (negative feedback as reference), the number recruited
and the choice policy; and, design point by design point, by Fisher's exact
test of each mechanism against negative feedback, Holm-adjusted over all
those comparisons.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, ResultSet
from colony_abm.stats.proportions import fisher_exact, holm, wilson
from colony_abm.stats.regression import logistic

REFERENCE = "negative_feedback"


def failure_table(summary: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Runs, failures, failure probability and its Wilson interval per (mechanism, choice, recruited)."""
    groups = summary.assign(failed=~summary["survived"]).groupby([MECHANISM, CHOICE, RECRUITED])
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
        section.tables.append(("Failure probability [Wilson 95%] per design point; columns: robots recruited",
                               pivot(table)))
        text = ["Each point is the fraction of colonies that failed, with its Wilson score interval."]
        fit = self._regression(data.summary)
        if fit is not None:
            section.tables.append(("Logistic regression of failure (log-odds; reference: negative feedback, "
                                   "random choice)", fit.table.round(4).reset_index(names="term")))
            section.results["regression"] = fit
            if fit.separated:
                text.append("Some groups failed always or never (separation): the regression's estimates "
                            "for those terms are unbounded, so rely on the exact tests below.")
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
        fig, axes = plt.subplots(1, len(choices), figsize=(4.6 * len(choices), 3.8), squeeze=False,
                                 sharey=True)
        for ax, choice in zip(axes[0], choices, strict=True):
            for mech in data.mechanisms:
                part = table[(table[MECHANISM] == mech) & (table[CHOICE] == choice)].sort_values(RECRUITED)
                if part.empty:
                    continue
                colour = context.palette.get(mech)
                ax.errorbar(part[RECRUITED], part["p_fail"],
                            yerr=np.maximum(0.0, [part["p_fail"] - part["lower"], part["upper"] - part["p_fail"]]),
                            marker="o", ms=4, capsize=2, lw=1.3, color=colour, label=mech)
            ax.set(title=f"choice: {choice}", xlabel="robots recruited", ylim=(-0.03, 1.03))
        axes[0, 0].set_ylabel("P(colony fails)")
        axes[0, -1].legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        return Figure("failure_probability", fig,
                      f"Failure probability with {context.level:.0%} Wilson intervals.")

    def _regression(self, summary: pd.DataFrame):
        grouped = summary.assign(failed=~summary["survived"]).groupby([MECHANISM, CHOICE, RECRUITED])["failed"]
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
        if agg[RECRUITED].nunique() > 1:
            design["recruited"] = agg[RECRUITED].astype(float)
        return logistic(design, agg["sum"].to_numpy(), agg["size"].to_numpy())

    def _exact_tests(self, table: pd.DataFrame) -> pd.DataFrame | None:
        if REFERENCE not in set(table[MECHANISM]):
            return None
        ref = table[table[MECHANISM] == REFERENCE].set_index([CHOICE, RECRUITED])
        rows = []
        for _, row in table[table[MECHANISM] != REFERENCE].iterrows():
            key = (row[CHOICE], row[RECRUITED])
            if key not in ref.index:
                continue
            r = ref.loc[key]
            p = fisher_exact(int(row["failures"]), int(row["runs"]), int(r["failures"]), int(r["runs"]))
            rows.append({MECHANISM: row[MECHANISM], CHOICE: key[0], RECRUITED: key[1],
                         "P(fail)": row["p_fail"], "P(fail) reference": r["p_fail"],
                         "difference": row["p_fail"] - r["p_fail"], "p": p})
        if not rows:
            return None
        out = pd.DataFrame(rows)
        out["p (Holm)"] = holm(out["p"].tolist())
        return out.round({"P(fail)": 3, "P(fail) reference": 3, "difference": 3})


def pivot(table: pd.DataFrame) -> pd.DataFrame:
    """One row per (mechanism, choice), one column per number recruited: "p [lower, upper]" (runs)."""
    cells = table.assign(cell=[f"{p:.2f} [{lo:.2f}, {hi:.2f}]" for p, lo, hi in
                               zip(table["p_fail"], table["lower"], table["upper"], strict=True)])
    wide = cells.pivot_table(index=[MECHANISM, CHOICE], columns=RECRUITED, values="cell", aggfunc="first")
    runs = table.groupby([MECHANISM, CHOICE])["runs"].min().rename("runs per cell")
    return wide.join(runs).reset_index().rename(columns=str)


def monotone_increase(part: pd.DataFrame) -> float:
    """Spearman-free trend: the slope of P(fail) on recruited (least squares), for summaries."""
    if part[RECRUITED].nunique() < 2:
        return np.nan
    return float(np.polyfit(part[RECRUITED], part["p_fail"], 1)[0])
