"""experiments/cascade.toml: every mechanism tuned to survive intact, then broken, on common random numbers."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from colony_abm.batch import load_experiment
from colony_abm.commands.compare import DEFAULT_REPLICATES, experiment_spec

CASCADE = Path(__file__).parent.parent / "experiments" / "cascade.toml"
MECHANISMS = ["negative_feedback", "positive_feedback", "positive_feedback_best_response", "no_feedback",
              "response_threshold", "centralised"]
CELLS = 3 * 6 * 2 * 4 * 2


def raw() -> dict:
    return tomllib.loads(CASCADE.read_text())


def test_it_crosses_regimes_mechanisms_tunings_counts_and_choices():
    factors = raw()["factors"]
    assert factors["regime"] == ["paper", "unreachable", "gamma"]
    assert factors["mechanism"] == MECHANISMS  # each positive-feedback variant on its own
    assert factors["tuning"] == ["viable", "calibrated"]  # tuned to survive intact; the effort-matched lens
    assert factors["recruit.choice"] == ["random", "foragers_first"]


def test_removal_counts_are_the_stated_grid_0_n4_n2_3n4():
    counts = raw()["factors"]["recruit.count"]
    robots = load_experiment(CASCADE).base.robots.count
    assert counts == [0, robots // 4, robots // 2, 3 * robots // 4]


def test_the_regimes_are_where_theory_allows_and_excludes_a_cascade():
    exp = load_experiment(CASCADE)
    for mechanism in ("negative_feedback", "positive_feedback", "positive_feedback_best_response"):
        paper = exp.scenario({"regime": "paper", "mechanism": mechanism, "tuning": "default"}).mechanism.params
        assert paper.get("kappa", 0.25) == 0.25  # c_a - kappa = 0.75: forage dominance reached before failure
        unreachable = exp.scenario({"regime": "unreachable", "mechanism": mechanism,
                                    "tuning": "default"}).mechanism.params
        assert 1.0 - unreachable["kappa"] >= 1.0  # c_a - kappa >= 1 > theta before failure
    gamma = exp.scenario({"regime": "gamma", "mechanism": "positive_feedback_best_response"}).mechanism.params
    assert gamma["kappa"] == 0.0 and gamma["gamma"] * (exp.base.robots.count - 1) >= 1.0  # gamma n spans theta
    assert exp.scenario({"regime": "gamma", "mechanism": "negative_feedback"}).mechanism.params == {"kappa": 0.0}


def test_the_post_removal_window_exceeds_the_coast_time():
    exp = load_experiment(CASCADE)
    removal = exp.base.human.recruitments[0].time
    coast = 95.0 / exp.base.energy.trickle_loss  # a mechanism keeping ~95 units, no robot foraging
    assert exp.base.time.horizon - removal > coast


def test_runs_differing_only_in_mechanism_tuning_or_choice_share_their_seed():
    exp = load_experiment(CASCADE)
    assert exp.common == ("mechanism", "tuning", "recruit.choice")
    seeds: dict[tuple, set[int]] = {}
    for run in exp.runs():
        if run.replicate:
            continue
        rest = (run.factors["regime"], run.factors["recruit.count"])
        seeds.setdefault(rest, set()).add(run.seed)
    assert all(len(s) == 1 for s in seeds.values()) and len(seeds) == 3 * 4


def test_the_sizes_and_their_precision():
    exp = load_experiment(CASCADE)
    assert len(exp) == CELLS * raw()["replicates"] == 57_600
    assert 1.96 * math.sqrt(0.25 / raw()["replicates"]) < 0.07  # a cell's failure probability, worst case
    quick = load_experiment(experiment_spec(CASCADE, DEFAULT_REPLICATES), base_dir=CASCADE.parent)
    assert len(quick) == CELLS * DEFAULT_REPLICATES == 11_520
    assert quick.needs_viability and quick.needs_calibration
