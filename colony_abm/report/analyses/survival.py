"""Survival: Kaplan-Meier curves of time to colony failure, and log-rank tests.

Figures are small multiples, never pooled over the factor they compare:
``survival_by_mechanism`` has a panel per slice (rows) and number removed
(columns), a line per mechanism (with robots removed, the foragers-first runs
when the design has them; with nobody removed each run once); each
``survival_by_recruited_*`` has a panel per mechanism, a line per number
removed. One legend per figure, outside the axes. Object-oriented Matplotlib:
no pyplot state.
"""

from __future__ import annotations

import itertools
from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.artist import Artist

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, SLICE, ResultSet, distinct_runs, shown_once
from colony_abm.report.format import p_equals
from colony_abm.stats.proportions import holm
from colony_abm.stats.survival import kaplan_meier, log_rank


def durations(summary: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(time to failure or to the end, failed?) per run."""
    failed = ~summary["survived"].to_numpy(dtype=bool)
    t = np.where(failed, summary["failure_time"].to_numpy(dtype=float), summary["t_end"].to_numpy(dtype=float))
    return t, failed


class Survival:
    """Kaplan-Meier curves per mechanism (and per number recruited); log-rank tests."""

    name: ClassVar[str] = "survival"
    title: ClassVar[str] = "Survival: time to colony failure"

    def applies(self, data: ResultSet) -> bool:
        return {"survived", "failure_time", "t_end"} <= set(data.summary)

    def run(self, data: ResultSet, context: Context) -> Section:
        s = data.summary
        section = Section(self.title)
        t, failed = durations(s)
        slices = sorted(s[SLICE].unique())
        rows, tests = [], []
        for slice_ in slices:
            in_slice = (s[SLICE] == slice_).to_numpy()
            for mech in data.mechanisms:
                mask = in_slice & (s[MECHANISM] == mech).to_numpy()
                if not mask.any():
                    continue
                curve = kaplan_meier(t[mask], failed[mask], context.level)
                rows.append({**({} if slice_ == "all" else {SLICE: slice_}), "mechanism": mech,
                             "runs": int(mask.sum()), "failures": int(failed[mask].sum()),
                             "survival at end": float(curve["survival"].iloc[-1]),
                             "band": f"[{curve['lower'].iloc[-1]:.3f}, {curve['upper'].iloc[-1]:.3f}]"})
            table = self._log_rank(s[in_slice], t[in_slice], failed[in_slice], data.mechanisms)
            if table is not None:
                tests.append((slice_, table))
            if data.varies(RECRUITED):
                section.figures.append(self._by_recruited(data, in_slice, slice_, t, failed, context))
        section.figures.insert(0, by_mechanism(data, context))
        ends = pd.DataFrame(rows)
        ends, repeated = shown_once(ends, s) if SLICE in ends else (ends, "")
        section.tables.append(("Survival at the end of the runs." + repeated, ends))
        failures = int(failed.sum())
        section.text = (f"{failures} of {len(s)} colonies failed. A run that survived to its horizon is "
                        "censored there. Pairwise log-rank p-values are adjusted for multiple comparisons "
                        "by Holm's method" + (", within each slice (regime, tuning)." if len(slices) > 1 else "."))
        for slice_, table in tests:
            section.tables.append(("Log-rank tests between mechanisms (Holm-adjusted)"
                                   + ("" if slice_ == "all" else f", {slice_}"), table))
            chi2, df, p = table.attrs["overall"]
            where = "" if slice_ == "all" else f" ({slice_})"
            section.text += (f" Log-rank test across all mechanisms{where}: chi2 = {chi2:.2f} on {df} df, "
                             f"{p_equals(p)}.")
        if tests:
            section.results["log_rank"] = tests[0][1]
        return section

    def _by_recruited(self, data: ResultSet, in_slice: np.ndarray, slice_: str, t: np.ndarray,
                      failed: np.ndarray, context: Context) -> Figure:
        s = data.summary
        mechs = [m for m in data.mechanisms if ((s[MECHANISM] == m).to_numpy() & in_slice).any()]
        cols = min(3, len(mechs))
        rows = int(np.ceil(len(mechs) / cols))
        fig = matplotlib.figure.Figure(figsize=(3.6 * cols + 1.4, 2.6 * rows + 0.6), layout="constrained")
        axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
        counts = sorted(s[RECRUITED].unique())
        colours = sns.color_palette("viridis", len(counts))
        t_end = float(s["t_end"].max())
        floor = 1.0
        once = s.index.isin(distinct_runs(s).index)  # with nobody removed, each run once
        for ax, mech in zip(axes.flat, mechs, strict=False):
            for colour, k in zip(colours, counts, strict=True):
                mask = once & in_slice & ((s[MECHANISM] == mech) & (s[RECRUITED] == k)).to_numpy()
                if mask.any():
                    curve = kaplan_meier(t[mask], failed[mask], context.level)
                    ax.step(np.r_[curve["time"], t_end], np.r_[curve["survival"], curve["survival"].iloc[-1]],
                            where="post", color=colour, lw=1.2, label=f"{k}")
                    floor = min(floor, float(curve["survival"].min()))
            ax.set_title(mech.replace("_", " "), fontsize=9)
        for ax in axes.flat:
            ax.set_ylim(*zoomed(floor))
        for ax in axes.flat[len(mechs):]:
            ax.axis("off")
        for ax in axes[-1]:
            ax.set_xlabel("time (s)")
        for ax in axes[:, 0]:
            ax.set_ylabel("fraction alive")
        if slice_ != "all":
            fig.suptitle(slice_, fontsize=10)
        shared: dict[str, Artist] = {}
        for ax in axes.flat:
            for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
                shared.setdefault(label, handle)
        fig.legend(list(shared.values()), list(shared), title="removed", loc="outside right center",
                   frameon=False, fontsize=8)
        suffix = "" if slice_ == "all" else "_" + "".join(ch if ch.isalnum() else "_" for ch in slice_)
        return Figure(f"survival_by_recruited{suffix}", fig, "Kaplan-Meier curves per number of robots recruited"
                      + ("" if slice_ == "all" else f", {slice_}") + "." + zoom_note(floor))

    def _log_rank(self, summary: pd.DataFrame, t: np.ndarray, failed: np.ndarray,
                  mechanisms: list[str]) -> pd.DataFrame | None:
        group = summary[MECHANISM].to_numpy()
        mechs = [m for m in mechanisms if (group == m).any()]
        if len(mechs) < 2 or not failed.any():
            return None
        rows = []
        for a, b in itertools.combinations(mechs, 2):
            mask = (group == a) | (group == b)
            if not failed[mask].any():
                rows.append({"a": a, "b": b, "chi2": 0.0, "p": 1.0})
                continue
            res = log_rank(t[mask], failed[mask], group[mask])
            rows.append({"a": a, "b": b, "chi2": res.statistic, "p": res.p_value})
        table = pd.DataFrame(rows)
        table["p (Holm)"] = holm(table["p"].tolist())
        overall = log_rank(t, failed, group)
        table.attrs["overall"] = (overall.statistic, overall.df, overall.p_value)
        return table


def by_mechanism(data: ResultSet, context: Context) -> Figure:
    """Kaplan-Meier curves, a panel per (slice, number removed), a line per mechanism, one legend outside."""
    s = data.summary
    slices = sorted(s[SLICE].unique())
    counts = sorted(int(c) for c in s[RECRUITED].unique())
    shown = "foragers_first" if (s[CHOICE] == "foragers_first").any() else None
    fig = matplotlib.figure.Figure(figsize=(2.9 * len(counts) + 2.6, 2.3 * len(slices) + 0.8), layout="constrained")
    axes = fig.subplots(len(slices), len(counts), sharex=True, sharey=True, squeeze=False)
    t_end, floor = float(s["t_end"].max()), 1.0
    handles: dict[str, Artist] = {}
    for i, slice_ in enumerate(slices):
        for j, count in enumerate(counts):
            ax = axes[i][j]
            cell = s[(s[SLICE] == slice_) & (s[RECRUITED] == count)]
            cell = distinct_runs(cell) if count == 0 or shown is None else cell[cell[CHOICE] == shown]
            for mech in data.mechanisms:
                runs = cell[cell[MECHANISM] == mech]
                if runs.empty:
                    continue
                t, failed = durations(runs)
                curve = kaplan_meier(t, failed, context.level)
                handles.setdefault(mech, _draw_curve(ax, curve, t_end, context.palette.get(mech), mech))
                floor = min(floor, float(curve["lower"].min()))
            label = "all runs" if slice_ == "all" else slice_.replace("regime=", "").replace("tuning=", "")
            ax.set_title(f"{label}, {count} removed", fontsize=8)
            if i == len(slices) - 1:
                ax.set_xlabel("time (s)")
            if j == 0:
                ax.set_ylabel("fraction alive")
    for ax in axes.flat:
        ax.set_ylim(*zoomed(floor))
    fig.legend(list(handles.values()), list(handles), loc="outside right center", frameon=False, fontsize=8)
    which = (f"with robots removed, the {shown.replace('_', ' ')} runs; " if shown else "") + \
        "with nobody removed, each run once"
    return Figure("survival_by_mechanism", fig, f"Kaplan-Meier estimates with {context.level:.0%} log(-log) bands, "
                  f"a panel per slice (rows) and number removed (columns), never pooled over the count ({which})."
                  + zoom_note(floor))


def zoomed(floor: float) -> tuple[float, float]:
    """The survival axis's limits: from a little below the lowest value drawn to just above 1."""
    low = max(0.0, floor - 0.05 * (1.0 - floor) - 0.005)
    return (-0.02, 1.02) if low < 0.05 else (low, 1.0 + 0.05 * (1.0 - low))


def zoom_note(floor: float) -> str:
    """The caption's note when the axis does not start at 0."""
    low, _ = zoomed(floor)
    return "" if low < 0 else f" The vertical axis is zoomed to the data: it starts at {low:.3f}, not 0."


def _draw_curve(ax, curve: pd.DataFrame, t_end: float, colour, label: str) -> Artist:
    times = np.r_[curve["time"], t_end]
    surv = np.r_[curve["survival"], curve["survival"].iloc[-1]]
    lower = np.r_[curve["lower"], curve["lower"].iloc[-1]]
    upper = np.r_[curve["upper"], curve["upper"].iloc[-1]]
    (line,) = ax.step(times, surv, where="post", color=colour, lw=1.4, label=label)
    ax.fill_between(times, lower, upper, step="post", color=colour, alpha=0.15, linewidth=0)
    return line

