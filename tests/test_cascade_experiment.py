"""experiments/cascade.toml: the cascading-failure experiment is well formed and big enough."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from colony_abm.batch import load_experiment
from colony_abm.mechanisms import registry

CASCADE = Path(__file__).parent.parent / "experiments" / "cascade.toml"
MECHANISMS = ["negative_feedback", "positive_feedback", "positive_feedback_best_response", "no_feedback",
              "response_threshold", "centralised"]


def raw() -> dict:
    return tomllib.loads(CASCADE.read_text())


def test_it_crosses_the_six_mechanisms_with_every_recruitment_count_and_choice():
    data = raw()
    assert data["factors"]["mechanism"] == MECHANISMS
    assert data["factors"]["recruit.count"] == {"from": 0, "to": 11}
    assert data["factors"]["recruit.choice"] == ["random", "foragers_first", "idle_first"]
    assert data["scenario"] == "paper" and data["output"]["timeseries"] == "none"


def test_a_failure_probability_is_known_within_about_5_points():
    half_width = 1.96 * math.sqrt(0.25 / raw()["replicates"])  # 95 %, worst case p = 1/2
    assert half_width <= 0.05


def test_everything_but_the_mechanisms_validates_today():
    data = raw()
    data["factors"]["mechanism"] = ["negative_feedback"]
    exp = load_experiment(data, base_dir=CASCADE.parent)
    assert len(exp) == 12 * 3 * 400
    counts = sorted({p["recruit.count"] for p in exp.points})
    assert counts == list(range(exp.base.robots.count))  # 0 to N - 1


@pytest.mark.skipif(not set(MECHANISMS) <= set(registry.names()),
                    reason="waits for the mechanisms to be registered: "
                           f"{', '.join(sorted(set(MECHANISMS) - set(registry.names())))}")
def test_the_whole_experiment_validates_and_counts_its_runs():
    exp = load_experiment(CASCADE)
    assert exp.name == "cascade" and len(exp) == 6 * 12 * 3 * 400 == 86_400
