"""Fitting a mechanism to a record: the exact likelihood, the estimates, the comparison, bad input (docs/fit.md)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import colony_abm
from colony_abm.commands.main import main
from colony_abm.fit import compare, estimate, likelihood, observations
from colony_abm.mechanisms.negative_feedback import NegativeFeedback


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """A `paper` replicate (seed 0), written as a run folder."""
    folder = tmp_path_factory.mktemp("fit") / "p0"
    result = colony_abm.run("paper", seed=0)
    result.write(folder, figures=False)
    return folder, result


def _log(x: float) -> float:
    return math.log(x) if x > 0.0 else -math.inf


def _direct_loglik(result, mechanism, the_runs: bool) -> float:
    """log L summed robot-step by robot-step, each robot's state followed through the events one at a time.

    ``the_runs``: ``mechanism`` is the one the run used, so its p must be the recorded ``p`` of each step.
    """
    ts, ev = result.timeseries, result.events
    capacity = result.scenario.energy.capacity
    state = {i: "Idle" for i in range(result.scenario.robots.count)}
    by_time: dict[float, list] = {}
    for row in ev.itertuples(index=False):
        by_time.setdefault(round(row.t, 9), []).append(row)
    total = 0.0
    for s in range(1, len(ts)):
        t = round(float(ts.t[s]), 9)
        happened = by_time.get(t, [])
        recruited = [e for e in happened if e.kind == "recruit"]
        for e in recruited:  # the human comes first
            state[e.robot] = "Removed"
        deficit = float(ts.robot_deficit[s - 1]) - sum(float(e.amount) for e in recruited)
        theta = 1.0 - (float(ts.colony_energy[s - 1]) - deficit) / capacity
        active = sum(v in ("Forage", "Return") for v in state.values())
        present = sum(v != "Removed" for v in state.values())
        p = mechanism.probability(active, theta, present)
        assert not the_runs or p == pytest.approx(float(ts.p[s]), abs=1e-12)
        drafted = {e.robot for e in happened if e.kind == "draft"}
        for i, v in state.items():
            if v == "Idle":
                total += _log(p) if i in drafted else _log(1.0 - p)
        for e in happened:
            if e.kind in ("deliver_forage", "deliver_idle"):  # the re-decision, on the step's start signal
                q = mechanism.probability(active - 1, theta, present)
                total += _log(q) if e.kind == "deliver_forage" else _log(1.0 - q)
        for e in happened:
            if e.kind != "recruit" and e.robot >= 0 and e.to_state != "-":
                state[e.robot] = str(e.to_state)
    return total


def test_the_loglik_is_the_sum_over_the_robot_steps_of_a_run(paper_run):
    folder, result = paper_run
    obs = observations.load(folder)
    r = likelihood.rule("negative_feedback")
    for lam, cost in ((5.5, 1.0), (6.5, 1.02)):
        direct = _direct_loglik(result, NegativeFeedback(cost=cost, kappa=0.25, lam=lam), lam == 5.5)
        fitted = likelihood.loglik(r, np.array([lam, cost - 0.25]), likelihood.compressed(obs))
        assert fitted == pytest.approx(direct, rel=1e-10, abs=1e-9)
        assert math.isfinite(direct) or lam != 5.5
    assert obs.deciders.sum() > 5000 and (obs.kind == observations.REDECISION).sum() > 20


def test_a_table_written_by_fit_gives_the_same_loglik_per_robot_and_per_step(paper_run, tmp_path):
    folder, _ = paper_run
    obs = observations.load(folder)
    r, at = likelihood.rule("negative_feedback"), np.array([5.5, 0.75])
    robots = tmp_path / "robots.csv"
    obs.frame().to_csv(robots, index=False)
    assert likelihood.loglik(r, at, observations.load(robots)) == pytest.approx(likelihood.loglik(r, at, obs))
    table = obs.frame()
    steps = table.groupby(["t", "theta", "n_active", "n_present"], as_index=False).agg(
        n_idle=("drafted", "size"), drafts=("drafted", "sum"))
    steps["n_active"] = steps["n_active"].astype(int)
    per_step = tmp_path / "steps.csv"
    steps.to_csv(per_step, index=False)
    assert likelihood.loglik(r, at, observations.load(per_step)) == pytest.approx(likelihood.loglik(r, at, obs))


def test_fit_on_a_paper_run_recovers_lambda_within_its_interval(paper_run, tmp_path, capsys):
    folder, _ = paper_run
    assert main(["fit", str(folder), "--mechanism", "negative_feedback", "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "estimates.csv").set_index("parameter")
    assert list(table.columns) == ["mechanism", "estimate", "low", "high"]
    lam, gap = table.loc["lambda"], table.loc["cost - kappa"]
    assert lam["low"] <= 5.5 <= lam["high"] and lam["high"] - lam["low"] < 1.0
    assert gap["low"] <= 0.75 <= gap["high"]
    assert list(pd.read_csv(tmp_path / "comparison.csv").columns) == ["mechanism", "loglik", "parameters", "aic",
                                                                      "bic"]
    assert (tmp_path / "fit.png").stat().st_size > 0
    assert "lambda = " in capsys.readouterr().out


def test_the_comparison_names_negative_feedback_on_a_paper_run(paper_run):
    obs = observations.load(paper_run[0])
    fits = compare.compare(obs, intervals=False)
    assert compare.best(fits) == "negative_feedback"
    test = compare.feedback_test(fits, obs)
    assert test is not None and test.z > 1.96 and test.verdict == "negative feedback"
    by_name = {f.rule.name: f for f in fits}
    assert by_name["no_feedback"].loglik == -math.inf  # robots that stayed at a theta others started at


def test_two_runs_pooled_add_their_logliks(paper_run):
    obs = observations.load(paper_run[0])
    both = observations.pooled([obs, obs])
    r, at = likelihood.rule("negative_feedback"), np.array([5.5, 0.75])
    assert likelihood.loglik(r, at, both) == pytest.approx(2 * likelihood.loglik(r, at, obs))
    assert np.unique(both.robot).size == 2 * np.unique(obs.robot).size


def _rows(theta, n, present, drafted, robot):
    size = len(theta)
    return observations.Observations(np.arange(size, dtype=float), np.asarray(theta, float), np.asarray(n, float),
                                     np.asarray(present), np.ones(size, dtype=np.int64), np.asarray(drafted),
                                     np.zeros(size, dtype=np.int64), np.asarray(robot), np.zeros(size, dtype=np.int64))


def test_fixed_thresholds_make_a_robot_that_stays_below_where_it_started_impossible():
    # robot 0 starts at signal 0.6 (theta 0.4), so its threshold is above 0.6; staying at 0.5 says it is not
    impossible = _rows([0.4, 0.5], [0, 0], [2, 2], [1, 0], [0, 0])
    assert likelihood.thresholds_loglik(np.array([0.0, 1.0]), impossible) == -math.inf
    possible = _rows([0.4, 0.2], [0, 0], [2, 2], [1, 0], [0, 0])  # T in (0.6, 0.8]: chance 0.2 / width 1
    assert likelihood.thresholds_loglik(np.array([0.0, 1.0]), possible) == pytest.approx(math.log(0.2))


def test_with_n_constant_the_positive_game_names_its_threshold_not_its_parts():
    obs = _rows([0.3, 0.5, 0.7], [0, 1, 2], [12, 12, 12], [0, 1, 1], [0, 1, 2])
    assert likelihood.rule("positive_feedback", obs).parameters[0].startswith("x* = cost - kappa - gamma")
    assert likelihood.rule("negative_feedback").parameters == ("lambda", "cost - kappa")


def test_observation_noise_is_integrated_out():
    obs = _rows([0.6], [0], [12], [1], [0])
    noisy = observations.Observations(**{k: getattr(obs, k) for k in (
        "t", "theta", "n", "n_present", "deciders", "drafts", "kind", "robot", "record")}, noise=(0.1, 0.0))
    r = likelihood.rule("no_feedback")
    # a step at a = 0.7 seen through N(0, 0.1) noise: P(theta + e > 0.7) = Phi(-1)
    p = likelihood.probabilities(r, np.array([0.7]), likelihood.compressed(noisy))
    assert p[0] == pytest.approx(0.15865525, abs=1 / 101)


def _fails(argv, capsys, *words):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("colony-abm: error:")
    for word in words:
        assert word in err
    return err


def test_an_empty_record_is_refused(tmp_path, capsys):
    table = tmp_path / "empty.csv"
    table.write_text("t,theta,n_active,n_idle,drafts\n")
    _fails(["fit", str(table), "--out", str(tmp_path / "o")], capsys, "empty")


def test_a_record_with_no_idle_robot_is_refused(tmp_path, capsys):
    table = tmp_path / "busy.csv"
    table.write_text("t,theta,n_active,n_idle,drafts\n1,0.5,12,0,0\n2,0.6,12,0,0\n")
    _fails(["fit", str(table), "--out", str(tmp_path / "o")], capsys, "no idle robot")


def test_a_mechanism_without_a_likelihood_is_refused(paper_run, tmp_path, capsys):
    _fails(["fit", str(paper_run[0]), "--mechanism", "centralised", "--out", str(tmp_path / "o")], capsys,
           "'centralised' has no likelihood")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("rows", "words"), [
    ("1,0.5,3,,0\n", ("'n_idle'", "missing")),
    ("1,0.5,3,-2,0\n", ("'n_idle'", ">= 0")),
    ("1,0.5,3,2,3\n", ("more drafts than idle",)),
    ("1,0.5,3,2.5,0\n", ("whole counts",)),
])
def test_a_table_with_missing_or_negative_counts_is_refused(tmp_path, capsys, rows, words):
    table = tmp_path / "bad.csv"
    table.write_text("t,theta,n_active,n_idle,drafts\n" + rows)
    _fails(["fit", str(table), "--out", str(tmp_path / "o")], capsys, *words)


def test_a_table_missing_a_column_is_refused(tmp_path, capsys):
    table = tmp_path / "bad.csv"
    table.write_text("t,theta,n_active,drafts\n1,0.5,3,0\n")
    _fails(["fit", str(table), "--out", str(tmp_path / "o")], capsys, "missing column 'n_idle'")


def test_a_profile_interval_holds_the_estimate():
    rng = np.random.default_rng(5)
    theta = rng.uniform(0.3, 0.7, 3000)
    n = rng.integers(0, 6, 3000).astype(float)
    p = likelihood.best_response_p(np.array([0.7, 0.05, 0.1]), theta, n, np.full(3000, 12.0))
    obs = _rows(theta, n, np.full(3000, 12), (rng.random(3000) < p).astype(np.int64), np.arange(3000))
    found = estimate.fit("positive_feedback_best_response", obs)
    assert np.all(found.low < found.values) and np.all(found.values < found.high)
    assert found.low[0] < 0.7 < found.high[0] and found.low[2] < 0.1 < found.high[2]


def test_a_thresholds_run_is_named_thresholds_and_its_range_is_the_robots_own():
    result = colony_abm.run("paper", seed=2, overrides={"mechanism.name": "response_threshold"})
    obs = observations.checked(observations.from_frames(result.timeseries, result.events, result.scenario.to_dict()))
    fits = compare.compare(obs, intervals=False)
    assert compare.best(fits) == "response_threshold"
    low, width = {f.rule.name: f for f in fits}["response_threshold"].values
    assert low >= 0.3 and low + width <= 0.7  # the drawn thresholds lie inside the uniform [0.3, 0.7]
