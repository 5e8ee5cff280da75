"""Effort as well as survival: robot-seconds spent foraging, robot energy per unit delivered.

Per run, ``forage_robot_seconds`` (robots in Forage or Return, integrated over
the run) and ``effort_per_energy`` (robot energy spent / energy delivered).
A mechanism that survives by keeping many robots busy pays for it here.
Never pooled over tunings: a tuning is a different colony. The figure has a
panel per (tuning, regime), a colour per mechanism and a marker per number
removed, its legends outside the axes (object-oriented Matplotlib).
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from colony_abm.report.analyses.regime import REGIME, with_regime
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, RECRUITED, TUNING, ResultSet, distinct_runs
from colony_abm.stats.proportions import wilson

AFTER = "recruitment0_after_forage_robot_seconds"


def effort_table(summary: pd.DataFrame, by: list[str], level: float = 0.95) -> pd.DataFrame:
    """Runs, survival fraction (Wilson), mean foraging robot-seconds and effort per energy per group."""
    columns = {"forage_robot_seconds": "mean", "effort_per_energy": "mean", "energy_delivered": "mean"}
    if AFTER in summary:
        columns[AFTER] = "mean"
    groups = summary.groupby(by)
    out = groups.agg(runs=("survived", "size"), survived=("survived", "sum"),
                     **{c: (c, how) for c, how in columns.items()}).reset_index()
    out["survival"] = out["survived"] / out["runs"]
    bounds = [wilson(int(s), int(n), level) for s, n in zip(out["survived"], out["runs"], strict=True)]
    out["survival lower"], out["survival upper"] = zip(*bounds, strict=True) if bounds else ((), ())
    return out


class Effort:
    """Foraging effort per mechanism, and survival against it."""

    name: ClassVar[str] = "effort"
    title: ClassVar[str] = "Effort: foraging robot-seconds and energy spent per energy delivered"

    def applies(self, data: ResultSet) -> bool:
        return "forage_robot_seconds" in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        summary, source = with_regime(distinct_runs(data.summary), context.option(self.name, "parameter", None))
        groups = ([REGIME] if source else []) + ([TUNING] if TUNING in summary else [])
        pooled = effort_table(summary, [MECHANISM, *groups], context.level)
        cells = effort_table(summary, [MECHANISM, *groups, RECRUITED], context.level)
        section = Section(self.title, results={"pooled": pooled, "cells": cells})
        section.text = (
            "Foraging robot-seconds: robots in Forage or Return, integrated over the run (from the "
            "state-change events, exact). Effort per energy: robot energy spent moving (0.01 per metre "
            "in `paper`, idle robots pushed aside included) per unit of energy delivered (NaN for a run "
            "that delivered nothing, left out of the means). A failed run's effort stops at its failure."
            + (f" Split by regime (`{source}`)." if source else ""))
        section.tables.append(("Effort and survival per mechanism" + (" and regime" if source else "")
                               + (" and tuning" if TUNING in summary else "") + ", each run once", pooled.round(3)))
        section.figures.append(self._plot(cells, data, context))
        return section

    def _plot(self, cells: pd.DataFrame, data: ResultSet, context: Context) -> Figure:
        rows = sorted(cells[TUNING].unique(), key=str) if TUNING in cells else [None]
        cols = sorted(cells[REGIME].unique(), key=str) if REGIME in cells else [None]
        counts = sorted(int(k) for k in cells[RECRUITED].unique())
        markers = dict(zip(counts, "osD^vP*X" * (len(counts) // 8 + 1), strict=False))
        fig = matplotlib.figure.Figure(figsize=(3.4 * len(cols) + 2.6, 2.8 * len(rows) + 0.6), layout="constrained")
        axes = fig.subplots(len(rows), len(cols), sharex=True, sharey=True, squeeze=False)
        for (i, tuning), (j, regime) in ((r, c) for r in enumerate(rows) for c in enumerate(cols)):
            ax = axes[i][j]
            mask = pd.Series(True, index=cells.index)
            if tuning is not None:
                mask &= cells[TUNING] == tuning
            if regime is not None:
                mask &= cells[REGIME] == regime
            panel = cells[mask]
            for mech in data.mechanisms:
                for k, point in panel[panel[MECHANISM] == mech].groupby(RECRUITED):
                    err = np.maximum(0.0, [point["survival"] - point["survival lower"],
                                           point["survival upper"] - point["survival"]])
                    ax.errorbar(point["forage_robot_seconds"], point["survival"], yerr=err,
                                marker=markers[int(k)], ms=4, lw=0, elinewidth=0.8, capsize=2,
                                color=context.palette.get(mech))
            where = ", ".join(str(v) for v in (regime, tuning) if v is not None)
            if where:
                ax.set_title(where, fontsize=9)
            ax.set_ylim(-0.03, 1.03)
            if i == len(rows) - 1:
                ax.set_xlabel("mean foraging robot-seconds per run")
            if j == 0:
                ax.set_ylabel("survival fraction")
        colour = [Line2D([], [], color=context.palette.get(m), marker="o", lw=0) for m in data.mechanisms]
        marker = [Line2D([], [], color="0.3", marker=markers[k], lw=0) for k in counts]
        fig.legend(colour, list(data.mechanisms), loc="outside right upper", frameon=False, fontsize=7,
                   title="mechanism", title_fontsize=7)
        fig.legend(marker, [str(k) for k in counts], loc="outside right lower", frameon=False, fontsize=7,
                   title="removed", title_fontsize=7)
        return Figure("effort_survival", fig,
                      "Survival fraction (Wilson 95%) against mean foraging robot-seconds, a panel per regime "
                      "(and tuning), one point per mechanism (colour) and number of robots removed (marker).")
