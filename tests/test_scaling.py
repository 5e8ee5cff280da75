"""Scaling a colony to N robots keeps its densities; robots start apart."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colony_abm import load
from colony_abm.config import geometry
from colony_abm.config.scaling import scaled, split_name
from colony_abm.core.world import layout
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
    from colony_abm.core.motion.separation import MOVABLE, max_overlap_indexed

    role = np.full(n, MOVABLE, dtype=np.int8)
    assert max_overlap_indexed(z, role, 2 * s.robots.radius) <= 1e-9  # >= 4 r apart


def test_more_robots_than_the_nest_holds_is_refused(paper):
    with pytest.raises(ScenarioError, match=r"robots\.count"):
        paper.replace({"robots.count": geometry.capacity(5.0, 0.25) + 1})


# ---------------------------------------------------------------- a colony with a survey (issue 16)


def survey_demand(s) -> float:
    """Coverage the colony must restore per robot per second: cells x decay / N."""
    return s.survey_cells * s.tasks.survey.decay / s.robots.count


@pytest.mark.parametrize("n", [6, 24, 100, 1000, 10_000])
def test_a_scaled_survey_keeps_its_cells_and_the_base_s_demand_per_robot(n):
    base, big = load("paper_two_tasks"), load(f"paper_two_tasks@{n}")
    assert survey_demand(big) == pytest.approx(survey_demand(base), rel=1e-12)
    same = ("cell", "initial", "floor", "search_radius", "patrol", "release")
    assert [getattr(big.tasks.survey, k) for k in same] == [getattr(base.tasks.survey, k) for k in same]
    assert big.tasks.names == base.tasks.names and big.mechanism == base.mechanism


@pytest.mark.parametrize("n", [12, 100, 1000, 10_000])
def test_the_cells_grow_with_the_area_that_is_with_n(n):
    # a cell counts when its centre lies in the annulus r0 < |c| < R (R less a robot's radius): every cell
    # inside the annulus shrunk by half a diagonal counts, and every counted one lies inside it grown as much
    s = load(f"paper_two_tasks@{n}")
    side, half_diagonal = s.tasks.survey.cell, s.tasks.survey.cell / math.sqrt(2)
    outer, inner = s.arena.radius - s.robots.radius, s.arena.nest_radius
    fewest = math.pi * ((outer - half_diagonal) ** 2 - (inner + half_diagonal) ** 2) / side**2
    most = math.pi * ((outer + half_diagonal) ** 2 - (inner - half_diagonal) ** 2) / side**2
    assert fewest <= s.survey_cells <= most
    area = math.pi * (s.arena.radius**2 - s.arena.nest_radius**2)
    assert area / n == pytest.approx(math.pi * (30.0**2 - 5.0**2) / 12, rel=1e-12)  # the area per robot
    if n >= 100:  # the boundary's share falls as 1 / sqrt(N): cells per robot within 4 % of each other
        assert s.survey_cells / n == pytest.approx(2.32, rel=0.04)


def test_the_scaled_decay_is_the_base_s_times_its_cells_per_robot_over_the_scaled_ones():
    from colony_abm.config.scaling import survey_decay

    base = load("paper_two_tasks")
    assert (base.survey_cells, load("paper_two_tasks@100").survey_cells) == (32, 236)
    assert survey_decay(base, load("paper_two_tasks@100")) == pytest.approx(0.003 * (32 / 12) / (236 / 100))
    assert load("paper_two_tasks@12") == scaled(base, 12)
    assert load("paper_two_tasks@12").tasks == base.tasks  # N0 robots: the base's own survey


@pytest.mark.parametrize("n", [12, 100, 1000, 10_000])
def test_a_one_task_scaled_colony_has_no_survey_to_scale(paper, n):
    assert load(f"paper@{n}").tasks == paper.tasks


@pytest.mark.parametrize("n", [100, 1000])
def test_scaled_two_task_colonies_run_with_their_scaled_survey(n):
    from colony_abm.runs.simulation import run

    s = load(f"paper_two_tasks@{n}", {"time.horizon": 60.0, "time.steps": 61})
    result = run(s, seed=0)
    ts = result.timeseries
    assert (ts["n_present"] == n).all() and result.summary["t_end"] == pytest.approx(60.0)
    # no cell is visited yet at t = 0 and every one decays alike: the signal at the second step is one dt's decay
    assert ts["theta_survey"].iloc[1] == pytest.approx(s.tasks.survey.decay * s.time.dt, rel=0.05)
    assert ts["n_task_survey"].max() >= 1  # the mechanism sends surveyors
