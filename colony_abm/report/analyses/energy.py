"""Energy over time: mean system energy per mechanism with a 95 percent band, recruitment marked.

Runs are aligned on the common time grid: the times at which the recorder kept
a row (every step, or every k-th, and the horizon). A failed run's last row is
written at the instant of failure, which is off that grid when rows are
decimated; it is not a time point of its own. From its failure on, a failed
colony counts as 0 (its system energy is gone): the mean is over every run of
the mechanism at every time, so it neither drops to 0 at a time held by one
dying run nor jumps up when a weak run leaves the average.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, SLICE, ResultSet


def aligned(ts: pd.DataFrame, summary: pd.DataFrame, column: str = "system_energy") -> pd.DataFrame:
    """``column`` of every run on the common grid: rows are times, columns run keys; 0 after failure."""
    failed = summary.loc[~summary["survived"].astype(bool), ["key", "failure_time"]]
    last = ts.groupby("key")["t"].transform("max")
    final_of_failed = ts["key"].isin(failed["key"]) & (ts["t"] == last)
    kept = ts[~final_of_failed]
    grid = np.unique(kept["t"].to_numpy())
    keys = pd.unique(ts["key"])
    wide = kept.pivot_table(index="t", columns="key", values=column, aggfunc="first")
    wide = wide.reindex(index=grid, columns=keys)
    t_fail = failed.set_index("key")["failure_time"].reindex(keys).fillna(np.inf).to_numpy(dtype=np.float64)
    values = wide.ffill().to_numpy(dtype=np.float64, copy=True)
    values[grid[:, None] >= t_fail[None, :]] = 0.0
    return pd.DataFrame(values, index=grid, columns=keys)


def curve(wide: pd.DataFrame) -> pd.DataFrame:
    """Per grid time: mean over runs, the central 95 % of runs, and the fraction of runs alive."""
    values = wide.to_numpy(dtype=np.float64)
    return pd.DataFrame({"t": wide.index.to_numpy(), "mean": np.nanmean(values, axis=1),
                         "lo": np.nanquantile(values, 0.025, axis=1), "hi": np.nanquantile(values, 0.975, axis=1),
                         "alive": np.mean(values > 0, axis=1)})


class EnergyOverTime:
    """Mean system energy and the central 95% of runs, per mechanism (needs time series)."""

    name: ClassVar[str] = "energy"
    title: ClassVar[str] = "System energy over time"

    def applies(self, data: ResultSet) -> bool:
        return data.has_timeseries and "system_energy" in data.series

    def run(self, data: ResultSet, context: Context) -> Section:
        s = data.summary
        ts = data.series[data.series["key"].isin(s["key"])]
        slices = sorted(s[SLICE].unique())
        fig, axes = plt.subplots(len(slices), 1, figsize=(7.5, 4.0 * len(slices)), squeeze=False)
        rows, curves = [], {}
        for ax, slice_ in zip(axes[:, 0], slices, strict=True):
            for mech in data.mechanisms:
                runs = s[(s[MECHANISM] == mech) & (s[SLICE] == slice_)]
                part = ts[ts["key"].isin(runs["key"])]
                if part.empty:
                    continue
                c = curve(aligned(part, runs))
                curves[(slice_, mech)] = c
                colour = context.palette.get(mech)
                ax.plot(c["t"], c["mean"], color=colour, lw=1.5, label=mech)
                ax.fill_between(c["t"], c["lo"], c["hi"], color=colour, alpha=0.15)
                rows.append({**({} if slice_ == "all" else {SLICE: slice_}), "mechanism": mech,
                             "runs": part["key"].nunique(),
                             "time-mean system energy": round(float(c["mean"].mean()), 2),
                             "alive at the end": f"{c['alive'].iloc[-1]:.0%}"})
            for i, t in enumerate(self._recruit_times(data)):
                ax.axvline(t, color="#2e86c1", lw=1.2, ls="--", label="recruitment" if i == 0 else None)
            ax.axhline(0, color="black", lw=0.8)
            title = "System energy: mean and central 95% of runs"
            ax.set(xlabel="time (s)", ylabel="system energy J - Σ deficits (units)",
                   title=title if slice_ == "all" else f"{title}\n{slice_}")
            ax.legend(fontsize=8)
        fig.tight_layout()
        text = ("Runs are aligned on the recorder's common time grid. A failed colony counts as 0 from its "
                "failure on (it has no energy left), so each line is the mean over all runs of the mechanism "
                "at every time; a failed run's last row, written at the instant of failure, is not a time "
                "point of its own. Bands hold the central 95% of runs, failed ones included.")
        return Section(self.title, text, [("Time-mean system energy", pd.DataFrame(rows))],
                       [Figure("energy_over_time", fig, "System energy per mechanism (failed runs count as 0 "
                               "after failure); dashed: recruitment.")], results={"curves": curves})

    def _recruit_times(self, data: ResultSet) -> list[float]:
        col = "recruitment0_time"
        if col in data.summary:
            return sorted(float(t) for t in data.summary[col].dropna().unique())[:1]
        return []
