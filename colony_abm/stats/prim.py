"""PRIM: boxes of factor space where an outcome (failure) is concentrated (Friedman and Fisher 1999).

Peeling: start from the box holding every point; at each step, for each
factor, try cutting off the ``alpha`` fraction of the box's points with the
lowest, or with the highest, values of that factor (for a factor with few
values, the points at its lowest or highest value); keep the cut that leaves
the highest mean outcome (the box's *density*). Stop when the box would hold
fewer than ``mass_min`` of all points. Every box along the way is kept: the
*peeling trajectory*, each box with its coverage (the share of all the cases
it holds: points with outcome 1 for a 0/1 outcome) and density.

The box reported is the box of the trajectory with the largest coverage x
density (recall x precision: peeling further gains little density for the
cases it loses, peeling less keeps points without cases) among those whose
coverage is at least ``min_coverage``. Covering: its points are
then removed and the search starts again, for up to ``boxes`` boxes, while a
box's density exceeds the rest's mean outcome by ``min_lift`` times. No
pasting step (it rarely changes a peeled box by more than one peel).

Why our own and not the EMA Workbench's: its PRIM installs scikit-learn,
statsmodels, platypus-opt and formulaic beside it; this is the algorithm in
about a hundred lines, on NumPy and pandas, for numeric factors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from colony_abm.errors import ScenarioError


@dataclass
class Box:
    """One box: its limits per factor (inclusive), and its coverage, density and mass at selection."""

    limits: dict[str, tuple[float, float]]
    coverage: float
    density: float
    mass: float
    trajectory: pd.DataFrame = field(default_factory=pd.DataFrame)  # step, coverage, density, mass
    restricted: tuple[str, ...] = ()

    def contains(self, x: pd.DataFrame) -> np.ndarray:
        """Which rows of ``x`` lie in the box."""
        inside = np.ones(len(x), dtype=bool)
        for name, (low, high) in self.limits.items():
            inside &= (x[name].to_numpy() >= low) & (x[name].to_numpy() <= high)
        return inside


def peel(x: pd.DataFrame, y: np.ndarray, alpha: float = 0.05, mass_min: float = 0.05,
         total_cases: float | None = None, total_points: int | None = None) -> list[dict]:
    """The peeling trajectory: per step, the box's limits, coverage, density and mass."""
    values = {name: x[name].to_numpy(dtype=float) for name in x.columns}
    limits = {name: (float(v.min()), float(v.max())) for name, v in values.items()}
    inside = np.ones(len(y), dtype=bool)
    cases = float(y.sum()) if total_cases is None else total_cases
    points = len(y) if total_points is None else total_points
    steps = [_step(limits, inside, y, cases, points)]
    while True:
        best = _best_cut(values, inside, y, alpha)
        if best is None or best[2].sum() < mass_min * points:
            return steps
        name, bounds, inside = best
        limits = {**limits, name: bounds}
        steps.append(_step(limits, inside, y, cases, points))


def _step(limits: dict, inside: np.ndarray, y: np.ndarray, cases: float, points: int) -> dict:
    held = float(y[inside].sum())
    return {"limits": dict(limits), "coverage": held / cases if cases else 0.0,
            "density": held / inside.sum() if inside.any() else 0.0, "mass": inside.sum() / points}


def _best_cut(values: dict[str, np.ndarray], inside: np.ndarray, y: np.ndarray, alpha: float):
    """The one-sided cut that leaves the densest box, as (factor, new bounds, new inside)."""
    best, best_density = None, -np.inf
    for name, v in values.items():
        box = v[inside]
        if np.ptp(box) == 0:
            continue
        for side in ("low", "high"):
            bounds = _cut(box, side, alpha)
            keep = inside & (v >= bounds[0]) & (v <= bounds[1])
            if keep.sum() in (0, inside.sum()):
                continue
            density = y[keep].mean()
            if density > best_density:
                best, best_density = (name, bounds, keep), density
    return best


def _cut(box: np.ndarray, side: str, alpha: float) -> tuple[float, float]:
    """The box's new bounds along one factor after cutting ``alpha`` of its points from ``side``."""
    low, high = float(box.min()), float(box.max())
    if side == "low":
        q = float(np.quantile(box, alpha))
        above = box[box > q] if q == low else box[box >= q]
        return (float(above.min()) if above.size else high, high)
    q = float(np.quantile(box, 1 - alpha))
    below = box[box < q] if q == high else box[box <= q]
    return (low, float(below.max()) if below.size else low)


def find_boxes(x: pd.DataFrame, y: np.ndarray, boxes: int = 2, alpha: float = 0.05, mass_min: float = 0.05,
               min_coverage: float = 0.5, min_lift: float = 1.5) -> list[Box]:
    """Up to ``boxes`` PRIM boxes of ``y`` (0/1 or any non-negative outcome) over the columns of ``x``."""
    y = np.asarray(y, dtype=float)
    if len(x) != y.size or y.size == 0:
        raise ScenarioError(f"prim: needs one outcome per point, got {len(x)} points and {y.size} outcomes")
    if not 0 < alpha < 0.5 or not 0 < mass_min < 1:
        raise ScenarioError(f"prim: alpha must be in (0, 0.5) and mass_min in (0, 1), got {alpha}, {mass_min}")
    found: list[Box] = []
    left = np.ones(y.size, dtype=bool)
    cases, points = float(y.sum()), y.size
    while len(found) < boxes and left.any() and y[left].sum() > 0:
        steps = peel(x[left].reset_index(drop=True), y[left], alpha, mass_min, cases, points)
        chosen = _choose(steps, min_coverage * y[left].sum() / cases)
        rest = y[left].mean()
        if chosen["density"] < min_lift * rest and found:
            break
        trajectory = pd.DataFrame([{k: s[k] for k in ("coverage", "density", "mass")} for s in steps])
        trajectory.insert(0, "step", np.arange(len(steps)))
        restricted = tuple(n for n, b in chosen["limits"].items() if b != steps[0]["limits"][n])
        box = Box(chosen["limits"], chosen["coverage"], chosen["density"], chosen["mass"], trajectory, restricted)
        found.append(box)
        left &= ~box.contains(x)
    return found


def _choose(steps: list[dict], min_coverage: float) -> dict:
    eligible = [s for s in steps if s["coverage"] >= min_coverage - 1e-12] or steps[:1]
    return max(eligible, key=lambda s: (round(s["coverage"] * s["density"], 12), s["coverage"]))
