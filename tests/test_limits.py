"""Resource limits: refused before allocation, naming the limit and the variable that raises it."""

from __future__ import annotations

import time

import pytest

from colony_abm.config import load
from colony_abm.errors import ScenarioError
from colony_abm.runtime import limits


def test_a_refusal_names_the_limit_and_how_to_raise_it():
    with pytest.raises(ScenarioError, match=r"^time\.steps: 20000000 time samples is over the limit of "
                                            r"10000000 \(set COLONY_ABM_MAX_STEPS to raise it\)$"):
        load("paper", {"time.steps": 20_000_000})


def test_the_variable_raises_the_limit(monkeypatch):
    monkeypatch.setenv("COLONY_ABM_MAX_ROBOTS", "5")
    with pytest.raises(ScenarioError, match="over the limit of 5"):
        load("paper")  # 12 robots
    monkeypatch.setenv("COLONY_ABM_MAX_ROBOTS", "12")
    assert load("paper").robots.count == 12


def test_a_bad_variable_is_one_line(monkeypatch):
    monkeypatch.setenv("COLONY_ABM_MAX_STEPS", "lots")
    with pytest.raises(ScenarioError, match=r"^COLONY_ABM_MAX_STEPS: must be a positive integer, got 'lots'$"):
        load("paper")


@pytest.mark.parametrize("name", ["paper@1000000000", "paper@10000000"])
def test_a_huge_scaled_colony_is_refused_at_once(name):
    start = time.monotonic()
    with pytest.raises(ScenarioError, match="COLONY_ABM_MAX_ROBOTS"):
        load(name)
    assert time.monotonic() - start < 1.0


def test_numbers_are_finite_and_of_sane_size():
    assert limits.check_number("x", 1e12) == 1e12
    for bad in (float("nan"), float("inf"), -1e13):
        with pytest.raises(ScenarioError, match=r"^x: must"):
            limits.check_number("x", bad)
