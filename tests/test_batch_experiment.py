"""Experiment files: designs, run keys and the seed rule, the factor shorthands, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from colony_abm import run
from colony_abm.batch import load_experiment
from colony_abm.batch.seeds import run_key, run_seed
from colony_abm.config import Recruitment
from colony_abm.errors import ScenarioError

SHORT = {"time.horizon": 60.0, "time.steps": 61, "recruit.time": 30.0}


def spec(**parts):
    """A small experiment over the paper scenario (60 s runs)."""
    base = {"scenario": "paper", "seed": 11, "replicates": 2, "set": dict(SHORT),
            "factors": {"recruit.count": [0, 3], "robots.count": [6, 12]}}
    base.update(parts)
    return base


def test_a_grid_crosses_every_level_with_every_replicate():
    exp = load_experiment(spec(replicates=3))
    runs = list(exp.runs())
    assert len(exp) == len(runs) == 2 * 2 * 3
    assert [r.index for r in runs] == list(range(12))
    combos = {(r.factors["recruit.count"], r.factors["robots.count"], r.replicate) for r in runs}
    assert len(combos) == 12
    assert len({r.key for r in runs}) == len({r.seed for r in runs}) == 12


def test_a_key_is_sorted_json_of_factor_values_and_replicate():
    key = run_key({"robots.count": 12, "recruit.count": 3}, 7)
    assert key == '{"recruit.count":3,"robots.count":12,"replicate":7}'
    assert json.loads(key) == {"recruit.count": 3, "robots.count": 12, "replicate": 7}


def test_a_runs_seed_follows_its_key_not_its_position():
    small = {r.key: r.seed for r in load_experiment(spec()).runs()}
    wider = load_experiment(spec(replicates=5, factors={"robots.count": [12, 6, 9],
                                                        "recruit.count": [3, 1, 0]}))
    big = {r.key: r.seed for r in wider.runs()}
    assert small.items() <= big.items()  # more replicates, more levels, another order
    other_root = {r.key: r.seed for r in load_experiment(spec(seed=12)).runs()}
    assert not set(small.values()) & set(other_root.values())


def test_the_seed_column_replays_the_run_on_its_own():
    exp = load_experiment(spec())
    first = next(exp.runs())
    assert first.seed == run_seed(11, first.key)
    again = run(exp.scenario(first.factors), seed=first.seed)
    assert again.seed == first.seed


def test_recruit_shorthands_build_the_single_recruitment_and_count_zero_takes_no_one():
    exp = load_experiment(spec(factors={"recruit.count": {"from": 0, "to": 5},
                                        "recruit.choice": ["foragers_first"]}))
    counts = [p["recruit.count"] for p in exp.points]
    assert counts == [0, 1, 2, 3, 4, 5]
    events = exp.scenario(exp.points[0]).human.recruitments
    assert events == [Recruitment(time=30.0, count=0, choice="foragers_first", ids=[])]
    result = run(exp.scenario(exp.points[0]), seed=1)
    assert result.summary["recruited"] == 0 and result.summary["recruitment0_time"] == 30.0


def test_the_mechanism_shorthand_takes_a_name_or_a_table():
    exp = load_experiment(spec(factors={"mechanism": [
        "negative_feedback", {"name": "negative_feedback", "params": {"lambda": 2.0}}]}))
    first, second = (exp.scenario(p).mechanism for p in exp.points)
    assert first.params == {} and second.params == {"lambda": 2.0}


@pytest.mark.parametrize("kind", ["lhs", "sobol"])
def test_a_sampled_design_has_count_points_inside_the_ranges(kind):
    exp = load_experiment(spec(replicates=1, design={"kind": kind, "count": 16}, factors={
        "arena.radius": {"low": 20.0, "high": 40.0},
        "robots.count": {"low": 6, "high": 24, "integer": True},
        "recruit.choice": ["random", "idle_first"]}))
    assert len(exp.points) == 16 and len(exp) == 16
    radius = np.array([p["arena.radius"] for p in exp.points])
    assert ((radius >= 20) & (radius < 40)).all()
    assert all(isinstance(p["robots.count"], int) and 6 <= p["robots.count"] <= 24 for p in exp.points)
    assert {p["recruit.choice"] for p in exp.points} == {"random", "idle_first"}
    if kind == "lhs":  # one point in each of the 16 equal strata of every axis
        assert sorted(np.floor((radius - 20) / 20 * 16).astype(int)) == list(range(16))
    again = load_experiment(spec(replicates=1, design={"kind": kind, "count": 16}, factors={
        "arena.radius": {"low": 20.0, "high": 40.0},
        "robots.count": {"low": 6, "high": 24, "integer": True},
        "recruit.choice": ["random", "idle_first"]}))
    assert again.points == exp.points  # the design comes from the root seed


def test_more_sobol_points_keep_the_earlier_ones():
    factors = {"arena.radius": {"low": 20.0, "high": 40.0}}
    eight = load_experiment(spec(design={"kind": "sobol", "count": 8}, factors=factors))
    sixteen = load_experiment(spec(design={"kind": "sobol", "count": 16}, factors=factors))
    assert sixteen.points[:8] == eight.points


def test_nested_factor_tables_are_dotted_names(tmp_path):
    path = tmp_path / "nested.toml"
    path.write_text('replicates = 1\n[set]\n"time.horizon" = 60.0\n"time.steps" = 61\n'
                    '[factors.arena]\nradius = [20.0, 40.0]\n')
    exp = load_experiment(path)
    assert exp.name == "nested" and exp.factor_names == ["arena.radius"]


def test_the_fingerprint_changes_with_what_decides_the_results():
    assert load_experiment(spec()).fingerprint() == load_experiment(spec()).fingerprint()
    assert load_experiment(spec()).fingerprint() != load_experiment(spec(seed=12)).fingerprint()


@pytest.mark.parametrize(("parts", "message"), [
    ({"factors": {"arena.radus": [1.0]}}, "arena.radus: unknown key"),
    ({"factors": {"recruit.cuont": [1]}}, "recruit.cuont: unknown key"),
    ({"factors": {"robots.count": []}}, "factors.robots.count: has no levels, so the grid is empty"),
    ({"factors": {"robots.count": {"from": 5, "to": 2}}}, "grid is empty"),
    ({"factors": {"arena.radius": [-1.0]}}, "arena.radius: must be > 0"),
    ({"factors": {"mechanism.name": ["no_such"]}}, "unknown mechanism 'no_such'"),
    ({"factors": {"robots.count": [6, "many"]}}, "levels must be of one kind"),
    ({"design": {"kind": "sobol", "count": 0}}, "design.count: must be >= 1, got 0"),
    ({"design": {"kind": "lhs", "count": 2.5}}, "design.count: must be an integer, got float 2.5"),
    ({"design": {"kind": "lhs", "count": "ten"}}, "design.count: must be an integer, got str 'ten'"),
    ({"design": {"kind": "lhs"}}, "design.count: a lhs design needs count, the number of points"),
    ({"design": {"kind": "grid", "count": 4}}, "design.count: only for a sampled design"),
    ({"design": {"kind": "random"}}, "design.kind: must be one of grid, lhs, sobol"),
    ({"replicates": 0}, "replicates: must be >= 1, got 0"),
    ({"seed": -1}, "seed: must be >= 0, got -1"),
    ({"output": {"timeseries": "some"}}, "output.timeseries: must be one of"),
    ({"extra": 1}, "extra: unknown key"),
    ({"factors": {"robots.count": {"from": 2}}}, "factors.robots.count.to: missing (known here: from, to, step)"),
    ({"factors": {"robots.count": {"from": 2, "to": "six"}}}, "factors.robots.count.to: must be a number, got str"),
    ({"factors": {"robots.count": {"from": 2, "to": 6, "step": 0}}}, "factors.robots.count.step: must be > 0, got 0"),
    ({"design": {"kind": "lhs", "count": 4}, "factors": {"arena.radius": {"low": 20.0, "hi": 40.0}}},
     "factors.arena.radius.hi: unknown key (known here: low, high, integer)"),
    ({"design": {"kind": "lhs", "count": 4}, "factors": {"arena.radius": {"low": 20.0, "high": 40.0, "integer": 1}}},
     "factors.arena.radius.integer: must be true or false, got int 1"),
    ({"output": {"every": 0, "timeseries": "decimated"}}, "output.every: must be >= 1, got 0"),
    ({"output": {"every": 5}}, "output.every: only with timeseries = \"decimated\""),
    ({"design": []}, "design: must be a table, got list"),
])
def test_bad_experiments_are_one_line_naming_the_problem(parts, message):
    with pytest.raises(ScenarioError) as info:
        load_experiment(spec(**parts))
    text = str(info.value)
    assert message in text and "\n" not in text


def test_a_combination_that_breaks_the_scenario_is_named():
    where = r"\(at recruit.count = 9, robots.count = 6\)"
    with pytest.raises(ScenarioError, match=r"recruits 9 robots .* " + where):
        load_experiment(spec(factors={"recruit.count": [9], "robots.count": [6]}))


# ---------------------------------------------------------------- common random numbers

MECHS = {"mechanism": ["negative_feedback", "positive_feedback"], "recruit.count": [0, 3]}


def crn(**parts):
    return load_experiment(spec(factors=dict(MECHS), common_random_numbers=["mechanism"], **parts))


def test_without_common_random_numbers_the_seed_is_todays_rule():
    run = list(load_experiment(spec()).runs())[3]
    assert run.key == '{"recruit.count":0,"robots.count":12,"replicate":1}'
    assert run.seed == 4956030914872004219  # what the seed rule gave before common random numbers existed
    exp = load_experiment(spec(factors=dict(MECHS)))
    for r in exp.runs():
        assert r.seed == run_seed(11, r.key)  # the key, every factor in it: existing stores keep their seeds
    assert len({r.seed for r in exp.runs()}) == len(exp)


def test_common_random_numbers_leave_the_named_factors_out_of_the_seed_not_the_key():
    runs = list(crn().runs())
    assert len({r.key for r in runs}) == len(runs)  # keys stay unique for the store
    by_rest = {}
    for r in runs:
        by_rest.setdefault((r.factors["recruit.count"], r.replicate), set()).add(r.seed)
    assert all(len(s) == 1 for s in by_rest.values())  # the two mechanisms share each seed
    assert len(by_rest) == 2 * 2  # other factors and replicates still differ
    first = runs[0]
    assert first.seed == run_seed(11, run_key({"recruit.count": first.factors["recruit.count"]}, 0))


def test_paired_runs_share_source_layout_and_initial_draws():
    from colony_abm.core.model import ColonyModel

    exp = crn()
    nf, pf = [r for r in exp.runs() if r.factors["recruit.count"] == 3 and r.replicate == 1]
    assert nf.factors["mechanism"] != pf.factors["mechanism"] and nf.seed == pf.seed
    models = [ColonyModel(exp.scenario(r.factors), seed=r.seed) for r in (nf, pf)]
    assert np.array_equal(models[0].sources.z, models[1].sources.z)
    draws = [m.rng.random(50) for m in models]
    assert np.array_equal(draws[0], draws[1])
    other = ColonyModel(exp.scenario(nf.factors), seed=next(r for r in exp.runs() if r.replicate == 0).seed)
    assert not np.array_equal(other.sources.z, models[0].sources.z)


def test_common_random_numbers_enter_the_fingerprint_only_when_used():
    plain = load_experiment(spec(factors=dict(MECHS)))
    assert crn().fingerprint() != plain.fingerprint()
    assert load_experiment(spec()).fingerprint() == load_experiment(spec(common_random_numbers=[])).fingerprint()


@pytest.mark.parametrize(("value", "message"), [
    (["mechanisms"], "common_random_numbers: 'mechanisms' is not a factor of the design"),
    ("mechanism", "common_random_numbers: must be a list, got str 'mechanism'"),
    ([3], "common_random_numbers\\[0\\]: must be a string, got int 3"),
])
def test_common_random_numbers_must_name_factors(value, message):
    with pytest.raises(ScenarioError, match=message):
        load_experiment(spec(factors=dict(MECHS), common_random_numbers=value))
