"""The paper's remarks, in simulation.

Remark 3: with no feedback (lambda = 0) every idle robot switches at one threshold.
Remark 4: with heterogeneous costs and theta rising slowly, lower-cost robots forage first.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import spearmanr

from colony_abm import run
from colony_abm.core.model import ColonyModel

RISING = {"energy.initial": 100.0, "human.recruitments": []}  # theta climbs from 0 by the trickle loss


def first_drafts(events: pd.DataFrame, robots: int) -> np.ndarray:
    """When each robot first started foraging (inf: never)."""
    first = events[events["kind"] == "draft"].groupby("robot")["t"].min()
    return first.reindex(range(robots)).fillna(np.inf).to_numpy()


@pytest.mark.parametrize(("overrides", "threshold"), [
    ({"mechanism.name": "no_feedback"}, 0.5),                  # theta* = c_a - kappa, kappa = 0.5
    ({"mechanism.params.lambda": 0.0}, 0.75),                  # the paper's game with lambda = 0
])
def test_remark_3_without_feedback_all_idle_robots_switch_at_one_threshold(overrides, threshold):
    result = run("paper", seed=0, overrides={**RISING, **overrides})
    first = first_drafts(result.events, 12)
    assert np.all(first == first[0]), "every robot starts at the same step"
    theta = result.timeseries.set_index("t")["theta"]
    seen = theta[theta.index < first[0]]  # the decision at a step reads theta as the last step left it
    assert seen.iloc[-2] <= threshold < seen.iloc[-1]
    assert (seen.iloc[:-1] <= threshold).all()


def test_remark_4_lower_cost_robots_start_foraging_first():
    # Costs spread 1.0 .. 1.55; lambda = 2 respects Assumption 2, so each robot has its own
    # idle-dominant range theta <= c_i - kappa - lambda/e. Sources bring nothing: theta only rises.
    costs = list(np.round(np.linspace(1.0, 1.55, 12), 3))
    overrides = {**RISING, "mechanism.params.lambda": 2.0, "robots.costs": costs,
                 "sources.energy": 0.0, "time.horizon": 900.0, "time.steps": 901}
    rhos = []
    for seed in range(30):
        first = first_drafts(run("paper", seed=seed, overrides=overrides).events, 12)
        rhos.append(spearmanr(costs, np.where(np.isinf(first), 1e9, first))[0])
    assert np.mean(rhos) > 0.7
    assert np.mean(np.array(rhos) > 0) == 1.0, "in every run, cost and start time rise together"


def test_costs_can_be_drawn_per_robot(paper):
    model = ColonyModel(paper.replace({"robots.cost_spread": 0.2}), seed=3)
    assert model.swarm.cost.min() >= 0.8 and model.swarm.cost.max() <= 1.2
    assert np.unique(model.swarm.cost).size == 12
    assert not model.uniform, "heterogeneous robots decide one by one"


def test_noisy_observations_give_each_robot_its_own_view_and_stay_reproducible(paper):
    noisy = paper.replace({"observation.theta_noise": 0.05, "observation.n_noise": 0.5})
    model = ColonyModel(noisy, seed=1)
    decision = model.decision(np.arange(12), 2)
    assert np.std(decision.theta) > 0 and np.std(decision.n) > 0 and (decision.n >= 0).all()
    a, b = run(noisy, seed=9), run(noisy, seed=9)
    pd.testing.assert_frame_equal(a.timeseries, b.timeseries)
    assert not a.timeseries.equals(run(paper, seed=9).timeseries)
