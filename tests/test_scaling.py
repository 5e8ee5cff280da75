"""Scaling a colony to N robots keeps its densities; robots start apart."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colony_abm import load
from colony_abm.config.scaling import scaled, split_name
from colony_abm.core import layout
from colony_abm.errors import ScenarioError


def densities(s):
    area = math.pi * s.arena.radius**2
    nest = math.pi * s.arena.nest_radius**2
    annulus = math.pi * (s.arena.radius**2 - s.source_inner_radius**2)
    n = s.robots.count
    return {
        "robots per arena m2": n / area, "robots per nest m2": n / nest,
        "sources per robot": s.sources.count / n, "capacity per robot": s.energy.capacity / n,
        "initial per robot": s.energy.initial / n, "trickle per robot": s.energy.trickle_loss / n,
        "recruited fraction": s.human.recruitments[0].count / n,
        "sources per annulus m2": s.sources.count / annulus,
        "noise at the inner edge": s.sources.memory_noise * s.source_inner_radius,
    }


@pytest.mark.parametrize("n", [12, 100, 1000, 10_000])
def test_scaled_paper_keeps_the_paper_densities(paper, n):
    base, big = densities(paper), densities(load(f"paper@{n}"))
    for key in base:
        tolerance = 0.1 if key == "sources per annulus m2" else 1e-9  # the annulus keeps its 5 m gap
        assert big[key] == pytest.approx(base[key], rel=tolerance), key
    s = load(f"paper@{n}")
    assert s.source_inner_radius - s.arena.nest_radius == pytest.approx(5.0)
    assert (s.robots.radius, s.robots.max_speed, s.robots.sensing_horizon, s.sources.energy) == (
        paper.robots.radius, paper.robots.max_speed, paper.robots.sensing_horizon, paper.sources.energy)


def test_a_name_with_at_n_scales_any_scenario(paper):
    s = load("paper@1000", {"time.horizon": 60.0, "time.steps": 61})
    assert s.name == "paper@1000" and s.robots.count == 1000 and s.time.horizon == 60.0
    assert s == scaled(paper, 1000).replace({"time.horizon": 60.0, "time.steps": 61})
    assert split_name("paper") is None


@pytest.mark.parametrize("bad", ["paper@x", "paper@0", "nopreset@100"])
def test_bad_scaled_names_are_one_line_errors(bad):
    with pytest.raises(ScenarioError):
        load(bad)


def test_recruitments_by_ids_can_not_be_scaled(paper):
    ids = {"time": 9.0, "count": 2, "choice": "ids", "ids": [0, 1]}
    by_ids = paper.replace({"human.recruitments": [ids]})
    with pytest.raises(ScenarioError, match="ids"):
        scaled(by_ids, 100)


def test_the_paper_s_twelve_robots_start_on_its_one_ring(paper):
    z = layout.start_positions(12, 5.0, 0.25)
    np.testing.assert_array_equal(z, 4.5 * np.exp(2j * np.pi * np.arange(1, 13) / 12))


@pytest.mark.parametrize("n", [12, 40, 500, 10_000])
def test_many_robots_start_in_the_nest_a_body_width_apart(n):
    s = load(f"paper@{n}")
    z = layout.start_positions(n, s.arena.nest_radius, s.robots.radius)
    assert np.abs(z).max() <= s.arena.nest_radius - 2 * s.robots.radius + 1e-12
    from colony_abm.core.separation import MOVABLE, max_overlap_indexed

    role = np.full(n, MOVABLE, dtype=np.int8)
    assert max_overlap_indexed(z, role, 2 * s.robots.radius) <= 1e-9  # >= 4 r apart


def test_more_robots_than_the_nest_holds_is_refused(paper):
    with pytest.raises(ScenarioError, match=r"robots\.count"):
        paper.replace({"robots.count": layout.capacity(5.0, 0.25) + 1})
