"""PRIM finds a planted box: its limits, coverage and density, and the peeling trajectory."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from colony_abm.errors import ScenarioError
from colony_abm.stats.prim import find_boxes, peel

PLANTED = {"a": (0.2, 0.6), "b": (0.5, 0.9)}  # c is free


def planted(n: int = 3000, seed: int = 4, inside_rate: float = 0.9, outside_rate: float = 0.03):
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    x = pd.DataFrame(rng.random((n, 3)), columns=["a", "b", "c"])
    inside = np.all([(x[k] >= lo) & (x[k] <= hi) for k, (lo, hi) in PLANTED.items()], axis=0)
    y = (rng.random(n) < np.where(inside, inside_rate, outside_rate)).astype(float)
    return x, y, inside


def test_prim_recovers_a_planted_box_within_ten_percent_of_each_range():
    x, y, _ = planted()
    box = find_boxes(x, y, boxes=1)[0]
    for name, (low, high) in PLANTED.items():
        assert box.limits[name][0] == pytest.approx(low, abs=0.1)
        assert box.limits[name][1] == pytest.approx(high, abs=0.1)
    assert set(box.restricted) <= {"a", "b", "c"} and {"a", "b"} <= set(box.restricted)
    assert box.limits["c"][1] - box.limits["c"][0] > 0.8  # the free factor is left (nearly) whole
    assert box.density == pytest.approx(y[box.contains(x)].mean())
    assert box.coverage == pytest.approx(y[box.contains(x)].sum() / y.sum())
    assert box.density > 0.8 and box.coverage > 0.7


def test_the_peeling_trajectory_starts_with_every_point_and_gains_density():
    x, y, _ = planted()
    steps = peel(x, y, alpha=0.05, mass_min=0.05)
    assert steps[0]["coverage"] == 1.0 and steps[0]["mass"] == 1.0
    assert steps[0]["density"] == pytest.approx(y.mean())
    assert steps[-1]["mass"] >= 0.05 and steps[-1]["density"] > 0.8
    assert all(b["mass"] < a["mass"] for a, b in itertools.pairwise(steps))


def test_covering_finds_a_second_planted_box():
    rng = np.random.default_rng(np.random.SeedSequence(8))
    x = pd.DataFrame(rng.random((4000, 2)), columns=["a", "b"])
    one = (x["a"] < 0.25) & (x["b"] < 0.25)
    two = (x["a"] > 0.7) & (x["b"] > 0.7)
    y = (rng.random(len(x)) < np.where(one | two, 0.95, 0.02)).astype(float)
    boxes = find_boxes(x, y, boxes=3)
    assert len(boxes) >= 2
    corners = sorted((round(b.limits["a"][0], 1), round(b.limits["b"][0], 1)) for b in boxes[:2])
    assert corners[0] == (0.0, 0.0) and corners[1][0] == pytest.approx(0.7, abs=0.1)


def test_outcomes_of_another_length_are_refused():
    x, y, _ = planted(100)
    with pytest.raises(ScenarioError, match="one outcome per point"):
        find_boxes(x, y[:-1])
