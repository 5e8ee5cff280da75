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

import matplotlib.figure
import numpy as np
import pandas as pd
from matplotlib.artist import Artist

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, SLICE, ResultSet, distinct_runs, shown_once
from colony_abm.report.series import StoredSeries, by_group, matching


def aligned(ts: pd.DataFrame, summary: pd.DataFrame, column: str = "system_energy") -> pd.DataFrame:
    """``column`` of every run on the common grid: rows are times, columns run keys (in their order in
    ``ts``); forward-filled, 0 after failure.

    A failed run's last row (its failure instant, off the grid) is left out; of several rows at one
    (time, run), the first that is not NaN counts.
    """
    failed = summary.loc[~summary["survived"].astype(bool), ["key", "failure_time"]]
    codes, keys = pd.factorize(ts["key"], sort=False)
    t = ts["t"].to_numpy(dtype=np.float64)
    last = np.full(len(keys), -np.inf)
    np.maximum.at(last, codes, t)
    kept = ~(ts["key"].isin(failed["key"]).to_numpy() & (t == last[codes]))
    grid = np.unique(t[kept])
    value = ts[column].to_numpy(dtype=np.float64)
    given = kept & ~np.isnan(value)
    values = np.full((len(grid), len(keys)), np.nan)
    rows, cols = np.searchsorted(grid, t[given]), codes[given]
    values[rows[::-1], cols[::-1]] = value[given][::-1]  # the first row of a (time, run) written last
    filled = np.maximum.accumulate(np.where(np.isnan(values), 0, np.arange(len(grid))[:, None]), axis=0)
    values = values[filled, np.arange(len(keys))[None, :]]  # forward fill down each run's column
    keys = pd.Index(keys)
    t_fail = failed.set_index("key")["failure_time"].reindex(keys).fillna(np.inf).to_numpy(dtype=np.float64)
    values[grid[:, None] >= t_fail[None, :]] = 0.0
    return pd.DataFrame(values, index=grid, columns=keys)


def cell_groups(summary: pd.DataFrame, slices: list[str], counts: list[int],
                mechanisms: list[str]) -> dict[tuple[str, str, int, str], pd.DataFrame]:
    """{(slice, mechanism, count, choice): its runs' summary rows}, in the figure's order; with nobody
    removed the choices are one cell, each run once, as choice "none"."""
    out = {}
    for slice_ in slices:
        for count in counts:
            for mech in mechanisms:
                cell = summary[(summary[MECHANISM] == mech) & (summary[SLICE] == slice_)
                               & (summary[RECRUITED] == count)]
                choices = ([(c, cell[cell[CHOICE] == c]) for c in sorted(cell[CHOICE].unique())] if count
                           else [("none", distinct_runs(cell))])
                out.update({(slice_, mech, count, choice): runs for choice, runs in choices})
    return out


def cell_curves(series: pd.DataFrame | StoredSeries, groups: dict[tuple[str, str, int, str], pd.DataFrame],
                column: str = "system_energy") -> dict[tuple[str, str, int, str], tuple[int, pd.DataFrame]]:
    """{cell: (runs with rows, :func:`curve` of its runs)} for the cells with rows, streamed cell by cell
    out of ``series`` (only ``t`` and ``column`` read): never the whole table at once."""
    on = matching(next(iter(groups.values()), pd.DataFrame()), series)
    out = {}
    for label, part in by_group(series, groups, ["t", column], on):
        runs = groups[label]
        if on != "key":  # the rows carry run numbers: name each run by its number on both sides
            part = part.rename(columns={on: "key"})
            runs = runs.assign(key=runs[on])
        out[label] = (part["key"].nunique(), curve(aligned(part, runs, column)))
    return out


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
        slices = sorted(s[SLICE].unique())
        counts = sorted(int(c) for c in s[RECRUITED].unique())
        shown = "foragers_first" if (s[CHOICE] == "foragers_first").any() else None
        fig = matplotlib.figure.Figure(figsize=(2.9 * len(counts) + 2.4, 2.6 * len(slices) + 0.6),
                                       layout="constrained")
        axes = fig.subplots(len(slices), len(counts), sharex=True, sharey=True, squeeze=False)
        rows, curves = [], {}
        handles: dict[str, Artist] = {}
        recruit = self._recruit_times(data)
        groups = cell_groups(s, slices, counts, data.mechanisms)
        streamed = cell_curves(data.series, groups)
        for i, slice_ in enumerate(slices):
            for j, count in enumerate(counts):
                ax = axes[i][j]
                for mech in data.mechanisms:
                    for cell in (g for g in groups if g[:3] == (slice_, mech, count) and g in streamed):
                        choice = cell[3]
                        runs_kept, c = streamed[cell]
                        curves[cell] = c
                        rows.append({**({} if slice_ == "all" else {SLICE: slice_}), "mechanism": mech,
                                     "removed": count, "choice": choice, "runs": runs_kept,
                                     "time-mean system energy": round(float(c["mean"].mean()), 2),
                                     "alive at the end": f"{c['alive'].iloc[-1]:.0%}"})
                        if count and shown is not None and choice != shown:
                            continue
                        colour = context.palette.get(mech)
                        (line,) = ax.plot(c["t"], c["mean"], color=colour, lw=1.3)
                        ax.fill_between(c["t"], c["lo"], c["hi"], color=colour, alpha=0.10, linewidth=0)
                        handles.setdefault(mech, line)
                for t in recruit:
                    ax.axvline(t, color="#2e86c1", lw=1.0, ls="--")
                ax.axhline(0, color="black", lw=0.8)
                label = "" if slice_ == "all" else slice_.replace("regime=", "").replace("tuning=", "") + ", "
                ax.set_title(f"{label}{count} removed", fontsize=9)
                if i == len(slices) - 1:
                    ax.set_xlabel("time (s)")
                if j == 0:
                    ax.set_ylabel("system energy")
        fig.legend(list(handles.values()), list(handles), loc="outside right center", frameon=False)
        text = ("Runs are aligned on the recorder's common time grid. A failed colony counts as 0 from its "
                "failure on (it has no energy left), so each line is the mean over all runs of the mechanism "
                "at every time; a failed run's last row, written at the instant of failure, is not a time "
                "point of its own. Bands hold the central 95% of runs, failed ones included. One panel per "
                "slice and number removed (never pooled over the count)"
                + (f"; removals shown: {shown} (the table has every choice)." if shown else "."))
        means = pd.DataFrame(rows)
        means, repeated = shown_once(means, s) if SLICE in means else (means, "")
        return Section(self.title, text, [("Time-mean system energy." + repeated, means)],
                       [Figure("energy_over_time", fig, "System energy per mechanism, a panel per slice (rows) and "
                               "number removed (columns); failed runs count as 0 after failure; dashed: removal.")],
                       results={"curves": curves})

    def _recruit_times(self, data: ResultSet) -> list[float]:
        col = "recruitment0_time"
        if col in data.summary:
            return sorted(float(t) for t in data.summary[col].dropna().unique())[:1]
        return []
