"""Sensitivity of the outputs to the factors: Sobol' indices (saltelli design) or Morris effects (morris design).

Applies to a store whose design was ``saltelli`` or ``morris`` (its manifest
keeps the design's spec, from which the unit sample is regenerated). The
outputs are the design's ``outputs`` (default: P(fail), minimum system
energy, effort, time-mean active robots), or ``[options.sensitivity]
outputs = [...]`` of the recipe; ``resamples`` sets the bootstrap size. Each
output is the mean over a design point's replicates (P(fail): the fraction
that failed), one value per point, as the estimators need.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd

from colony_abm.batch import outputs as run_outputs
from colony_abm.batch.sampling import Spec
from colony_abm.errors import ScenarioError
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import ResultSet
from colony_abm.stats.sensitivity import morris_effects, point_outputs, sobol_indices


def spec_of(data: ResultSet) -> Spec | None:
    """The sensitivity design of a result set, or None."""
    found = data.manifest.get("sensitivity")
    return Spec.from_dict(found) if found else None


def chosen_outputs(data: ResultSet, spec: Spec, requested: object) -> list[str]:
    """The outputs to analyse: the recipe's, else the design's; refuse one the summary lacks."""
    names = list(spec.outputs) if requested is None else requested
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or not names:
        raise ScenarioError(f"options.sensitivity.outputs: must be a non-empty list of output names, got {names!r}")
    have = [c for c in data.summary.columns if pd.api.types.is_numeric_dtype(data.summary[c])]
    known = [run_outputs.FAILED, run_outputs.SURVIVED, *have]
    for name in names:
        if name not in known:
            raise ScenarioError(f"options.sensitivity.outputs: unknown output {name!r} "
                                f"(known: {', '.join(dict.fromkeys(known))})")
    return names


def indices(data: ResultSet, spec: Spec, output: str, resamples: int = 200, level: float = 0.95,
            seed: int = 0) -> pd.DataFrame:
    """The indices of one output: Sobol' S1, ST (saltelli) or Morris mu, mu*, sigma (morris)."""
    replicates = int(data.manifest.get("replicates", 1))
    y = point_outputs(data.summary, run_outputs.values(data.summary, output), replicates, spec.points)
    if spec.kind == "saltelli":
        table = sobol_indices(spec.factors, y, resamples, level, seed)
    else:
        table = morris_effects(spec.factors, spec.unit(), y, spec.levels, resamples, level, seed)
    table.insert(0, "output", run_outputs.label(output))
    return table


class Sensitivity:
    """Per output, the factors' Sobol' indices or Morris effects, with a figure."""

    name: ClassVar[str] = "sensitivity"
    title: ClassVar[str] = "Sensitivity of the outcomes to the factors"

    def applies(self, data: ResultSet) -> bool:
        return spec_of(data) is not None

    def run(self, data: ResultSet, context: Context) -> Section:
        spec = spec_of(data)
        assert spec is not None
        names = chosen_outputs(data, spec, context.option(self.name, "outputs", None))
        resamples = int(context.option(self.name, "resamples", 200))
        tables = [indices(data, spec, n, resamples, context.level, context.seed) for n in names]
        table = pd.concat(tables, ignore_index=True)
        sobol = spec.kind == "saltelli"
        section = Section(self.title, results={"table": table, "kind": spec.kind})
        runs = len(data.summary)
        section.text = (
            (f"Sobol' indices from a Saltelli design of {spec.count} base points ({spec.points} points, "
             f"{runs} runs): S1 is the share of an output's variance a factor explains alone, ST the share it "
             f"explains with all its interactions (ST - S1: through interactions). Intervals: estimate +- "
             f"{context.level:.0%} normal quantile x the bootstrap standard deviation ({resamples} resamples of "
             f"the base points). An output constant over the design has every index 0."
             if sobol else
             f"Morris elementary effects from {spec.count} trajectories on a {spec.levels}-level grid "
             f"({spec.points} points, {runs} runs): mu* is the mean absolute change of the output per unit of a "
             f"factor's range (its importance), sigma the spread of those changes (non-linearity or "
             f"interactions), mu the signed mean. mu* intervals: bootstrap, {resamples} resamples.")
            + " Each output is the mean over a point's replicates (P(fail): the fraction that failed).")
        section.tables.append(("Sobol' indices" if sobol else "Morris elementary effects", table.round(3)))
        section.figures.append(self._figure(table, sobol))
        return section

    def _figure(self, table: pd.DataFrame, sobol: bool) -> Figure:
        names = list(dict.fromkeys(table["output"]))
        fig = matplotlib.figure.Figure(figsize=(3.6 * len(names), 3.6), layout="constrained")
        axes = fig.subplots(1, len(names), squeeze=False)
        for ax, output in zip(axes[0], names, strict=True):
            part = table[table["output"] == output]
            if sobol:
                _bars(ax, part)
            else:
                _morris(ax, part)
            ax.set_title(output, fontsize=9)
        caption = ("First-order (S1) and total (ST) Sobol' indices per factor and output, with their intervals."
                   if sobol else "Morris mu* against sigma per factor and output (mu* with its interval).")
        return Figure("sensitivity", fig, caption)


def _bars(ax, part: pd.DataFrame) -> None:
    x = np.arange(len(part))
    for offset, index, colour in ((-0.2, "S1", "#1f4e79"), (0.2, "ST", "#b03a2e")):
        value = part[index].to_numpy()
        err = np.maximum(0.0, [value - part[f"{index} low"], part[f"{index} high"] - value])
        ax.bar(x + offset, value, 0.4, yerr=err, capsize=2, color=colour, label=index)
    ax.set_xticks(x, part["factor"], rotation=30, ha="right", fontsize=8)
    ax.set(ylabel="index", ylim=(min(-0.05, ax.get_ylim()[0]), max(1.0, ax.get_ylim()[1])))
    ax.axhline(0, color="0.5", lw=0.6)
    ax.legend(fontsize=7)


def _morris(ax, part: pd.DataFrame) -> None:
    mu = part["mu*"].to_numpy()
    err = np.maximum(0.0, [mu - part["mu* low"], part["mu* high"] - mu])
    ax.errorbar(mu, part["sigma"], xerr=err, fmt="o", capsize=2, color="#1f4e79")
    for factor, m, s in zip(part["factor"], mu, part["sigma"], strict=True):
        ax.annotate(factor, (m, s), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set(xlabel="mu*", ylabel="sigma")
