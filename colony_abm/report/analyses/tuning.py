"""A tuning's result: the best parameters, their confidence, and the trade-off curve (colony_abm.tune).

Applies to a store written by ``colony-abm tune``. Each trial's value of an
output is its mean over the trial's replicates; intervals are 95 % t
intervals for means and Wilson intervals for P(survive) and P(fail). The
best trial is chosen on the same replicates it is scored on, so its value is
optimistic (the winner's curse): the *confirm* trials, if the file asked for
them, score the best and the reference again on fresh replicates common to
both, and the effort saved is their paired difference.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
from scipy import stats

from colony_abm.batch import outputs
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import ResultSet
from colony_abm.stats.proportions import wilson
from colony_abm.tune.spec import ROLE, TRIAL

BINARY = (outputs.FAILED, outputs.SURVIVED)


def interval(values: np.ndarray, binary: bool, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): Wilson for a 0/1 output, t otherwise."""
    n = len(values)
    mean = float(np.mean(values)) if n else float("nan")
    if binary:
        low, high = wilson(int(np.sum(values)), n, level)
        return mean, low, high
    if n < 2:
        return mean, float("nan"), float("nan")
    half = stats.t.ppf((1 + level) / 2, n - 1) * np.std(values, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


def trial_table(summary: pd.DataFrame, settings: dict) -> pd.DataFrame:
    """One row per trial: role, parameters, the objective's and each constraint's mean, feasibility."""
    names = [settings["objective"], *[c["output"] for c in settings["constraints"]]]
    rows = []
    for number, runs in summary.groupby(TRIAL, sort=True):
        row = {TRIAL: int(number), ROLE: runs[ROLE].iloc[0], "runs": len(runs)}
        row.update({p: runs[p].iloc[0] for p in settings["parameters"]})
        row.update({n: float(outputs.values(runs, n).mean()) for n in dict.fromkeys(names)})
        row["feasible"] = all(
            (row[c["output"]] >= c["bound"]) if c["at_least"] else (row[c["output"]] <= c["bound"])
            for c in settings["constraints"])
        rows.append(row)
    return pd.DataFrame(rows)


def pareto(table: pd.DataFrame, objective: str, minimize: bool, against: str, more_is_better: bool) -> pd.DataFrame:
    """The trials no other trial beats on both the objective and ``against`` (the trade-off curve)."""
    sign_o = 1 if minimize else -1
    sign_a = -1 if more_is_better else 1
    o, a = sign_o * table[objective].to_numpy(), sign_a * table[against].to_numpy()
    keep = [not np.any((o <= o[i]) & (a <= a[i]) & ((o < o[i]) | (a < a[i]))) for i in range(len(table))]
    return table[keep].sort_values(against)


class TuningResult:
    """The best parameters of a tuning, with intervals, against the reference; the trade-off curve."""

    name: ClassVar[str] = "tuning"
    title: ClassVar[str] = "Tuning: the best parameters and the trade-off"

    def applies(self, data: ResultSet) -> bool:
        return data.manifest.get("design") == "tune" and "tuning" in data.manifest and TRIAL in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        settings = data.manifest["tuning"]
        summary = data.summary
        table = trial_table(summary, settings)
        search = table[table[ROLE].isin(["reference", "search"])]
        feasible = search[search["feasible"]]
        objective, minimize = settings["objective"], settings["minimize"]
        best = (feasible.sort_values([objective, TRIAL], ascending=[minimize, True]).iloc[0]
                if len(feasible) else None)
        focus = self._focus(summary, settings, table, best, context.level)
        section = Section(self.title, results={"trials": table, "best": best, "focus": focus})
        bounds = "; ".join(f"{outputs.label(c['output'])} {'>=' if c['at_least'] else '<='} {c['bound']:g}"
                           for c in settings["constraints"]) or "none"
        section.text = (
            f"{len(search)} trials of {settings['replicates']} replicates each ({len(summary)} runs in all), "
            f"{'minimising' if minimize else 'maximising'} {outputs.label(objective)} under: {bounds}. Trial 0 is "
            f"the reference (the base scenario's parameters). Every trial's replicate r has the same seed "
            f"(common random numbers). "
            + ("No trial met the constraints." if best is None else
               f"The best is trial {int(best[TRIAL])}: "
               + ", ".join(f"`{p}` = {best[p]:.4g}" for p in settings["parameters"]) + ".")
            + " Its value is measured on the replicates it was chosen on, so it is optimistic; the confirm rows "
            "(if any) score it and the reference again on fresh common replicates.")
        section.tables.append(("Best, reference and confirmation (95% intervals)", focus))
        section.tables.append(("Every trial", table.round(4)))
        section.figures.append(self._figure(table, settings, best))
        return section

    def _focus(self, summary: pd.DataFrame, settings: dict, table: pd.DataFrame, best, level: float) -> pd.DataFrame:
        names = list(dict.fromkeys([settings["objective"], *[c["output"] for c in settings["constraints"]]]))
        chosen = [0] + ([int(best[TRIAL])] if best is not None else [])
        chosen += table[table[ROLE].str.startswith("confirm")][TRIAL].astype(int).tolist()
        rows = []
        for number in dict.fromkeys(chosen):
            runs = summary[summary[TRIAL] == number].sort_values("replicate")
            row = {TRIAL: number, ROLE: runs[ROLE].iloc[0] if number else "reference", "runs": len(runs)}
            row.update({p: runs[p].iloc[0] for p in settings["parameters"]})
            for n in names:
                mean, low, high = interval(outputs.values(runs, n).to_numpy(), n in BINARY, level)
                row[outputs.label(n)] = f"{mean:.4g} [{low:.4g}, {high:.4g}]"
            rows.append(row)
        out = pd.DataFrame(rows)
        saved = self._saved(summary, settings, table, level)
        if saved:
            out = pd.concat([out, pd.DataFrame([saved])], ignore_index=True)
        return out

    def _saved(self, summary: pd.DataFrame, settings: dict, table: pd.DataFrame, level: float) -> dict | None:
        """The confirmed best minus the confirmed reference, paired by replicate (common seeds)."""
        roles = table.set_index(ROLE)[TRIAL] if len(table) else pd.Series(dtype=int)
        if not {"confirm best", "confirm reference"} <= set(roles.index):
            return None
        objective = settings["objective"]
        one, two = (summary[summary[TRIAL] == int(roles[r])].sort_values("replicate") for r in
                    ("confirm best", "confirm reference"))
        diff = outputs.values(one, objective).to_numpy() - outputs.values(two, objective).to_numpy()
        mean, low, high = interval(diff, False, level)
        return {ROLE: "best - reference (paired)", "runs": len(diff),
                outputs.label(objective): f"{mean:.4g} [{low:.4g}, {high:.4g}]"}

    def _figure(self, table: pd.DataFrame, settings: dict, best) -> Figure:
        objective = settings["objective"]
        constraint = settings["constraints"][0] if settings["constraints"] else None
        search = table[table[ROLE].isin(["reference", "search"])]
        fig = matplotlib.figure.Figure(figsize=(10, 4), layout="constrained")
        axes = fig.subplots(1, 2)
        ax = axes[0]
        if constraint is not None:
            against = constraint["output"]
            colours = np.where(search["feasible"], "#1f4e79", "#bbbbbb")
            ax.scatter(search[against], search[objective], c=colours, s=18)
            front = pareto(search, objective, settings["minimize"], against, constraint["at_least"])
            ax.plot(front[against], front[objective], color="#b03a2e", lw=1.2, drawstyle="steps-post",
                    label="trade-off (no trial beats it on both)")
            ax.axvline(constraint["bound"], color="0.4", ls="--", lw=0.8, label=f"bound {constraint['bound']:g}")
            reference = search[search[TRIAL] == 0]
            ax.scatter(reference[against], reference[objective], marker="s", s=50, facecolor="none",
                       edgecolor="k", label="reference")
            if best is not None:
                ax.scatter([best[against]], [best[objective]], marker="*", s=160, color="#e6a817", label="best")
            ax.set(xlabel=outputs.label(against), ylabel=outputs.label(objective), title="Trade-off over trials")
            ax.legend(fontsize=7)
        else:
            ax.plot(search[TRIAL], search[objective], marker="o", ms=3)
            ax.set(xlabel="trial", ylabel=outputs.label(objective), title="Objective per trial")
        params = list(settings["parameters"])
        ax = axes[1]
        if len(params) >= 2:
            ax.scatter(search[params[0]], search[params[1]], c=search[TRIAL], cmap="viridis", s=18,
                       marker="o", edgecolor=np.where(search["feasible"], "k", "none"))
            if best is not None:
                ax.scatter([best[params[0]]], [best[params[1]]], marker="*", s=160, color="#e6a817")
            ax.set(xlabel=params[0], ylabel=params[1], title="Trials asked (colour: order; ring: feasible)")
        else:
            ax.scatter(search[params[0]], search[objective], s=18)
            ax.set(xlabel=params[0], ylabel=outputs.label(objective))
        return Figure("tuning", fig, "Left: each trial's objective against its constraint output, the trade-off "
                      "curve and the bound. Right: the parameters the search asked for, in order.")
