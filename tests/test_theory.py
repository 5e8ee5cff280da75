"""The cascade theory: forage dominance, stalls, the capacity limit and the regime per mechanism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colony_abm.commands.main import main
from colony_abm.config import load
from colony_abm.core.model import ColonyModel
from colony_abm.mechanisms import build, names
from colony_abm.mechanisms.contract import Decentralised
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.positive_feedback import PositiveFeedback, PositiveFeedbackBestResponse
from colony_abm.theory import regimes as theory

UNIFORM = [n for n in names() if issubclass(type(build(n, {})), Decentralised) and type(build(n, {})).uniform]


@pytest.mark.parametrize("name", UNIFORM)
def test_at_the_dominance_theta_every_idle_robot_forages_whatever_n(name):
    mech, n_present = build(name, {}), 12
    theta = theory.forage_dominance(mech, n_present)
    assert math.isfinite(theta)
    above = [mech.probability(n, theta + 1e-9, n_present) for n in range(n_present)]
    below = [mech.probability(n, theta - 1e-3, n_present) for n in range(n_present)]
    assert min(above) >= 1 - theory.EPSILON_P
    assert min(below) < 1 - theory.EPSILON_P


def test_dominance_in_closed_form():
    assert theory.forage_dominance(NegativeFeedback(), 12) == 0.75            # c_a - kappa (Lemma 1)
    assert theory.forage_dominance(PositiveFeedbackBestResponse(sigma=0.0), 12) == 0.75   # pi+(0, theta) > 0
    assert theory.forage_dominance(PositiveFeedback(sigma=0.0), 6) == pytest.approx(0.75 - 0.05 * 5 / 2)  # x*(N)
    assert theory.forage_dominance(build("response_threshold", {}), 12) == pytest.approx(0.7)  # 1 - low
    assert theory.forage_dominance(build("monotone_utility", {"form": "log"}), 12) == pytest.approx(
        0.75 + 5.5 * math.log(13))                                                  # pi(N, theta) >= 0


def test_the_best_response_stalls_below_c_a_minus_kappa_minus_theta_over_gamma():
    # p = 0 while -c_a + kappa + theta + gamma n <= 0: n <= (c_a - kappa - theta) / gamma
    mech = PositiveFeedbackBestResponse(kappa=-0.25, sigma=0.0)
    assert theory.stall_count(mech, 12, 1.0) == 5.0
    assert theory.stall_count(mech, 12, 0.9) == 7.0
    assert theory.stall_count(PositiveFeedbackBestResponse(kappa=0.0, sigma=0.0), 12, 1.0) == 0.0
    assert theory.stall_count(PositiveFeedbackBestResponse(), 12, 1.0) == -1.0  # paper: drafted from 0.75


def test_noise_drafts_a_robot_whose_mean_signal_is_below_the_threshold():
    # sigma = 0.05 and kappa = 0: at n = 0 an idle robot has Phi((theta - 1) / sigma) a step, which
    # summed up to theta = 0.93 is about 1.8 expected drafts: no stall; up to 0.85, 0.013: a stall
    mech = PositiveFeedbackBestResponse(kappa=0.0)
    assert theory.expected_drafts(mech, 0, 12, 0.93) == pytest.approx(1.83, rel=0.05)
    assert theory.stall_count(mech, 12, 0.93) == -1.0
    assert theory.stall_count(mech, 12, 0.85) == 0.0


def test_negative_feedback_never_stalls_with_no_robot_active_unless_pi_0_1_is_negative():
    assert theory.stall_count(NegativeFeedback(), 12) == -1.0
    assert theory.stall_count(NegativeFeedback(kappa=0.0), 12) == -1.0
    assert theory.stall_count(NegativeFeedback(kappa=-1.0, lam=0.5), 12) == 11.0  # pi(0, 1) = -1 + 0.5/e < 0


def test_the_capacity_limit_is_what_always_foraging_robots_need_in_simulation():
    paper = load("paper")
    cap = theory.capacity(paper)
    assert cap.K == theory.capacity_limit(paper) == 2
    assert cap.K < cap.K_fresh <= 12                      # every trip from scratch: longer, crowded by the idle
    assert cap.trip_time < cap.fresh_trip_time
    assert cap.theta_late == pytest.approx(1 - 0.1 * cap.fresh_trip_time / 100)

    def final_energy(k: int) -> float:
        scenario = paper.replace({"robots.count": k, "mechanism.name": "no_feedback",
                                  "mechanism.params": {"kappa": 3.0}, "human.recruitments": [],
                                  "recording.snapshots": []})
        ends = []
        for seed in (20, 21, 22, 23):  # seeds the measurement did not use
            model = ColonyModel(scenario, seed=seed)
            model.run()
            ends.append(model.colony.level - model.deficit_total if model.failure_time is None else 0.0)
        return float(np.mean(ends))

    start = paper.energy.initial
    assert final_energy(cap.K + 1) > start       # a team above the limit out-forages the loss
    assert final_energy(cap.K - 1) < start / 2   # one below it runs the colony down


def test_in_the_paper_regime_every_mechanism_is_excluded():
    for regime in theory.regimes(load("paper")):
        assert not regime.possible, regime.line()


def test_with_kappa_0_and_beyond():
    paper = load("paper")
    kappa0 = {r.mechanism: r for r in theory.regimes(paper, {"kappa": 0.0})}
    # theta_late = 0.768, K_fresh = 7: negative feedback holds at most n*(theta_late) < 7 robots, and
    # from 2 active on the idle ones are not drafted enough before theta_late
    assert kappa0["negative_feedback"].possible and "n = 2..5 active" in kappa0["negative_feedback"].reason
    assert kappa0["no_feedback"].possible                    # its one threshold is theta = 1
    # 6 robots are left; by theta_late = 0.768 noise drafts the idle robots fewer times than the
    # robots missing (of K_fresh = 7) with up to 3 active
    assert kappa0["positive_feedback_best_response"].possible
    assert "n = 0..3 active" in kappa0["positive_feedback_best_response"].reason
    assert kappa0["positive_feedback_best_response"].stall_count == 1.0
    noiseless = theory.regimes(paper, {"kappa": 0.0, "sigma": 0.0}, ["positive_feedback_best_response"])[0]
    late = theory.capacity(paper).theta_late
    assert noiseless.possible and noiseless.stall_count == min(5, math.floor((1.0 - late) / 0.05))  # = 4
    below = {r.mechanism: r for r in theory.regimes(paper, {"kappa": -0.25})}
    assert below["positive_feedback_best_response"].possible
    assert below["positive_feedback_best_response"].stall_count == 5.0  # noise drafts from n = 6 on, by theta_late
    strong = theory.regimes(paper, {"kappa": 0.0, "lambda": 30.0}, ["negative_feedback"])[0]
    assert strong.possible and "n = 4..5 active" in strong.reason  # n*(theta_late) below K_fresh = 7


def test_too_few_robots_present_is_a_capacity_regime():
    scenario = load("paper").replace({"human.recruitments": [{"time": 900.0, "count": 11}]})
    regime = theory.regimes(scenario, {"kappa": -0.25}, ["positive_feedback_best_response"])[0]
    assert not regime.possible and "capacity" in regime.reason


def test_the_game_command_prints_one_cascade_line_per_mechanism(capsys):
    assert main(["game", "--cascade"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(names()) and all("cascade excluded" in line for line in lines)
    assert main(["game", "--cascade", "--set", "kappa=-0.25", "--set", "recruit.count=6"]) == 0
    out = capsys.readouterr().out
    assert "positive_feedback_best_response: cascade possible" in out


def test_the_game_command_for_one_mechanism_ends_with_its_cascade_line(tmp_path, capsys):
    assert main(["game", "negative_feedback", "--out", str(tmp_path)]) == 0
    assert "in paper: negative_feedback: cascade excluded: foraging dominant from theta = 0.750" in \
        capsys.readouterr().out


def test_the_game_command_needs_a_mechanism_or_cascade(capsys):
    assert main(["game"]) == 2
    assert "--cascade" in capsys.readouterr().err


def test_response_thresholds_shifted_below_the_late_signal_can_leave_robots_idle():
    paper = load("paper")
    (shifted,) = theory.regimes(paper, {"shift": -0.3375}, ["response_threshold"])
    assert shifted.possible and shifted.dominance_theta == pytest.approx(1 - (0.3 - 0.3375))
    (default,) = theory.regimes(paper, {}, ["response_threshold"])
    assert not default.possible and default.dominance_theta == pytest.approx(0.7)
