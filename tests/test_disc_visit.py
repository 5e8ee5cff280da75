"""The disc graph's two visits of its pairs: cell by cell (counting) is robot by robot, value for value.

``beliefs.visit_cells`` (sorted cells, each pair tested once) replaced
``beliefs.visit_robots`` (the hashed grid around each robot in index order)
for the ``count`` estimate; gossip keeps visit_robots, whose order defines
its sums. Every belief, stamp and statistic must be the same float, on
constructed swarms (crowds, lines on the cells' edges, removed robots) and
on the swarms of a simulated ``paper@400`` run.
"""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm.config import load
from colony_abm.core.information import beliefs
from colony_abm.core.information.state import Beliefs
from colony_abm.core.model import ColonyModel

IDLE, FORAGE, RETURN, REMOVED = 0, 1, 2, 3


def held_for(z: np.ndarray, theta: str, radius: float = 5.0, seed: int = 0) -> Beliefs:
    scenario = load("paper", {"information.model": "local", "information.theta": theta,
                              "information.radius": radius, "robots.count": 12})
    held = Beliefs(scenario, 1.0, 0.5, 0)
    rng = np.random.default_rng(seed)
    held.rows = np.zeros((beliefs.ROWS, z.size))
    held.rows[beliefs.STAMP] = np.floor(rng.uniform(0, 4, z.size))  # ties among the freshest readings
    held.rows[beliefs.THETA] = rng.uniform(0, 1, z.size)
    held.scratch = np.zeros(beliefs.scratch_size(z.size), dtype=np.int64)
    return held


def both_visits(z: np.ndarray, status: np.ndarray, theta: str, radius: float = 5.0) -> tuple[Beliefs, Beliefs]:
    """The same swarm updated by each visit (from the same beliefs)."""
    by_cells, by_robots = held_for(z, theta, radius), held_for(z, theta, radius)
    present = int(np.count_nonzero(status != REMOVED))
    assert beliefs.visit_cells(9.0, z, status, 0.7, present, by_cells.settings, by_cells.rows, by_cells.scratch)
    beliefs.visit_robots(9.0, z, status, 0.7, present, by_robots.settings, by_robots.rows, by_robots.scratch)
    return by_cells, by_robots


def assert_same(a: Beliefs, b: Beliefs) -> None:
    assert np.array_equal(a.rows[[beliefs.N, beliefs.THETA, beliefs.STAMP]],
                          b.rows[[beliefs.N, beliefs.THETA, beliefs.STAMP]])
    assert a.settings.tolist() == b.settings.tolist()


def crowd(rng: np.random.Generator, size: int) -> np.ndarray:
    """Half the swarm packed in a 12 m disc, the rest spread over 200 m."""
    packed = 12 * np.sqrt(rng.uniform(0, 1, size // 2)) * np.exp(2j * np.pi * rng.uniform(0, 1, size // 2))
    spread = rng.uniform(-100, 100, size - size // 2) + 1j * rng.uniform(-100, 100, size - size // 2)
    return np.concatenate([packed, spread])


@pytest.mark.parametrize("theta", ["beacon", "carried"])
@pytest.mark.parametrize("seed", range(4))
def test_counting_by_cells_is_counting_robot_by_robot(seed, theta):
    rng = np.random.default_rng(seed)
    z = crowd(rng, 2000)
    status = rng.integers(0, 4, z.size).astype(np.int8)
    assert_same(*both_visits(z, status, theta))


@pytest.mark.parametrize("theta", ["beacon", "carried"])
def test_robots_exactly_a_radius_apart_on_the_cells_edges_hear_each_other_in_both(theta):
    grid = (np.arange(30) * 2.5)[:, None] + 1j * (np.arange(30) * 2.5)[None, :]  # every other on a cell's edge
    z = grid.ravel()
    status = np.where(np.arange(z.size) % 3 == 0, FORAGE, IDLE).astype(np.int8)
    by_cells, by_robots = both_visits(z, status, theta)
    assert_same(by_cells, by_robots)
    assert by_cells.settings[beliefs.COMPONENTS] == 1
    assert by_cells.settings[beliefs.DEGREE] > 8  # (the 5 m neighbours, the diagonals at 3.5 m)


def test_a_swarm_of_separate_groups_counts_its_components_in_both():
    groups = np.concatenate([c + np.arange(40) * 0.3 for c in (0, 20, 40j, 100 + 100j)])  # 0.3 m apart
    status = np.full(groups.size, IDLE, dtype=np.int8)
    status[::7] = REMOVED
    by_cells, by_robots = both_visits(groups, status, "beacon")
    assert_same(by_cells, by_robots)
    assert by_cells.settings[beliefs.COMPONENTS] == 4  # four lines of 12 m, 8 m or more apart


def test_a_swarm_spread_too_far_for_a_dense_grid_is_visited_robot_by_robot():
    z = np.array([0, 1, 1e6, 1e6 + 1j] * 30, dtype=np.complex128) + np.arange(120) * 1e-3
    status = np.full(z.size, FORAGE, dtype=np.int8)
    held = held_for(z, "beacon")
    assert not beliefs.visit_cells(9.0, z, status, 0.7, z.size, held.settings, held.rows, held.scratch)
    stepped, visited = held_for(z, "beacon"), held_for(z, "beacon")
    beliefs.disc_step(9.0, z, status, 0.7, z.size, stepped.settings, stepped.rows, stepped.scratch)
    beliefs.visit_robots(9.0, z, status, 0.7, z.size, visited.settings, visited.rows, visited.scratch)
    assert_same(stepped, visited)


@pytest.mark.parametrize("theta", ["beacon", "carried"])
def test_counting_by_cells_is_counting_robot_by_robot_on_a_simulated_swarm(theta):
    model = ColonyModel("paper@400", seed=2, **{"time.horizon": 400.0, "time.steps": 401,
                                                 "information.model": "local", "information.theta": theta})
    compared = 0
    while model.running:
        model.step()
        if model.current_step % 40 == 0:
            z, status = model.swarm.z.copy(), model.swarm.codes[0].copy()
            by_cells, by_robots = held_for(z, theta), held_for(z, theta)
            for held in (by_cells, by_robots):
                held.rows[:] = model.beliefs.rows  # the run's beliefs and stamps
            present = int(np.count_nonzero(status != REMOVED))
            assert beliefs.visit_cells(9.0, z, status, 0.7, present, by_cells.settings, by_cells.rows,
                                       by_cells.scratch)
            beliefs.visit_robots(9.0, z, status, 0.7, present, by_robots.settings, by_robots.rows, by_robots.scratch)
            assert_same(by_cells, by_robots)
            compared += 1
    assert compared >= 5
