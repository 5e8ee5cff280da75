"""Shared fixtures: the paper scenario and short variants of it."""

from __future__ import annotations

import pytest

from colony_abm import load
from colony_abm.model import ColonyModel
from colony_abm.processes import SAMPLE, At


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


def watch(model: ColonyModel, every_step) -> None:
    """Call ``every_step(model, k)`` after each step's events (alongside the sampler)."""

    def process():
        for k in range(model.n_steps):
            yield At(model.env, model.time_of(k), SAMPLE)
            every_step(model, k)

    model.env.process(process())
