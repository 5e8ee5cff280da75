"""The spatial index finds exactly what a scan of all points finds."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from colony_abm.core.motion import spatial
from colony_abm.core.motion.foraging import _nearest
from colony_abm.core.motion.separation import ABSENT, MOVABLE, OBSTACLE, max_overlap, max_overlap_indexed

points = st.builds(
    lambda n, spread, seed, cell: (np.random.default_rng(seed), n, spread, cell),
    st.integers(1, 300), st.floats(0.5, 200.0), st.integers(0, 2**32 - 1), st.floats(0.2, 10.0))


def cloud(rng, n, spread):
    z = spread * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    z[rng.random(n) < 0.1] = z[0]  # coincident points
    return z


@settings(max_examples=80, deadline=None)
@given(points)
def test_neighbours_are_every_point_of_the_3x3_cells_ascending_and_hold_all_within_a_cell(case):
    rng, n, spread, cell = case
    z = cloud(rng, n, spread)
    include = rng.random(n) < 0.8
    grid = spatial.build(z, include, cell)
    out = np.empty(n, dtype=np.int64)
    cx, cy = np.floor(z.real / cell), np.floor(z.imag / cell)
    for i in rng.choice(n, size=min(n, 20), replace=False):
        count = spatial.neighbours(grid, z[i], i, out)
        found = out[:count]
        expected = [j for j in range(i + 1, n) if include[j]
                    and abs(cx[j] - cx[i]) <= 1 and abs(cy[j] - cy[i]) <= 1]
        assert found.tolist() == expected
        near = {j for j in range(i + 1, n) if include[j] and abs(z[j] - z[i]) <= cell}
        assert near <= set(found.tolist())


@settings(max_examples=80, deadline=None)
@given(points)
def test_nearest_within_the_cell_is_the_scan_s_nearest_ties_to_the_lowest_index(case):
    rng, n, spread, cell = case
    sources = np.round(cloud(rng, n, spread), 1)  # rounding makes ties
    sources[rng.random(n) < 0.2] = complex(np.inf, np.inf)  # away
    present = np.isfinite(sources.real)
    grid = spatial.build(sources, present, cell)
    for p in np.round(cloud(rng, 30, spread), 1):
        j, d = spatial.nearest(grid, sources, p, cell)
        k, e = _nearest(p, sources)
        if e <= cell:
            assert (j, d) == (k, e)
        else:
            assert (j, d) == (-1, np.inf)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 400), spread=st.floats(0.3, 30.0), seed=st.integers(0, 2**32 - 1))
def test_indexed_largest_overlap_equals_the_scan_s(n, spread, seed):
    rng = np.random.default_rng(seed)
    z = cloud(rng, n, spread)
    role = rng.choice(np.array([ABSENT, MOVABLE, MOVABLE, OBSTACLE], dtype=np.int8), size=n)
    assert max_overlap_indexed(z, role, 0.25) == max_overlap(z, role, 0.25)


@settings(max_examples=80, deadline=None)
@given(points, st.integers(0, 6), st.floats(0.0, 1.0))
def test_the_points_within_reach_of_a_block_come_ascending_as_a_scan_finds_them(case, k, moved):
    """``within``: the block's points (their grid cells) whose current place is within reach, few or many."""
    rng, n, spread, cell = case
    z = cloud(rng, n, spread)
    include = rng.random(n) < 0.9
    grid = spatial.build(z, include, cell)
    seen = z + moved * cell * (rng.random(n) - 0.5)  # where the points are now (the grid has them at z)
    out, marks = np.empty(n, dtype=np.int64), np.zeros((n + 63) // 64, dtype=np.uint64)
    cx, cy = np.floor(z.real / cell).astype(int), np.floor(z.imag / cell).astype(int)
    for i in rng.choice(n, size=min(n, 10), replace=False):
        reach = cell * (k + 1) * rng.random()
        count = spatial.within(grid, cx[i], cy[i], k, seen[i], reach * reach, seen, i, out, marks)
        expected = [j for j in range(n) if j != i and include[j] and abs(cx[j] - cx[i]) <= k
                    and abs(cy[j] - cy[i]) <= k and squared(seen[j] - seen[i]) <= reach * reach]
        assert out[:count].tolist() == expected
        assert not marks.any()  # cleared for the next call


def squared(d: complex) -> float:
    return d.real * d.real + d.imag * d.imag


def test_a_crowded_block_s_points_come_ascending_from_the_bitmap():
    rng = np.random.default_rng(7)
    z = 5.0 * (rng.random(1000) + 1j * rng.random(1000))  # 40 points a unit cell
    grid = spatial.build(z, np.ones(1000, dtype=bool), 1.0)
    out, marks = np.empty(1000, dtype=np.int64), np.zeros(16, dtype=np.uint64)
    count = spatial.within(grid, 2, 2, 3, z[0], 4.0, z, 0, out, marks)
    expected = [j for j in range(1, 1000) if squared(z[j] - z[0]) <= 4.0]
    assert count > spatial.SMALL and out[:count].tolist() == expected and not marks.any()
