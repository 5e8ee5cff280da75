"""Failure regions: PRIM boxes of factor space where colonies fail (colony_abm.stats.prim).

Applies to a sampled design (lhs, sobol, saltelli, morris) with at least two
numeric factors, some failed runs and some that survived. Each run is a point
(its factor values) with outcome 1 if it failed. Options
(``[options.regions]``): ``outcome`` (default ``failed``; any 0/1 or
non-negative output), ``boxes`` (2), ``alpha`` (0.05), ``mass_min`` (0.05),
``min_coverage`` (0.5).
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib
import matplotlib.figure
import numpy as np
import pandas as pd

from colony_abm.batch import outputs as run_outputs
from colony_abm.errors import ScenarioError
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import ResultSet
from colony_abm.stats.prim import Box, find_boxes

SAMPLED = ("lhs", "sobol", "saltelli", "morris")


def numeric_factors(data: ResultSet) -> list[str]:
    """The experiment's factors with numeric (not boolean) values that vary."""
    out = []
    for name in data.manifest.get("factors", []):
        column = data.summary.get(name)
        if (column is not None and pd.api.types.is_numeric_dtype(column) and not pd.api.types.is_bool_dtype(column)
                and column.nunique() > 1):
            out.append(name)
    return out


def limits_table(boxes: list[Box], x: pd.DataFrame) -> pd.DataFrame:
    """Per box and factor: the box's limits, the factor's full range, and whether the box restricts it."""
    rows = []
    for i, box in enumerate(boxes, start=1):
        for name in x.columns:
            low, high = box.limits[name]
            rows.append({"box": i, "factor": name, "low": low, "high": high, "range low": float(x[name].min()),
                         "range high": float(x[name].max()), "restricted": name in box.restricted})
    return pd.DataFrame(rows)


class FailureRegions:
    """PRIM boxes over the runs' factor values: where failures concentrate."""

    name: ClassVar[str] = "regions"
    title: ClassVar[str] = "Failure regions (PRIM)"

    def applies(self, data: ResultSet) -> bool:
        failed = ~data.summary["survived"].astype(bool)
        return (data.manifest.get("design") in SAMPLED and len(numeric_factors(data)) >= 2
                and 0 < int(failed.sum()) < len(failed))

    def run(self, data: ResultSet, context: Context) -> Section:
        outcome = context.option(self.name, "outcome", run_outputs.FAILED)
        if outcome not in (run_outputs.FAILED, run_outputs.SURVIVED) and outcome not in data.summary:
            raise ScenarioError(f"options.regions.outcome: unknown output {outcome!r}")
        names = numeric_factors(data)
        x = data.summary[names].astype(float).reset_index(drop=True)
        y = run_outputs.values(data.summary, outcome).to_numpy()
        boxes = find_boxes(x, y, boxes=int(context.option(self.name, "boxes", 2)),
                           alpha=float(context.option(self.name, "alpha", 0.05)),
                           mass_min=float(context.option(self.name, "mass_min", 0.05)),
                           min_coverage=float(context.option(self.name, "min_coverage", 0.5)))
        summary = pd.DataFrame([{"box": i, "runs": int(b.contains(x).sum()), "cases": float(y[b.contains(x)].sum()),
                                 "coverage": b.coverage, "density": b.density, "mass": b.mass,
                                 "restricts": ", ".join(b.restricted) or "nothing"}
                                for i, b in enumerate(boxes, start=1)])
        limits = limits_table(boxes, x)
        section = Section(self.title, results={"boxes": boxes, "summary": summary, "limits": limits})
        section.text = (
            f"PRIM over {len(x)} runs and the factors {', '.join(f'`{n}`' for n in names)}; outcome "
            f"`{outcome}` (mean {y.mean():.3f} over all runs). Coverage: the share of all cases (failed runs) "
            f"inside a box; density: the share of a box's runs that are cases; mass: the share of runs inside. "
            f"Each box is the one of its peeling trajectory with the largest coverage x density (coverage at "
            f"least {context.option(self.name, 'min_coverage', 0.5)}); a further box is sought among the runs "
            f"outside the earlier ones.")
        section.tables.append(("PRIM boxes", summary.round(3)))
        section.tables.append(("Box limits per factor", limits[limits["restricted"]].round(3)))
        section.figures.append(self._figure(boxes, limits))
        return section

    def _figure(self, boxes: list[Box], limits: pd.DataFrame) -> Figure:
        fig = matplotlib.figure.Figure(figsize=(10, 3.8), layout="constrained")
        axes = fig.subplots(1, 2)
        colours = [matplotlib.colormaps["tab10"](i) for i in range(10)]
        for i, box in enumerate(boxes):
            t = box.trajectory
            axes[0].plot(t["coverage"], t["density"], marker=".", ms=3, lw=0.8, color=colours[i % 10],
                         label=f"box {i + 1}")
            axes[0].plot([box.coverage], [box.density], marker="*", ms=12, color=colours[i % 10])
        axes[0].set(xlabel="coverage", ylabel="density", title="Peeling trajectories (star: the box chosen)")
        axes[0].legend(fontsize=7)
        span = (limits["range high"] - limits["range low"]).replace(0, np.nan)
        low = (limits["low"] - limits["range low"]) / span
        high = (limits["high"] - limits["range low"]) / span
        labels = [f"box {b}: {f}" for b, f in zip(limits["box"], limits["factor"], strict=True)]
        y = np.arange(len(limits))
        axes[1].barh(y, high - low, left=low, color=[colours[(b - 1) % 10] for b in limits["box"]], alpha=0.7)
        axes[1].set_yticks(y, labels, fontsize=7)
        axes[1].set(xlim=(0, 1), xlabel="share of the factor's sampled range", title="Box limits")
        axes[1].invert_yaxis()
        return Figure("failure_regions", fig, "PRIM peeling trajectories (coverage against density) and each box's "
                      "limits as a share of each factor's sampled range.")
