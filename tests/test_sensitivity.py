"""Sensitivity indices on analytic cases, through the design and estimator code the colony's batches use."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from colony_abm.batch import design, sampling
from colony_abm.errors import ScenarioError
from colony_abm.stats.sensitivity import morris_effects, point_outputs, sobol_indices

A, B = 7.0, 0.1  # the Ishigami function's usual constants
FACTORS = {name: {"low": -math.pi, "high": math.pi} for name in ("x1", "x2", "x3")}


def ishigami(x1: np.ndarray, x2: np.ndarray, x3: np.ndarray) -> np.ndarray:
    return np.sin(x1) + A * np.sin(x2) ** 2 + B * x3**4 * np.sin(x1)


def analytic() -> tuple[dict[str, float], dict[str, float]]:
    """Ishigami's first-order and total indices (Homma and Saltelli 1996)."""
    v1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return {"x1": v1 / v, "x2": v2 / v, "x3": 0.0}, {"x1": (v1 + v13) / v, "x2": v2 / v, "x3": v13 / v}


def as_summary(points: list[dict[str, float]], replicates: int = 1) -> tuple[pd.DataFrame, pd.Series]:
    """A summary table as a batch writes it (run = point x replicates + replicate) and the output."""
    frame = pd.DataFrame(points).loc[np.repeat(np.arange(len(points)), replicates)].reset_index(drop=True)
    frame.insert(0, "run", np.arange(len(frame)))
    return frame, pd.Series(ishigami(frame["x1"], frame["x2"], frame["x3"]))


def test_sobol_indices_of_ishigami_are_within_005_of_the_analytic_values():
    points = design.points(design.Design("saltelli", 2048), FACTORS, root_seed=11)
    summary, y = as_summary(points)
    table = sobol_indices(list(FACTORS), point_outputs(summary, y, 1, len(points)), seed=3).set_index("factor")
    first, total = analytic()
    for name in FACTORS:
        assert table.loc[name, "S1"] == pytest.approx(first[name], abs=0.05)
        assert table.loc[name, "ST"] == pytest.approx(total[name], abs=0.05)
        assert table.loc[name, "ST low"] <= total[name] <= table.loc[name, "ST high"] + 0.02


def test_replicates_of_a_point_are_averaged_before_the_estimator():
    points = design.points(design.Design("saltelli", 8), FACTORS, root_seed=1)
    summary, y = as_summary(points, replicates=3)
    means = point_outputs(summary, y, 3, len(points))
    assert len(means) == len(points) == 8 * 5
    assert means[4] == pytest.approx(ishigami(*(points[4][n] for n in FACTORS)))


def exact_mu_star(levels: int) -> dict[str, float]:
    """Ishigami's mu* over every step of the Morris grid (the value the trajectories estimate)."""
    grid = np.arange(levels) / (levels - 1)
    delta = levels / (2 * (levels - 1))
    out = {}
    for i, name in enumerate(FACTORS):
        effects = []
        for x in itertools.product(grid, repeat=3):
            if x[i] + delta <= 1 + 1e-9:
                low, high = np.array(x), np.array(x)
                high[i] += delta
                f = [float(ishigami(*(-math.pi + 2 * math.pi * p))) for p in (low, high)]
                effects.append(abs(f[1] - f[0]) / delta)
        out[name] = float(np.mean(effects))
    return out


def test_morris_ranks_ishigami_factors_in_the_exact_order():
    # On an 8-level grid the exact mu* are x1 7.96, x3 5.72, x2 3.23: a clear order.
    exact = exact_mu_star(8)
    assert sorted(exact, key=exact.get, reverse=True) == ["x1", "x3", "x2"]
    points = design.points(design.Design("morris", 60), FACTORS, root_seed=5, options={"levels": 8})
    summary, y = as_summary(points)
    spec = sampling.Spec("morris", 60, tuple(FACTORS), 5, levels=8)
    table = morris_effects(list(FACTORS), spec.unit(), point_outputs(summary, y, 1, len(points)), levels=8, seed=2)
    assert table.sort_values("mu*", ascending=False)["factor"].tolist() == ["x1", "x3", "x2"]
    found = table.set_index("factor")
    for name in FACTORS:
        assert found.loc[name, "mu*"] == pytest.approx(exact[name], rel=0.25)
    assert found.loc["x3", "sigma"] > found.loc["x3", "mu*"] * 0.8  # x3 acts only through x1 (interaction)


def test_the_unit_sample_is_a_function_of_its_spec():
    spec = sampling.Spec("saltelli", 16, ("a", "b"), 9)
    assert np.array_equal(spec.unit(), sampling.Spec.from_dict(spec.to_dict()).unit())
    assert spec.unit().shape == (spec.points, 2) == (16 * 4, 2)
    assert not np.array_equal(spec.unit(), sampling.Spec("saltelli", 16, ("a", "b"), 10).unit())


def test_a_point_without_a_finished_run_is_refused():
    points = design.points(design.Design("saltelli", 4), FACTORS, root_seed=1)
    summary, y = as_summary(points)
    with pytest.raises(ScenarioError, match="1 of 20 design points have no finished run"):
        point_outputs(summary.iloc[1:], y.iloc[1:], 1, len(points))


def test_an_output_that_never_varies_has_zero_indices():
    table = sobol_indices(["a", "b"], np.ones(16))
    assert table[["S1", "ST", "S1 low", "ST high"]].eq(0).all().all()


@pytest.mark.parametrize(("kind", "factors", "count", "options", "message"), [
    ("saltelli", FACTORS, 100, {}, "design.count: a saltelli design needs a power of 2"),
    ("saltelli", {"x1": FACTORS["x1"]}, 8, {}, "needs at least two factors"),
    ("morris", {"x1": FACTORS["x1"], "m": ["a", "b"]}, 8, {}, "factors.m: a morris design needs a range"),
    ("morris", FACTORS, 8, {"levels": 5}, "design.levels: must be an even integer"),
    ("saltelli", FACTORS, 8, {"levels": 4}, "design.levels: only for a morris design"),
    ("morris", FACTORS, 1, {}, "at least 2 trajectories"),
])
def test_a_design_the_estimators_cannot_use_is_refused(kind, factors, count, options, message):
    with pytest.raises(ScenarioError, match=message):
        design.points(design.Design(kind, count), factors, root_seed=0, options=options)
