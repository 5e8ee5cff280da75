"""What the paper reports, checked over 50 seeds of `paper`.

The paper's Fig. (energy) shows the colony surviving the removal of half
its robots at t = 900 s; its Fig. (robots) shows more robots active than
the equilibrium n* predicts, which it explains by the hysteresis of the
switching system (a forager cannot stop before it delivers).
"""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm import run

SEEDS = range(50)


@pytest.fixture(scope="module")
def summaries(paper):
    return [run(paper, seed=seed).summary for seed in SEEDS]


def test_the_colony_survives_losing_half_its_robots_in_the_large_majority_of_runs(summaries):
    survived = np.mean([s["survived"] for s in summaries])
    assert survived >= 0.9


def test_more_robots_are_active_than_the_equilibrium_predicts(summaries):
    active = np.array([s["mean_n_active"] for s in summaries])
    star = np.array([s["mean_n_star"] for s in summaries])
    assert active.mean() >= star.mean()
    assert np.mean(active >= star) >= 0.9  # run by run, too


def test_after_the_recruitment_the_remaining_robots_keep_foraging(summaries):
    after = np.array([s["recruitment0_after_mean_n_active"] for s in summaries])
    before = np.array([s["recruitment0_before_mean_n_active"] for s in summaries])
    # half the robots are gone, yet the active count does not halve (Lemmas 2 and 3)
    assert after.mean() > 0.6 * before.mean()
