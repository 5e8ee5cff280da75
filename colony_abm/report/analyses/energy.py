"""Energy over time: mean system energy per mechanism with a 95 percent band, recruitment marked."""

from __future__ import annotations

from typing import ClassVar

import matplotlib.pyplot as plt
import numpy as np

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, ResultSet


class EnergyOverTime:
    """Mean system energy and the central 95% of runs, per mechanism (needs time series)."""

    name: ClassVar[str] = "energy"
    title: ClassVar[str] = "System energy over time"

    def applies(self, data: ResultSet) -> bool:
        return data.has_timeseries and "system_energy" in data.timeseries

    def run(self, data: ResultSet, context: Context) -> Section:
        ts = data.timeseries.merge(data.summary[["key", MECHANISM]], on="key", how="inner")
        fig, ax = plt.subplots(figsize=(7.5, 4.0))
        rows = []
        for mech in data.mechanisms:
            part = ts[ts[MECHANISM] == mech]
            if part.empty:
                continue
            g = part.groupby("t")["system_energy"]
            stats = g.agg(mean="mean", lo=lambda v: np.quantile(v, 0.025), hi=lambda v: np.quantile(v, 0.975),
                          alive="size")
            colour = context.palette.get(mech)
            ax.plot(stats.index, stats["mean"], color=colour, lw=1.5, label=mech)
            ax.fill_between(stats.index, stats["lo"], stats["hi"], color=colour, alpha=0.15)
            rows.append({"mechanism": mech, "runs": part["key"].nunique(),
                         "time-mean system energy": round(float(part["system_energy"].mean()), 2)})
        times = self._recruit_times(data)
        for i, t in enumerate(times):
            ax.axvline(t, color="#2e86c1", lw=1.2, ls="--", label="recruitment" if i == 0 else None)
        ax.axhline(0, color="black", lw=0.8)
        ax.set(xlabel="time (s)", ylabel="system energy J - Σ deficits (units)",
               title="System energy: mean and central 95% of runs")
        ax.legend(fontsize=8)
        import pandas as pd

        return Section(self.title, "Lines are means over the runs still alive at each time; bands hold "
                       "the central 95% of those runs.", [("Time-mean system energy", pd.DataFrame(rows))],
                       [Figure("energy_over_time", fig, "System energy per mechanism; dashed: recruitment.")])

    def _recruit_times(self, data: ResultSet) -> list[float]:
        col = "recruitment0_time"
        if col in data.summary:
            return sorted(float(t) for t in data.summary[col].dropna().unique())[:1]
        return []
