"""A main-effect section for every factor of the experiment, whatever it is called.

A factor the other analyses do not know (gamma in a user's Sobol sweep, the
arena's radius) is not pooled over in silence: each factor with at least two
levels gets a section of its own, with the failure probability per level
(Wilson interval) and the mean outcomes per level, and a figure. A numeric
factor with more than ``MAX_LEVELS`` distinct values is binned into
``BINS`` quantile bins. Each level pools the runs of the other factors: in a
grid they are balanced across levels, in a sampled design (LHS, Sobol)
approximately so.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, STRATA, ResultSet
from colony_abm.stats.proportions import wilson

MAX_LEVELS, BINS = 8, 6
OUTCOMES = ("mean_system_energy", "mean_n_active", "deliveries", "forage_robot_seconds", "effort_per_energy")


def label(outcome: str) -> str:
    """A summary column as a table heading: "mean_system_energy" -> "mean system energy"."""
    text = outcome.replace("_", " ")
    return text if text.startswith("mean ") else f"mean {text}"


def factors(data: ResultSet) -> list[str]:
    """The experiment's factors (and regime, tuning) with at least two levels in the summary."""
    names = list(data.manifest.get("factors", [])) + [c for c in STRATA if c in data.summary]
    column = {"mechanism.name": MECHANISM}
    out = []
    for name in names:
        col = column.get(name, name)
        if col in data.summary and data.summary[col].nunique() > 1 and col not in out:
            out.append(col)
    return out


def levels(column: pd.Series) -> tuple[pd.Series, bool]:
    """Each run's level of a factor (quantile bins for a numeric factor with many values), and binned?"""
    if pd.api.types.is_numeric_dtype(column) and column.nunique() > MAX_LEVELS:
        return pd.qcut(column, BINS, duplicates="drop").astype(str), True
    return column.astype(str) if column.dtype == object else column, False


def main_effect(summary: pd.DataFrame, factor: str, level: float = 0.95) -> tuple[pd.DataFrame, bool]:
    """Per level of ``factor``: runs, failures, P(fail) with its Wilson interval, mean outcomes."""
    lv, binned = levels(summary[factor])
    frame = summary.assign(level=lv.to_numpy(), failed=~summary["survived"])
    groups = frame.groupby("level", sort=not binned, observed=True)
    out = groups["failed"].agg(runs="size", failures="sum").reset_index()
    if binned:
        order = frame.groupby("level", observed=True)[factor].min().sort_values().index
        out = out.set_index("level").loc[order].reset_index()
    out["P(fail)"] = out["failures"] / out["runs"]
    bounds = [wilson(int(f), int(n), level) for f, n in zip(out["failures"], out["runs"], strict=True)]
    out["Wilson 95%"] = [f"[{lo:.3f}, {hi:.3f}]" for lo, hi in bounds]
    out["lower"], out["upper"] = [b[0] for b in bounds], [b[1] for b in bounds]
    for outcome in OUTCOMES:
        if outcome in frame:
            means = frame.groupby("level", observed=True)[outcome].mean()
            out[label(outcome)] = out["level"].map(means).round(3)
    return out.rename(columns={"level": factor}), binned


class MainEffects:
    """One section per factor: P(fail) and mean outcomes per level, with a figure."""

    name: ClassVar[str] = "factors"
    title: ClassVar[str] = "Main effect of"

    def applies(self, data: ResultSet) -> bool:
        return "survived" in data.summary and bool(factors(data))

    def run(self, data: ResultSet, context: Context) -> list[Section]:
        return [self._section(data, factor, context) for factor in factors(data)]

    def _section(self, data: ResultSet, factor: str, context: Context) -> Section:
        table, binned = main_effect(data.summary, factor, context.level)
        fig = matplotlib.figure.Figure(figsize=(10, 3.6))
        axes = fig.subplots(1, 2)
        x = np.arange(len(table))
        p = table["P(fail)"].to_numpy()
        axes[0].errorbar(x, p, yerr=np.maximum(0.0, [p - table["lower"], table["upper"] - p]), marker="o",
                         capsize=3, color="#1f4e79")
        axes[0].set(ylabel="P(colony fails)", title=f"P(fail) by {factor}")
        outcome = next((label(c) for c in OUTCOMES if label(c) in table), None)
        if outcome is not None:
            axes[1].plot(x, table[outcome], marker="o", color="#b03a2e")
            axes[1].set(ylabel=outcome, title=f"{outcome} by {factor}")
        else:
            axes[1].axis("off")
        for ax in axes:
            ax.set_xticks(x, table[factor].astype(str), rotation=30 if len(table) > 4 else 0, ha="right",
                          fontsize=8)
            ax.set_xlabel(factor + (" (quantile bins)" if binned else ""))
        fig.tight_layout()
        text = (f"Runs grouped by `{factor}`" + (f", in {len(table)} quantile bins" if binned else "")
                + ", the other factors pooled (balanced across levels in a grid, approximately in a sampled "
                "design). Intervals are Wilson score intervals.")
        slug = "".join(ch if ch.isalnum() else "_" for ch in factor)
        return Section(f"{self.title} {factor}", text,
                       [(f"P(fail) and mean outcomes by {factor}", table.drop(columns=["lower", "upper"]))],
                       [Figure(f"main_effect_{slug}", fig, f"Failure probability and {outcome or 'outcomes'} "
                               f"by {factor}.")], results={"table": table})
