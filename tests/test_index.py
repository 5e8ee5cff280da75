"""The spatial index changes the cost, never the run: indexed and brute-force paths agree bit for bit."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colony_abm import load, run
from colony_abm.core.motion.separation import ABSENT, MOVABLE, OBSTACLE, max_overlap, project

RADIUS, TOL = 0.25, 1e-3


@settings(max_examples=80, deadline=None)
@given(n=st.integers(2, 250), spread=st.floats(0.2, 8.0), limit=st.floats(3.0, 40.0),
       sweeps=st.integers(1, 60), seed=st.integers(0, 2**32 - 1))
def test_projection_through_the_grid_equals_the_scan_of_all_pairs(n, spread, limit, sweeps, seed):
    rng = np.random.default_rng(seed)
    z = spread * (rng.standard_normal(n) + 1j * rng.standard_normal(n)) + 0.8 * limit  # crowd the edge
    z[rng.random(n) < 0.05] = z[0]  # coincident robots
    role = rng.choice(np.array([ABSENT, MOVABLE, MOVABLE, MOVABLE, OBSTACLE], dtype=np.int8), size=n)
    a, b = z.copy(), z.copy()
    used_a = project(a, role, RADIUS, limit, TOL, sweeps, True)
    used_b = project(b, role, RADIUS, limit, TOL, sweeps, False)
    assert used_a == used_b
    assert np.array_equal(a, b)  # bit for bit, not approximately


def test_a_dense_jam_needing_many_sweeps_and_relistings_is_still_identical():
    rng = np.random.default_rng(5)
    z = 3.0 * (rng.random(600) + 1j * rng.random(600))  # 600 robots on 9 m^2: far too many
    role = np.full(z.size, MOVABLE, dtype=np.int8)
    a, b = z.copy(), z.copy()
    assert project(a, role, RADIUS, 100.0, TOL, 40, True) == project(b, role, RADIUS, 100.0, TOL, 40, False)
    assert np.array_equal(a, b)
    assert max_overlap(a, role, RADIUS) > 0  # unresolved after 40 sweeps: the hard case was exercised


def assert_identical(scenario, seed):
    grid = run(scenario, seed=seed, overrides={"safety.index": "grid"})
    brute = run(scenario, seed=seed, overrides={"safety.index": "brute"})
    pd.testing.assert_frame_equal(grid.timeseries, brute.timeseries, check_exact=True)
    pd.testing.assert_frame_equal(grid.events, brute.events, check_exact=True)
    assert grid.summary == brute.summary
    return grid


@pytest.mark.parametrize("safety", ["cbf", "overlap"])
@pytest.mark.parametrize("slip", [False, True])
def test_same_seed_same_run_whichever_index_crowded_swarm(slip, safety):
    # everybody forages (kappa = c_a): a rush through the nest's edge, pushes or slowed robots, pick-ups
    crowded = load("paper@150", {"time.horizon": 150.0, "time.steps": 151, "mechanism.params.kappa": 1.0,
                                 "human.recruitments": [{"time": 60.0, "count": 40, "choice": "random"}],
                                 "slips.removed_as_obstacles": slip, "sources.replacement": "new_place",
                                 "safety.filter": safety})
    result = assert_identical(crowded, seed=1)
    assert result.summary["deliveries"] >= (3 if safety == "overlap" else 2)  # the filter slows the rush


@pytest.mark.parametrize("safety", ["cbf", "overlap"])
def test_same_seed_same_run_whichever_index_paper_either_filter(short, safety):
    assert_identical(short.replace({"safety.filter": safety}), seed=4)
