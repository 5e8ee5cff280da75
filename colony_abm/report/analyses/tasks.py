"""The two-task comparison: does negative feedback keep every task alive when robots are removed (docs/tasks.md)?

A colony of several tasks fails when any task's signal fails (the run ends
there: ``failed_task`` names it). For every mechanism and removal the section
gives P(some task fails) and P(each task fails) with Wilson intervals, and
the colony's survival; each mechanism's difference from
``tasks_negative_feedback`` with the same removal, paired run by run (the
mechanisms share their seeds: common random numbers) with Newcombe's paired
interval; which task ended each failed run, and when against the removal;
and the time-mean robots on each task against the mechanism's own
equilibrium n*_k, with percentile-bootstrap intervals over the replicates.

The rules, stated before the data, at ``margin`` (recipe option, default 0.10),
for every removal of k > 0 robots:

- **alive** (negative feedback keeps every task alive): it *holds* when the
  Wilson interval of P(some task fails) under negative feedback lies below
  ``margin``, is *refuted* when it lies above, else *undecided*;
- **dies** (positive feedback lets a task die): it *holds* when the paired
  interval of P(fail | positive) - P(fail | negative) lies above ``margin``,
  is *refuted* when it lies below, else *undecided*.

Each other mechanism against negative feedback is labelled *fails more*
(interval above ``margin``), *fails less* (below 0), *within the margin*
(below ``margin``), *more, by less than the margin* (above 0 only) or
*undecided*; the controls (k = 0) say whether a
mechanism loses a task with nobody removed, i.e. whether the mechanism, not
the removal, is the cause.
"""

from __future__ import annotations

from typing import Any, ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
import seaborn as sns

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, RECRUITED, ResultSet
from colony_abm.stats.bootstrap import bootstrap_ci
from colony_abm.stats.power import paired_failures
from colony_abm.stats.proportions import newcombe_difference, wilson

REFERENCE = "tasks_negative_feedback"
POSITIVE = "tasks_positive_feedback"
ORDER = (REFERENCE, "tasks_response_threshold", POSITIVE, "tasks_centralised")
NEEDS = ("needs a multi-task summary (a colony of several tasks: the columns failed_task and "
         "survived_<task>, from a scenario with [tasks] names = [\"forage\", \"survey\"], e.g. the shipped "
         "experiment `tasks`); this store's summary has one task")


def task_names(data: ResultSet) -> list[str]:
    """The colony's tasks: the base scenario's ``tasks.names``, else the summary's ``survived_<task>`` columns."""
    listed = ((data.manifest.get("base_scenario") or {}).get("tasks") or {}).get("names")
    found = [c.removeprefix("survived_") for c in data.summary.columns if c.startswith("survived_")]
    return [t for t in listed if t in found] if listed else found


def is_multitask(data: ResultSet) -> bool:
    """Whether the summary is a colony of several tasks (``failed_task`` and two ``survived_<task>`` columns)."""
    return "failed_task" in data.summary and len(task_names(data)) >= 2


def mechanisms(summary: pd.DataFrame) -> list[str]:
    """The mechanisms run: the four multi-task ones in their fixed order, then any other, sorted."""
    present = set(summary[MECHANISM].astype(str))
    return [m for m in ORDER if m in present] + sorted(present - set(ORDER))


def failed(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary with ``failed`` (some task failed) and ``task`` (which, '' for none) per run."""
    task = summary["failed_task"].where(summary["failed_task"].notna(), "").astype(str)
    return summary.assign(task=task, failed=task != "")


def failure_cells(summary: pd.DataFrame, tasks: list[str], level: float = 0.95) -> pd.DataFrame:
    """Per (mechanism, recruited): runs, P(some task fails), P(each task fails), survival, with Wilson intervals.

    ``excess`` is P(some task fails) minus the mechanism's controls (k = 0), with
    Newcombe's interval for independent proportions (the removals do not share seeds).
    """
    s = failed(summary)
    rows = []
    for (mech, k), part in s.groupby([MECHANISM, RECRUITED]):
        n = len(part)
        row: dict[str, Any] = {MECHANISM: mech, RECRUITED: int(k), "runs": n}
        for label, count in (("any", int(part["failed"].sum())),
                             *((t, int((part["task"] == t).sum())) for t in tasks),
                             ("survived", int(part["survived"].sum()))):
            row[f"n_{label}"] = count
            row[f"p_{label}"] = count / n
            row[f"lower_{label}"], row[f"upper_{label}"] = wilson(count, n, level)
        rows.append(row)
    out = pd.DataFrame(rows)
    return _with_excess(out, level) if len(out) else out


def _with_excess(cells: pd.DataFrame, level: float) -> pd.DataFrame:
    controls = cells[cells[RECRUITED] == 0].set_index(MECHANISM)
    excess = []
    for _, row in cells.iterrows():
        if row[RECRUITED] == 0 or row[MECHANISM] not in controls.index:
            excess.append((np.nan, np.nan, np.nan))
            continue
        c = controls.loc[row[MECHANISM]]
        excess.append(newcombe_difference(int(row["n_any"]), int(row["runs"]), int(c["n_any"]), int(c["runs"]),
                                          level))
    out = cells.copy()
    out["excess"], out["excess_lower"], out["excess_upper"] = zip(*excess, strict=True)
    return out


def verdict(lower: float, upper: float, margin: float) -> str:
    """Another mechanism's paired difference from negative feedback at a removal, read at ``margin``."""
    if lower > margin:
        return "fails more"
    if upper < 0:
        return "fails less"
    if upper < margin:
        return "within the margin"
    return "more, by less than the margin" if lower > 0 else "undecided"


def paired_differences(summary: pd.DataFrame, level: float = 0.95, margin: float = 0.10) -> pd.DataFrame:
    """P(some task fails) of each mechanism minus negative feedback's, pairs of the same removal and replicate."""
    s = failed(summary)
    keys = [RECRUITED, "replicate"]
    reference = s[s[MECHANISM] == REFERENCE].set_index(keys)["failed"]
    rows = []
    for (mech, k), part in s[s[MECHANISM] != REFERENCE].groupby([MECHANISM, RECRUITED]):
        pairs = part.set_index(keys)["failed"].to_frame("a").join(reference.rename("b"), how="inner")
        if pairs.empty:
            continue
        d, lo, hi, mdd = paired_failures(pairs["a"].to_numpy(bool), pairs["b"].to_numpy(bool), level)
        label = verdict(lo, hi, margin) if k > 0 else ("fails without removal" if lo > 0 else "-")
        rows.append({MECHANISM: mech, RECRUITED: int(k), "pairs": len(pairs), "difference": d, "lower": lo,
                     "upper": hi, "detectable (80% power)": mdd if label == "undecided" else np.nan,
                     "verdict": label})  # power only beside an undecided verdict
    return pd.DataFrame(rows)


def claims(cells: pd.DataFrame, diffs: pd.DataFrame, margin: float) -> pd.DataFrame:
    """The two rules' verdicts at every removal k > 0: ``alive`` (negative feedback), ``dies`` (positive)."""
    rows = []
    mine = cells[(cells[MECHANISM] == REFERENCE) & (cells[RECRUITED] > 0)]
    for _, c in mine.iterrows():
        rows.append({"claim": "alive", RECRUITED: int(c[RECRUITED]), "estimate": c["p_any"],
                     "lower": c["lower_any"], "upper": c["upper_any"],
                     "verdict": _read(c["lower_any"] > margin, c["upper_any"] < margin)})
    positive = diffs[(diffs[MECHANISM] == POSITIVE) & (diffs[RECRUITED] > 0)] if len(diffs) else diffs
    for _, d in positive.iterrows():
        rows.append({"claim": "dies", RECRUITED: int(d[RECRUITED]), "estimate": d["difference"],
                     "lower": d["lower"], "upper": d["upper"],
                     "verdict": _read(d["upper"] < margin, d["lower"] > margin)})
    return pd.DataFrame(rows, columns=["claim", RECRUITED, "estimate", "lower", "upper", "verdict"])


def _read(refuted: bool, holds: bool) -> str:
    return "holds" if holds else "refuted" if refuted else "undecided"


def attribution(summary: pd.DataFrame) -> pd.DataFrame:
    """Per (mechanism, recruited, task that ended the run): failures, before and after the removal, and when.

    The time is the failure's minus the removal's (``recruitment0_time``: for the
    controls the scheduled instant at which nobody is taken).
    """
    s = failed(summary)
    s = s[s["failed"]]
    removal = s["recruitment0_time"] if "recruitment0_time" in s else pd.Series(np.nan, index=s.index)
    s = s.assign(after=s["failure_time"] - removal)
    rows = []
    for (mech, k, task), part in s.groupby([MECHANISM, RECRUITED, "task"]):
        later = part["after"][part["after"] >= 0]
        rows.append({MECHANISM: mech, RECRUITED: int(k), "task": task, "failures": len(part),
                     "before the removal": int((part["after"] < 0).sum()), "after it": len(later),
                     "median s after": float(later.median()) if len(later) else np.nan,
                     "range s after": f"{later.min():.0f} to {later.max():.0f}" if len(later) else "-",
                     "median failure time s": float(part["failure_time"].median())})
    return pd.DataFrame(rows)


def robots(summary: pd.DataFrame, tasks: list[str], seed: int = 0, level: float = 0.95) -> pd.DataFrame:
    """Per (mechanism, recruited, task): time-mean robots on the task, n*, and their gap, bootstrap intervals.

    Each run's means are over its own rows (a failed run's up to its failure); the
    gap is n_task - n* run by run. Cell i's intervals are seeded ``seed + 3 i`` (+1, +2).
    """
    rows = []
    cells = [(mech, k, part, task) for (mech, k), part in summary.groupby([MECHANISM, RECRUITED]) for task in tasks]
    for i, (mech, k, part, task) in enumerate(cells):
        n_task = part[f"mean_n_task_{task}"].to_numpy(np.float64)
        n_star = part[f"mean_n_star_{task}"].to_numpy(np.float64)
        keep = ~(np.isnan(n_task) | np.isnan(n_star))
        row: dict[str, Any] = {MECHANISM: mech, RECRUITED: int(k), "task": task, "runs": int(keep.sum())}
        for j, (label, values) in enumerate((("n_task", n_task[keep]), ("n_star", n_star[keep]),
                                             ("gap", n_task[keep] - n_star[keep]))):
            row[label], row[f"{label}_lower"], row[f"{label}_upper"] = bootstrap_ci(
                (values,), np.mean, seed=seed + 3 * i + j, level=level)
        rows.append(row)
    return pd.DataFrame(rows)


class TwoTasks:
    """P(some task fails) per mechanism and removal, paired against negative feedback; robots per task."""

    name: ClassVar[str] = "tasks"
    title: ClassVar[str] = "Several tasks: does negative feedback keep every task alive when robots are removed?"

    def applies(self, data: ResultSet) -> bool:
        return is_multitask(data) and "replicate" in data.summary

    def declined(self, data: ResultSet) -> str:
        """The one line a report holds when a recipe names this section for a store it does not fit."""
        if not is_multitask(data):
            return f"Not computed: this section {NEEDS}."
        return "Not computed: the summary has no replicate column to pair the mechanisms' runs by."

    def run(self, data: ResultSet, context: Context) -> Section:
        margin = float(context.option(self.name, "margin", 0.10))
        tasks = task_names(data)
        order = mechanisms(data.summary)
        cells = failure_cells(data.summary, tasks, context.level)
        diffs = paired_differences(data.summary, context.level, margin)
        verdicts = claims(cells, diffs, margin)
        causes = attribution(data.summary)
        counts = robots(data.summary, tasks, context.seed, context.level)
        section = Section(self.title, results={"cells": cells, "differences": diffs, "claims": verdicts,
                                               "attribution": causes, "robots": counts})
        section.text = _text(cells, diffs, verdicts, margin)
        level = f"{context.level:.0%}"
        section.tables += [
            (f"P(some task fails), P(each task fails) and the colony's survival [Wilson {level}]; excess: over "
             f"the mechanism's own controls (k = 0) [Newcombe {level}]", _sorted(_cells_text(cells, tasks), order)),
            (f"Difference in P(some task fails) from {REFERENCE}, paired run by run [Newcombe {level}]; verdict "
             f"for removals k > 0 at margin {margin}", _sorted(_rounded(diffs), order)),
            ("Which task ended each failed run, and when against the removal (s)", _sorted(causes.round(1), order)),
            (f"Time-mean robots on each task against the mechanism's own n* [bootstrap {level} over replicates, "
             f"seed {context.seed}]", _sorted(_robots_text(counts), order)),
        ]
        section.figures.append(_plot(cells, counts, tasks, order, context))
        return section


def _text(cells: pd.DataFrame, diffs: pd.DataFrame, verdicts: pd.DataFrame, margin: float) -> str:
    removals = sorted(k for k in cells[RECRUITED].unique() if k > 0)
    lines = [
        "**Rule (stated before the data).** (*alive*) Negative feedback keeps every task alive when robots are "
        f"removed: at every removal k > 0, P(some task fails) under {REFERENCE} is at most {margin:.2f}; "
        f"**refuted** at a removal whose Wilson interval lies above {margin:.2f}. (*dies*) Positive feedback lets "
        f"a task die: at every removal, {POSITIVE} fails more often than negative feedback by more than "
        f"{margin:.2f}, paired run by run; **refuted** at a removal whose Newcombe interval lies below "
        f"{margin:.2f}. Why: under negative feedback a task's marginal utility rises as its robots fall, so the "
        "idle robots left after a removal go to whichever task lost robots; under positive feedback it falls "
        "with them, so a task short of robots stops drawing any.",
        _power(cells, diffs),
        f"**Answer.** {_answer(verdicts, removals)}",
    ]
    for _, row in verdicts.iterrows():
        why = (f" (the interval holds {margin:.2f}: more runs would place it)" if row["verdict"] == "undecided"
               else "")
        lines.append(f"- *{row['claim']}*, {row[RECRUITED]} removed: {row['estimate']:.3f} "
                     f"[{row['lower']:.3f}, {row['upper']:.3f}]: {row['verdict']}{why}")
    lines += _controls(diffs, cells)
    return "\n\n".join(lines[:3]) + "\n\n" + "\n".join(lines[3:])


def _power(cells: pd.DataFrame, diffs: pd.DataFrame) -> str:
    runs = int(cells["runs"].min()) if len(cells) else 0
    half = 1.96 * np.sqrt(0.25 / runs) if runs else np.nan
    mine = diffs[diffs[RECRUITED] > 0] if len(diffs) else diffs
    detect = mine["detectable (80% power)"].dropna() if len(mine) else pd.Series(dtype=float)
    span = "n/a" if detect.empty else f"{detect.min():.2f} to {detect.max():.2f}"
    return (f"**Power.** At least {runs} runs a cell: a failure probability is known within +-{half:.3f} at "
            f"worst (p = 0.5). Where a verdict is *undecided* (a lack of power at that margin, not a hold), the "
            f"smallest excess over negative feedback detectable with 80% power, paired (McNemar, from each "
            f"cell's discordance), ranges over {span}; a decided cell shows none.")


def _answer(verdicts: pd.DataFrame, removals: list[int]) -> str:
    out = []
    for claim, words in (("alive", "negative feedback keeps every task alive"),
                         ("dies", "positive feedback lets a task die")):
        rows = verdicts[verdicts["claim"] == claim]
        if rows.empty:
            out.append(f"*{claim}* ({words}) is not tested: no such runs with a removal")
            continue
        by = {v: [int(k) for k in rows.loc[rows["verdict"] == v, RECRUITED]] for v in ("holds", "refuted",
                                                                                       "undecided")}
        parts = [f"{v} at {_robots_list(ks)}" for v, ks in by.items() if ks]
        out.append(f"*{claim}* ({words}): " + "; ".join(parts))
    return ". ".join(out) + f" (removals tested: {_robots_list(removals)})."


def _robots_list(ks: list[int]) -> str:
    return ", ".join(str(k) for k in ks) + (" robots removed" if ks else "none")


def _controls(diffs: pd.DataFrame, cells: pd.DataFrame) -> list[str]:
    """Which mechanisms lose a task without any removal, and what each removal adds to that."""
    if diffs.empty:
        return []
    bad = diffs[(diffs[RECRUITED] == 0) & (diffs["verdict"] == "fails without removal")]
    if bad.empty:
        return ["Without any removal no mechanism loses a task more often than negative feedback."]
    named = []
    for _, row in bad.iterrows():
        own = cells[(cells[MECHANISM] == row[MECHANISM]) & (cells[RECRUITED] > 0)].sort_values(RECRUITED)
        added = "; ".join(f"{k} removed {_interval(e, lo, hi, signed=True)}" for k, e, lo, hi in
                          zip(own[RECRUITED], own["excess"], own["excess_lower"], own["excess_upper"], strict=True))
        named.append(f"{row[MECHANISM]} ({_interval(row['difference'], row['lower'], row['upper'], signed=True)}; "
                     f"what a removal adds over its own controls: {added or 'no removal run'})")
    return ["Without any removal these lose a task more often than negative feedback, so the mechanism, not the "
            f"removal, is the cause: {', '.join(named)}."]


def _interval(p: float, lo: float, hi: float, digits: int = 2, signed: bool = False) -> str:
    form = f"{'+' if signed else ''}.{digits}f"
    return "-" if np.isnan(p) else f"{p:{form}} [{lo:{form}}, {hi:{form}}]"


def _cells_text(cells: pd.DataFrame, tasks: list[str]) -> pd.DataFrame:
    out = cells[[MECHANISM, RECRUITED, "runs"]].copy()
    for label, title in (("any", "P(some task fails)"), *((t, f"P({t} fails)") for t in tasks),
                         ("survived", "P(colony survives)")):
        out[title] = [_interval(p, lo, hi) for p, lo, hi in
                      zip(cells[f"p_{label}"], cells[f"lower_{label}"], cells[f"upper_{label}"], strict=True)]
    out["excess over controls"] = [_interval(p, lo, hi) for p, lo, hi in
                                   zip(cells["excess"], cells["excess_lower"], cells["excess_upper"], strict=True)]
    return out


def _robots_text(counts: pd.DataFrame) -> pd.DataFrame:
    out = counts[[MECHANISM, RECRUITED, "task", "runs"]].copy()
    for label, title in (("n_task", "robots on the task"), ("n_star", "n*"), ("gap", "robots - n*")):
        out[title] = [_interval(p, lo, hi) for p, lo, hi in
                      zip(counts[label], counts[f"{label}_lower"], counts[f"{label}_upper"], strict=True)]
    return out


def _rounded(diffs: pd.DataFrame) -> pd.DataFrame:
    return diffs.round({"difference": 3, "lower": 3, "upper": 3, "detectable (80% power)": 3}) if len(diffs) else diffs


def _sorted(table: pd.DataFrame, order: list[str]) -> pd.DataFrame:
    if table.empty:
        return table
    rank = {m: i for i, m in enumerate(order)}
    return table.sort_values([MECHANISM, RECRUITED], key=lambda c: c.map(rank) if c.name == MECHANISM else c,
                             kind="stable").reset_index(drop=True)


def _plot(cells: pd.DataFrame, counts: pd.DataFrame, tasks: list[str], order: list[str],
          context: Context) -> Figure:
    """Left: P(some task fails) per removal, one series per mechanism; then per task robots against n*."""
    removals = sorted(cells[RECRUITED].unique())
    colours = dict(zip(removals, sns.color_palette("rocket_r", len(removals) + 1)[1:], strict=True))
    fig = matplotlib.figure.Figure(figsize=(4.2 * (1 + len(tasks)) + 2.4, 4.0), layout="constrained")
    axes = fig.subplots(1, 1 + len(tasks), squeeze=False)
    ax = axes[0, 0]
    for offset, mech in zip(np.linspace(-0.15, 0.15, max(1, len(order))), order, strict=True):
        part = cells[cells[MECHANISM] == mech].sort_values(RECRUITED)
        x = np.searchsorted(removals, part[RECRUITED]) + offset
        err = np.maximum(0.0, [part["p_any"] - part["lower_any"], part["upper_any"] - part["p_any"]])
        ax.errorbar(x, part["p_any"], yerr=err, fmt="o-", ms=4, capsize=2, color=context.palette.get(mech),
                    label=mech.removeprefix("tasks_"))
    ax.set_xticks(range(len(removals)), [str(k) for k in removals])
    ax.set(xlabel="robots removed", ylabel="P(some task fails)", ylim=(-0.03, 1.03))
    ax.set_title("some task fails", fontsize=10)
    mechanisms = axes[0, 0].get_legend_handles_labels()
    for ax, task in zip(axes[0, 1:], tasks, strict=True):
        _robots_panel(ax, counts[counts["task"] == task], order, removals, colours)
        ax.set_title(f"robots on {task} (o mean, x n*)", fontsize=10)
    removed = axes[0, -1].get_legend_handles_labels()
    # outside the data, one legend per encoding: colour of a mechanism (left), of a removal (right panels)
    fig.legend(*mechanisms, loc="outside right upper", frameon=False, fontsize=7, title="mechanism",
               title_fontsize=7)
    fig.legend(*removed, loc="outside right lower", frameon=False, fontsize=7, title="removed", title_fontsize=7)
    return Figure("tasks_failure_robots", fig, f"Left: P(some task fails) with {context.level:.0%} Wilson "
                  "intervals per mechanism and removal. Right, per task: each mechanism's time-mean robots on "
                  f"the task (o) and its own equilibrium n* (x), {context.level:.0%} bootstrap intervals.")


def _robots_panel(ax: Any, counts: pd.DataFrame, order: list[str], removals: list[int], colours: dict) -> None:
    for offset, k in zip(np.linspace(-0.25, 0.25, max(1, len(removals))), removals, strict=True):
        part = counts[counts[RECRUITED] == k].set_index(MECHANISM).reindex(order)
        x = np.arange(len(order)) + offset
        for label, marker in (("n_task", "o"), ("n_star", "x")):
            err = np.maximum(0.0, np.nan_to_num([part[label] - part[f"{label}_lower"],
                                                 part[f"{label}_upper"] - part[label]]))
            ax.errorbar(x, part[label], yerr=err, fmt=marker, ms=5, capsize=2, color=colours[k],
                        label=str(k) if label == "n_task" else None)
    ax.set_xticks(range(len(order)), [m.removeprefix("tasks_") for m in order], rotation=20, ha="right",
                  fontsize=8)
    ax.set_ylabel("robots")
