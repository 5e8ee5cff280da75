"""Robots active against the equilibrium n*: the size and distribution of the gap (hysteresis)."""

from __future__ import annotations

from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
import seaborn as sns

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, ResultSet
from colony_abm.stats.bootstrap import bootstrap_ci


def gaps(summary: pd.DataFrame) -> pd.Series:
    """Per run: time-mean active robots minus time-mean n*."""
    return summary["mean_n_active"] - summary["mean_n_star"]


class Hysteresis:
    """The gap n_active - n* per run, its mean with a bootstrap interval, per mechanism."""

    name: ClassVar[str] = "hysteresis"
    title: ClassVar[str] = "Robots active against the equilibrium n* (hysteresis)"

    def applies(self, data: ResultSet) -> bool:
        s = data.summary
        return {"mean_n_active", "mean_n_star"} <= set(s) and s["mean_n_star"].notna().any()

    def run(self, data: ResultSet, context: Context) -> Section:
        s = data.summary.assign(gap=gaps(data.summary)).dropna(subset=["gap"])
        rows = []
        for i, mech in enumerate(data.mechanisms):
            g = s.loc[s[MECHANISM] == mech, "gap"].to_numpy()
            if g.size == 0:
                continue
            est, lo, hi = bootstrap_ci((g,), np.mean, seed=context.seed + i)
            rows.append({"mechanism": mech, "runs": g.size, "mean gap": round(est, 3),
                         "bootstrap 95%": f"[{lo:.3f}, {hi:.3f}]", "runs with gap > 0": f"{np.mean(g > 0):.1%}"})
        fig = matplotlib.figure.Figure(figsize=(7.5, 3.8))
        ax = fig.subplots()
        order = [m for m in data.mechanisms if m in set(s[MECHANISM])]
        sns.violinplot(data=s, x=MECHANISM, y="gap", hue=MECHANISM, order=order, palette=context.palette,
                       ax=ax, cut=0, inner="quartile", legend=False)
        ax.axhline(0, color="black", lw=0.8)
        ax.set(xlabel="", ylabel="mean n_active - mean n* (robots)", title="The hysteresis gap per run")
        ax.tick_params(axis="x", rotation=20, labelsize=8)
        fig.tight_layout()
        return Section(self.title, "A positive gap means more robots forage than the equilibrium predicts: "
                       "a forager cannot stop before it delivers.", [("Gap per mechanism", pd.DataFrame(rows))],
                       [Figure("hysteresis_gap", fig, "Distribution over runs of the time-mean gap.")],
                       results={"rows": rows})
