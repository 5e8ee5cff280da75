"""Sensitivity indices: Sobol' first-order and total indices, Morris elementary effects (SALib's estimators).

Both take one output value per design point, in design order (see
:mod:`colony_abm.batch.sampling`): :func:`point_outputs` turns a summary
table (one row per run, replicates of a point next to each other) into that
vector by averaging each point's replicates, so P(fail) at a point is the
fraction of its replicates that failed.

- :func:`sobol_indices`: Saltelli's estimators (Jansen's for the total
  index), as SALib's ``analyze.sobol`` computes them; the interval is
  estimate +- z * the standard deviation over ``resamples`` bootstrap
  resamples of the base points (SALib's ``S1_conf``, ``ST_conf``).
- :func:`morris_effects`: per factor, mu (mean elementary effect), mu* (mean
  of its absolute value), sigma (its standard deviation) and a bootstrap
  interval of mu*, as SALib's ``analyze.morris``. Effects are per unit of the
  factor's range (the design is on the unit cube), so factors compare. The
  interval of mu* is clipped at 0 (mu* is never negative).

Why SALib: it is the reference implementation that modellers cite, its
estimators are tested against analytic cases, and its sampling and analysis
agree on the order of points. It is used on the unit cube only; mapping to
factor values is the design's (:mod:`colony_abm.batch.design`).
The bootstrap draws come from a seed (``default_rng(SeedSequence(seed))``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.errors import ScenarioError


def problem(d: int) -> dict[str, Any]:
    """SALib's problem over the unit cube of ``d`` factors (named x0, x1, ...), which samples and estimators share."""
    return {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}


def point_outputs(summary: pd.DataFrame, output: pd.Series, replicates: int, points: int) -> np.ndarray:
    """The mean of ``output`` over each design point's replicates (point = run // replicates).

    Refuse a design with a point that has no finished run (the estimators need every point).
    """
    point = summary["run"].to_numpy() // replicates
    frame = pd.DataFrame({"point": point, "y": output.to_numpy(dtype=float)})
    means = frame.groupby("point")["y"].mean().reindex(range(points))
    missing = int(means.isna().sum())
    if missing:
        raise ScenarioError(f"sensitivity: {missing} of {points} design points have no finished run with a value "
                            f"(runs failed or not done); --resume the batch first")
    return means.to_numpy()


def _generator(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed))


def sobol_indices(names: Sequence[str], y: np.ndarray, resamples: int = 200, level: float = 0.95,
                  seed: int = 0) -> pd.DataFrame:
    """S1 and ST per factor with their bootstrap intervals, from a Saltelli design's outputs."""
    from SALib.analyze import sobol

    d = len(names)
    if y.size % (d + 2) or y.size < 2 * (d + 2):
        raise ScenarioError(f"sensitivity: a saltelli design of {d} factors has a multiple of {d + 2} points "
                            f"(at least two base points), got {y.size}")
    if np.ptp(y) == 0:
        return _constant(names, ("S1", "ST"))
    with warnings.catch_warnings():  # a bootstrap resample of few points may be constant: its index is 0
        warnings.filterwarnings("ignore", message="Constant values encountered")
        found = sobol.analyze(problem(d), y, calc_second_order=False, num_resamples=resamples,
                              conf_level=level, seed=_generator(seed))
    table = pd.DataFrame({"factor": list(names)})
    for index in ("S1", "ST"):
        table[index] = found[index]
        table[f"{index} low"] = found[index] - found[f"{index}_conf"]
        table[f"{index} high"] = found[index] + found[f"{index}_conf"]
    return table


def morris_effects(names: Sequence[str], unit: np.ndarray, y: np.ndarray, levels: int = 4,
                   resamples: int = 200, level: float = 0.95, seed: int = 0) -> pd.DataFrame:
    """mu, mu*, sigma per factor (and mu*'s bootstrap interval), from a Morris design's outputs."""
    from SALib.analyze import morris

    d = len(names)
    if unit.shape != (y.size, d) or y.size % (d + 1):
        raise ScenarioError(f"sensitivity: a morris design of {d} factors has a multiple of {d + 1} points, "
                            f"got {y.size}")
    if np.ptp(y) == 0:
        return _constant(names, ("mu", "mu*", "sigma"))
    found = morris.analyze(problem(d), unit, y, num_resamples=resamples, conf_level=level,
                           num_levels=levels, seed=_generator(seed))
    conf = np.asarray(found["mu_star_conf"], dtype=float)
    return pd.DataFrame({"factor": list(names), "mu": np.asarray(found["mu"], dtype=float),
                         "mu*": np.asarray(found["mu_star"], dtype=float),
                         "mu* low": np.maximum(0.0, np.asarray(found["mu_star"], dtype=float) - conf),
                         "mu* high": np.asarray(found["mu_star"], dtype=float) + conf,
                         "sigma": np.asarray(found["sigma"], dtype=float)})


def _constant(names: Sequence[str], indices: Sequence[str]) -> pd.DataFrame:
    """An output that never varies: every index is 0 (no factor moves it), with a zero-width interval."""
    table = pd.DataFrame({"factor": list(names)})
    for index in indices:
        table[index] = 0.0
        if index != "sigma" and index != "mu":
            table[f"{index} low"] = 0.0
            table[f"{index} high"] = 0.0
    return table
