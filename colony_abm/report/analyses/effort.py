"""Effort as well as survival: robot-seconds spent foraging, robot energy per unit delivered.

Per run, ``forage_robot_seconds`` (robots in Forage or Return, integrated over
the run) and ``effort_per_energy`` (robot energy spent / energy delivered).
A mechanism that survives by keeping many robots busy pays for it here.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from colony_abm.report.analyses.regime import REGIME, with_regime
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, RECRUITED, ResultSet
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
        summary, source = with_regime(data.summary, context.option(self.name, "parameter", None))
        groups = [REGIME] if source else []
        pooled = effort_table(summary, [MECHANISM, *groups], context.level)
        cells = effort_table(summary, [MECHANISM, *groups, RECRUITED], context.level)
        section = Section(self.title, results={"pooled": pooled, "cells": cells})
        section.text = (
            "Foraging robot-seconds: robots in Forage or Return, integrated over the run (from the "
            "state-change events, exact). Effort per energy: robot energy spent moving (0.01 per metre "
            "in `paper`, idle robots pushed aside included) per unit of energy delivered (NaN for a run "
            "that delivered nothing, left out of the means). A failed run's effort stops at its failure."
            + (f" Split by regime (`{source}`)." if source else ""))
        section.tables.append(("Effort and survival per mechanism" + (" and regime" if source else ""),
                               pooled.round(3)))
        section.figures.append(self._plot(cells, data, context, bool(source)))
        return section

    def _plot(self, cells: pd.DataFrame, data: ResultSet, context: Context, by_regime: bool) -> Figure:
        fig, ax = plt.subplots(figsize=(7.8, 4.4), layout="constrained")
        markers = "osD^vP*X"
        for mech in data.mechanisms:
            part = cells[cells[MECHANISM] == mech]
            regimes = sorted(part[REGIME].unique(), key=str) if by_regime else [None]
            for i, regime in enumerate(regimes):
                rows = part if regime is None else part[part[REGIME] == regime]
                rows = rows.sort_values("forage_robot_seconds")
                err = np.maximum(0.0, [rows["survival"] - rows["survival lower"],
                                       rows["survival upper"] - rows["survival"]])
                ax.errorbar(rows["forage_robot_seconds"], rows["survival"], yerr=err, marker=markers[i % 8],
                            ms=4, lw=0, elinewidth=0.8, capsize=2, color=context.palette.get(mech),
                            label=mech if regime is None else f"{mech}, {regime}")
        ax.set(xlabel="mean foraging robot-seconds per run", ylabel="survival fraction", ylim=(-0.03, 1.03))
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
        return Figure("effort_survival", fig,
                      "Survival fraction (Wilson 95%) against mean foraging robot-seconds, one point per "
                      "mechanism, regime and number of robots recruited.")
