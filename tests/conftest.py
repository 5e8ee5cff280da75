"""Shared fixtures: the paper scenario and short variants of it."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from colony_abm import load
from colony_abm.core.model import ColonyModel
from colony_abm.core.processes import SAMPLE, At

# Under CI (CI=true) hypothesis draws the same examples every run, so a submission's CI is the run
# a developer can repeat with CI=true; elsewhere it explores new examples each time.
settings.register_profile("ci", derandomize=True, database=None)
if os.environ.get("CI") == "true":
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def paper():
    """The `paper` preset."""
    return load("paper")


@pytest.fixture(scope="session")
def short(paper):
    """The paper colony over 300 s with dt = 1 s and the human at t = 150 s."""
    return paper.replace({
        "time.horizon": 300.0, "time.steps": 301,
        "human.recruitments": [{"time": 150.0, "count": 6, "choice": "random"}],
        "recording.snapshots": [100.0, 151.0],
    })


@pytest.fixture
def watch():
    """``watch(model, f)`` calls ``f(model, k)`` after each step's events (beside the sampler)."""

    def attach(model: ColonyModel, every_step) -> None:
        def process():
            for k in range(model.n_steps):
                yield At(model.env, model.time_of(k), SAMPLE)
                every_step(model, k)

        model.env.process(process())

    return attach
