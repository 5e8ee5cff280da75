"""The safety step: no overlap above the tolerance, nobody outside the arena."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from colony_abm.core.model import ColonyModel
from colony_abm.core.motion.separation import ABSENT, MOVABLE, OBSTACLE, max_overlap, project

RADIUS, LIMIT, TOL = 0.25, 29.75, 1e-3


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 60), spread=st.floats(0.3, 6.0), seed=st.integers(0, 2**32 - 1))
def test_projection_leaves_no_overlap_above_the_tolerance_and_nobody_outside(n, spread, seed):
    rng = np.random.default_rng(seed)
    z = spread * (rng.standard_normal(n) + 1j * rng.standard_normal(n)) + 27.0  # crowd the edge
    role = np.full(n, MOVABLE, dtype=np.int8)
    project(z, role, RADIUS, LIMIT, TOL, 500)
    assert max_overlap(z, role, RADIUS) <= TOL
    assert np.abs(z).max() <= LIMIT + 1e-12


def test_overlapping_pair_is_pushed_apart_along_the_centre_line():
    z = np.array([0.0 + 0j, 0.3 + 0j])
    role = np.full(2, MOVABLE, dtype=np.int8)
    project(z, role, RADIUS, LIMIT, TOL, 50)
    assert z[0].imag == 0 and z[1].imag == 0
    assert (z[0] + z[1]) / 2 == 0.15  # both moved by half the overlap (plus slack)
    assert z[1].real - z[0].real >= 2 * RADIUS


def test_coincident_robots_are_separated():
    z = np.zeros(3, dtype=complex)
    role = np.full(3, MOVABLE, dtype=np.int8)
    project(z, role, RADIUS, LIMIT, TOL, 50)
    assert max_overlap(z, role, RADIUS) <= TOL


def test_obstacles_block_but_never_move_and_absent_robots_take_no_part():
    z = np.array([0.0 + 0j, 0.2 + 0j, 0.1 + 0j])
    role = np.array([OBSTACLE, MOVABLE, ABSENT], dtype=np.int8)
    project(z, role, RADIUS, LIMIT, TOL, 50)
    assert z[0] == 0.0 and z[2] == 0.1
    assert abs(z[1]) >= 2 * RADIUS


def test_in_whole_runs_no_step_leaves_an_overlap_or_a_robot_outside(paper, watch):
    crowded = paper.replace({"robots.count": 40, "time.horizon": 400.0, "time.steps": 401,
                             "energy.initial": 10.0})
    worst, farthest = [], []

    def measure(m, k):
        role = m.role
        worst.append(max_overlap(m.swarm.z, role, m.scenario.robots.radius))
        farthest.append(np.abs(m.swarm.z[role == MOVABLE]).max())

    model = ColonyModel(crowded, seed=2)
    watch(model, measure)
    model.run()
    assert model.unresolved_steps == 0
    assert max(worst) <= crowded.safety.tolerance
    assert max(farthest) <= crowded.arena.radius - crowded.robots.radius + 1e-12
