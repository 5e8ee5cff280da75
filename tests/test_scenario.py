"""Scenarios: every quantity a validated parameter, TOML files, presets, overrides."""

from __future__ import annotations

import pytest

from colony_abm import load
from colony_abm.config import parse_override, presets
from colony_abm.errors import ScenarioError


def test_the_paper_preset_has_the_published_simulations_values(paper):
    assert (paper.arena.radius, paper.arena.nest_radius) == (30.0, 5.0)
    assert (paper.robots.count, paper.robots.radius, paper.robots.max_speed) == (12, 0.25, 1.0)
    assert paper.robots.sensing_horizon == 5.0 and paper.source_inner_radius == 10.0
    assert (paper.energy.capacity, paper.energy.initial, paper.energy.trickle_loss) == (100.0, 50.0, 0.1)
    assert paper.time.dt == pytest.approx(1800 / 1799)
    assert paper.mechanism.params == {"cost": 1.0, "kappa": 0.25, "lambda": 5.5}
    assert not any(vars(paper.slips).values()), "the published slips are off in paper"


def test_presets_are_listed():
    assert "paper" in presets()


def test_overrides_use_dotted_keys_and_toml_literals(paper):
    key, value = parse_override("arena.radius=40")
    assert (key, value) == ("arena.radius", 40)
    assert parse_override("robots.after_delivery=idle") == ("robots.after_delivery", "idle")
    s = paper.replace(dict([parse_override("arena.radius=40"), parse_override("slips.polar_heading=true")]))
    assert s.arena.radius == 40.0 and s.slips.polar_heading


def test_a_toml_file_loads_and_defaults_fill_the_rest(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('[arena]\nradius = 40\n[robots]\ncount = 20\n')
    s = load(path)
    assert s.name == "mine" and s.arena.radius == 40.0 and s.robots.count == 20
    assert s.energy.capacity == 100.0


@pytest.mark.parametrize(("overrides", "message"), [
    ({"arena.radus": 3}, "arena.radus: unknown key"),
    ({"arena.radius": "big"}, "arena.radius: must be a number, got str 'big'"),
    ({"arena.radius": -3}, "arena.radius: must be > 0, got -3.0"),
    ({"robots.count": 2.5}, "robots.count: must be an integer"),
    ({"robots.after_delivery": "home"}, "robots.after_delivery: must be one of redecide, idle"),
    ({"human.recruitments": [{"time": 10.0, "count": 13}]},
     "human.recruitments[0].count: recruits 13 robots but only 12"),
    ({"human.recruitments": [{"time": 10.0, "count": 1, "choice": "ids", "ids": [12]}]},
     "human.recruitments[0].ids: robot ids must lie in 0..11, got 12"),
    ({"mechanism.name": "telepathy"}, "mechanism.name: unknown mechanism 'telepathy'"),
    ({"mechanism.params.lamda": 1.0}, "mechanism.params.lamda: unknown parameter of negative_feedback"),
    ({"arena.nest_radius": 31.0}, "arena.nest_radius: must be < arena.radius"),
    ({"energy.initial": 120.0}, "energy.initial: must be <= energy.capacity"),
    ({"slips.polar_heading": 1}, "slips.polar_heading: must be true or false"),
])
def test_bad_values_raise_one_line_naming_the_field(paper, overrides, message):
    with pytest.raises(ScenarioError) as info:
        paper.replace(overrides)
    text = str(info.value)
    assert message in text and "\n" not in text


def test_an_unknown_preset_names_the_presets():
    with pytest.raises(ScenarioError, match=r"unknown preset 'papr' \(presets: .*paper"):
        load("papr")


def test_a_bad_toml_file_is_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[arena\nradius = 1")
    with pytest.raises(ScenarioError, match="is not valid TOML"):
        load(path)


def test_the_resolved_scenario_round_trips_through_plain_data(paper):
    assert load(paper.to_dict()) == paper
