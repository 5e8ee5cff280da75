"""A colony of several tasks: the survey's dynamics, the grown switching graph, the multi-task decisions."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from colony_abm import load, run
from colony_abm.core.model import ColonyModel
from colony_abm.core.tasks import allocation
from colony_abm.core.tasks.survey import SurveyField
from colony_abm.core.world.switching import GRAPH, State, build_graph, check
from colony_abm.errors import TransitionError
from colony_abm.mechanisms import registry
from colony_abm.mechanisms.multitask import compiled, compiled_positive
from colony_abm.mechanisms.multitask.centralised import TasksCentralised
from colony_abm.mechanisms.multitask.contract import TaskColonyView, TaskDecision
from colony_abm.mechanisms.multitask.equilibrium import CLOSED, solve
from colony_abm.mechanisms.multitask.negative_feedback import TasksNegativeFeedback
from colony_abm.mechanisms.multitask.positive_feedback import DEFAULT_TASKS as POSITIVE_TASKS
from colony_abm.mechanisms.multitask.positive_feedback import PositiveTask, TasksPositiveFeedback
from colony_abm.mechanisms.multitask.response_threshold import DEFAULT_TASKS as THRESHOLD_TASKS
from colony_abm.mechanisms.multitask.response_threshold import TasksResponseThreshold, ThresholdTask, _sorted_unique
from colony_abm.runs.simulation import collect

SHORT = {"time.horizon": 300.0, "time.steps": 300}


@pytest.fixture(scope="module")
def two_task_runs():
    return [run("paper_two_tasks", seed=seed) for seed in range(3)]


def field(**kw: float) -> SurveyField:
    args = {"side": 10.0, "radius": 29.75, "nest_radius": 5.0, "decay": 0.01, "initial": 1.0, "floor": 0.2,
            "search_radius": 15.0} | kw
    return SurveyField(**args)


# ---------------------------------------------------------------- the survey field

def test_coverage_decays_at_its_rate_and_a_surveyor_restores_its_cell():
    f = field()
    f.update(2.0, np.array([12.0 + 3.0j]))
    j = f.cell_of(12.0 + 3.0j)
    assert j >= 0 and f.coverage[j] == 1.0
    others = np.delete(f.coverage, j)
    assert np.all(others == 1.0 - 0.02)
    assert f.theta == pytest.approx(1.0 - f.coverage.mean())


def test_coverage_never_falls_below_zero_and_the_floor_is_the_failure():
    f = field(decay=1.0)
    f.update(0.5, np.zeros(0, dtype=complex))
    assert not f.failed and f.mean == 0.5
    f.update(10.0, np.zeros(0, dtype=complex))
    assert np.all(f.coverage == 0.0) and f.failed and f.theta == 1.0


def test_a_cell_whose_centre_is_in_the_nest_or_outside_the_arena_is_no_cell():
    f = field(side=4.0)
    assert f.cell_of(0.5 + 0.5j) == -1 and f.cell_of(40.0 + 0.0j) == -1
    assert all(f.cell_of(c) == j for j, c in enumerate(f.centres))


def test_a_surveyor_heads_for_the_least_covered_cell_near_it_not_its_own():
    f = field()
    here = f.cell_of(15.0 + 5.0j)
    near = np.flatnonzero(np.abs(f.centres - (15.0 + 5.0j)) <= 15.0)
    far = np.setdiff1d(np.arange(f.centres.size), near)
    f.coverage[far] = 0.0  # barer, but out of reach
    f.coverage[here] = 0.1  # its own cell is left out
    pick = near[near != here][-1]
    f.coverage[pick] = 0.5
    assert f.target_of(15.0 + 5.0j, leave_out=here) == pick
    f.coverage[:] = 1.0  # all equal: the nearest, then the lowest index
    distance = np.abs(f.centres - (15.0 + 5.0j))
    distance[here] = np.inf
    assert f.target_of(15.0 + 5.0j, leave_out=here) == int(np.argmin(distance))
    assert f.nearby_minimum(15.0 + 5.0j) == 1.0


def test_the_search_visits_the_radius_window_and_picks_as_the_rule_over_every_cell_says():
    # the compiled search looks only at the cells around a surveyor (the large-swarm saving); the rule is
    # over every cell: least covered within the radius, then nearest, then lowest index; none: the nearest
    rng = np.random.default_rng(np.random.SeedSequence(16))
    for case in range(60):
        side, search = rng.choice([4.0, 10.0, 25.0]), rng.choice([3.0, 15.0, 40.0])
        f = field(side=side, search_radius=search, radius=float(rng.uniform(30.0, 90.0)))
        f.coverage[:] = rng.choice([0.0, 0.5, 1.0], f.centres.size) if case % 2 else rng.uniform(0, 1, f.centres.size)
        for _ in range(25):
            z = complex(*rng.uniform(-100.0, 100.0, 2)) if rng.uniform() < 0.3 else complex(rng.choice(f.centres))
            leave_out = int(rng.integers(-1, f.centres.size))
            d = np.hypot(f.centres.real - z.real, f.centres.imag - z.imag)
            others = [j for j in range(f.centres.size) if j != leave_out]
            near = [j for j in others if d[j] <= search]
            want = (min(near, key=lambda j: (f.coverage[j], d[j], j)) if near
                    else min(others, key=lambda j: (d[j], j)) if others else leave_out)
            assert f.target_of(z, leave_out) == want
            low = [f.coverage[j] for j in range(f.centres.size) if d[j] <= search]
            assert f.nearby_minimum(z) == min([1.0, *low])


# ---------------------------------------------------------------- the switching graph

def test_the_one_task_graph_is_unchanged_and_the_survey_adds_its_own_edges():
    assert set(GRAPH.nodes) == {State.IDLE, State.FORAGE, State.RETURN, State.REMOVED}
    two = build_graph(("forage", "survey"))
    added = {(u, v, d["cause"]) for u, v, d in two.edges(data=True)} - {
        (u, v, d["cause"]) for u, v, d in GRAPH.edges(data=True)}
    assert added == {(State.IDLE, State.SURVEY, "survey_start"), (State.SURVEY, State.IDLE, "survey_end"),
                     (State.SURVEY, State.REMOVED, "recruit")}


def test_a_surveyor_never_forages_directly_and_a_forager_never_surveys():
    two = build_graph(("forage", "survey"))
    for src, dst in ((State.SURVEY, State.FORAGE), (State.RETURN, State.SURVEY), (State.FORAGE, State.SURVEY)):
        assert not two.has_edge(src, dst)
    with pytest.raises(TransitionError, match="Idle -> Survey"):
        check(State.IDLE, State.SURVEY, "survey_start")  # the paper's colony has no survey


@pytest.mark.parametrize("seed", range(3))
def test_every_transition_of_a_two_task_run_is_an_edge_of_its_graph(two_task_runs, seed):
    two = build_graph(("forage", "survey"))
    allowed = {(u.label, v.label, d["cause"]) for u, v, d in two.edges(data=True)}
    events = two_task_runs[seed].events
    moves = events[events["from_state"] != "-"]
    assert set(moves[["from_state", "to_state", "kind"]].itertuples(index=False, name=None)) <= allowed
    assert (moves["kind"] == "survey_start").sum() > 0 and (moves["kind"] == "survey_end").sum() > 0


# ---------------------------------------------------------------- the run

def test_the_counts_of_a_two_task_run_follow_its_events(two_task_runs):
    for r in two_task_runs:
        ts, ev = r.timeseries, r.events
        start = ev[ev["kind"] == "survey_start"]["t"].to_numpy()
        end = ev[ev["kind"] == "survey_end"]["t"].to_numpy()
        taken = ev[(ev["kind"] == "recruit") & (ev["from_state"] == "Survey")]["t"].to_numpy()
        t = ts["t"].to_numpy()
        expected = ((start[None, :] <= t[:, None]).sum(axis=1) - (end[None, :] <= t[:, None]).sum(axis=1)
                    - (taken[None, :] <= t[:, None]).sum(axis=1))
        assert np.array_equal(ts["n_survey"].to_numpy(), expected)
        assert np.array_equal(ts["n_present"], ts["n_idle"] + ts["n_forage"] + ts["n_return"] + ts["n_survey"])
        assert np.array_equal(ts["n_task_forage"], ts["n_forage"] + ts["n_return"])
        assert np.array_equal(ts["theta_forage"], ts["theta"])


def test_the_per_task_equilibrium_columns_are_the_mechanisms(two_task_runs):
    r = two_task_runs[0]
    ts = r.timeseries.iloc[::97]
    model_mech = registry.build_tasks(r.scenario.mechanism.name, r.scenario.mechanism.params)
    want = model_mech.equilibria(ts[["theta_forage", "theta_survey"]].to_numpy(), ts["n_present"].to_numpy())
    assert np.array_equal(ts[["n_star_forage", "n_star_survey"]].to_numpy(), want)
    assert np.array_equal(ts["n_star"].to_numpy(), want[:, 0])


def test_a_two_task_run_is_the_same_for_the_same_seed(two_task_runs):
    again = run("paper_two_tasks", seed=0)
    pd.testing.assert_frame_equal(again.timeseries, two_task_runs[0].timeseries)
    pd.testing.assert_frame_equal(again.events, two_task_runs[0].events)


def test_stepping_a_two_task_model_gives_the_run(two_task_runs):
    model = ColonyModel("paper_two_tasks", seed=1)
    while model.running:
        model.step()
    pd.testing.assert_frame_equal(model.recorder.frame(), two_task_runs[1].timeseries)


def test_a_survey_nobody_patrols_fails_when_its_coverage_falls_below_the_floor():
    # survey far too dear: never in the support, so the coverage only decays, 0.003 per second from 1
    r = run("paper_two_tasks", seed=0, overrides={"mechanism.params.tasks": [
        {"name": "forage"}, {"name": "survey", "cost": 50.0, "lambda": 3.0}]})
    dt = r.scenario.time.dt
    coverage, k = 1.0, 0
    while coverage >= 0.2:
        k += 1
        coverage = max(coverage - 0.003 * dt, 0.0)
    assert r.summary["failed_task"] == "survey" and not r.summary["survived_survey"]
    assert r.summary["survived_forage"] and not r.survived
    assert r.summary["failure_time"] == pytest.approx(k * dt) and k * dt == pytest.approx(0.8 / 0.003, abs=dt)
    assert (r.events["kind"] == "survey_start").sum() == 0
    assert r.timeseries["t"].iloc[-1] == pytest.approx(k * dt)


def test_the_energy_store_failing_names_forage():
    r = run("paper_two_tasks", seed=0, overrides={"energy.initial": 5.0, "energy.trickle_loss": 1.0, **SHORT})
    assert r.summary["failed_task"] == "forage" and not r.summary["survived_forage"]


def test_a_surveyor_stops_only_after_its_patrol():
    never = run("paper_two_tasks", seed=0, overrides={"tasks.survey.patrol": 100000, **SHORT})
    assert (never.events["kind"] == "survey_end").sum() == 0 and never.timeseries["n_survey"].iloc[-1] > 0
    eager = run("paper_two_tasks", seed=0, overrides={"tasks.survey.patrol": 1, "tasks.survey.release": 0.0,
                                                       **SHORT})
    ev = eager.events
    starts, ends = ev[ev["kind"] == "survey_start"], ev[ev["kind"] == "survey_end"]
    assert len(ends) > 0
    for robot, t_end in ends[["robot", "t"]].itertuples(index=False):
        began = starts[(starts["robot"] == robot) & (starts["t"] < t_end)]["t"].max()
        assert t_end > began  # it reached a cell other than the one it started in first


def test_surveyors_restore_the_cells_they_patrol():
    model = ColonyModel("paper_two_tasks", seed=2)
    for _ in range(400):
        model.step()
    tasks = model.tasks
    surveyors = np.flatnonzero(model.swarm.state == State.SURVEY)
    cells = [tasks.field.cell_of(complex(z)) for z in model.swarm.z[surveyors]]
    model.step()
    assert all(tasks.field.coverage[c] == 1.0 for c in cells if c >= 0)


@pytest.mark.parametrize("name", registry.task_names())
def test_every_multi_task_mechanism_runs_a_two_task_colony(name):
    r = run("paper_two_tasks", seed=0, overrides={"mechanism.name": name, **SHORT})
    assert r.summary["failed_task"] in (None, "forage", "survey")
    assert {"theta_survey", "n_task_survey", "n_star_survey"} <= set(r.timeseries.columns)
    assert not math.isnan(r.summary["mean_theta_survey"])


def test_noisy_heterogeneous_robots_decide_robot_by_robot():
    r = run("paper_two_tasks", seed=0, overrides={"observation.theta_noise": 0.05, "robots.cost_spread": 0.2,
                                                   **SHORT})
    assert (r.events["kind"] == "survey_start").sum() > 0 and (r.events["kind"] == "draft").sum() > 0


def test_a_robots_forage_cost_is_the_forage_tasks_and_spreads_around_it():
    dear = {"mechanism.params.tasks": [{"name": "forage", "cost": 1.3, "lambda": 5.5},
                                       {"name": "survey", "lambda": 3.0}]}
    model = ColonyModel(load("paper_two_tasks", overrides=dear))
    assert np.all(model.swarm.cost == 1.3) and model.uniform
    spread = ColonyModel(load("paper_two_tasks", overrides=dear | {"robots.cost_spread": 0.1}))
    assert np.all(np.abs(spread.swarm.cost - 1.3) <= 0.1) and abs(spread.swarm.cost.mean() - 1.3) < 0.05
    thresholds = ColonyModel(load("paper_two_tasks", overrides={"mechanism.name": "tasks_response_threshold"}))
    assert np.all(thresholds.swarm.cost == 1.0)


# ---------------------------------------------------------------- compiled

def _states(count: int, seed: int = 0):
    """Random (n, theta, N) states of two tasks: counts 0..N, urgencies in [-1.5, 1.5]."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        big = int(rng.integers(1, 14))
        n = rng.integers(0, big + 1, 2).astype(np.float64)
        if n.sum() <= big:
            yield n, rng.uniform(-1.5, 1.5, 2), big


def test_the_compiled_rule_is_the_mechanisms_bit_for_bit_in_closed_form_and_within_1e_10_else():
    mech = TasksNegativeFeedback()
    params, out = compiled.rule_of(mech), np.empty(3)
    scarce = 0
    for n, theta, big in _states(4000):
        compiled.probabilities(params, n, theta, float(big), out)
        want = mech.solve(n, theta, big)
        if want.method == "closed form":
            assert np.array_equal(out, want.probabilities), (n, theta, big)
        else:
            scarce += 1
            assert np.allclose(out, want.probabilities, rtol=0.0, atol=1e-10), (n, theta, big)
    assert scarce > 100  # both cases are met


def test_the_compiled_equilibria_are_the_mechanisms():
    mech = TasksNegativeFeedback()
    rng = np.random.default_rng(1)
    theta, present = rng.uniform(-1.5, 1.5, (3000, 2)), rng.integers(0, 14, 3000)
    out = np.empty_like(theta)
    compiled.equilibria(compiled.rule_of(mech), theta, present.astype(np.float64), out)
    assert np.allclose(out, mech.equilibria(theta, present), rtol=0.0, atol=1e-10)


def test_only_the_exact_negative_feedback_class_is_compiled():
    assert compiled.rule_of(registry.build_tasks("tasks_positive_feedback", {})) is None


def test_the_compiled_threshold_equilibria_are_the_mechanisms_bit_for_bit():
    rng = np.random.default_rng(2)
    theta, present = rng.uniform(-0.5, 1.5, (3000, 2)), rng.integers(0, 14, 3000)
    for tasks in [THRESHOLD_TASKS,
                  (ThresholdTask("forage", 0.4, 0.4), ThresholdTask("survey", 0.1, 0.9, shift=0.2)),
                  (ThresholdTask("forage", 0.5, 0.5), ThresholdTask("survey", 0.5, 0.5))]:
        mech = TasksResponseThreshold(tasks=tasks)
        ours = mech.equilibria(theta, present)
        theirs = np.array([mech.equilibrium(t, int(n)) for t, n in zip(theta, present.tolist(), strict=True)])
        assert ours.tolist() == theirs.tolist()
        assert np.any(ours > 0.0)


def test_the_authority_s_compiled_targets_are_the_mechanisms_bit_for_bit():
    mech = TasksCentralised()
    rng = np.random.default_rng(3)
    theta, present = rng.uniform(-1.5, 1.5, (3000, 2)), rng.integers(0, 14, 3000)
    ours = mech.equilibria(theta, present)
    assert ours.tolist() == [mech.equilibrium(t, int(n)).tolist() for t, n in zip(theta, present.tolist(), strict=True)]
    closed = [solve(mech.games, np.zeros(2), t, int(n)).method == CLOSED for t, n in zip(theta, present.tolist(),
                                                                                         strict=True)]
    assert 100 < closed.count(False) < 2900  # robots scarce (Brent's level) and not: both are met


def test_an_epoch_sends_nobody_exactly_when_the_program_sends_nobody():
    mech = TasksCentralised()
    sites = (np.array([10 + 0j, -10 + 0j]), np.array([20 + 5j]))
    told = []
    for n, theta, big in _states(1500, seed=4):
        idle = int(big - n.sum())
        robots = np.arange(idle)
        view = TaskColonyView(robots, robots * (1 + 1j), np.ones((idle, 2)), sites, n, big, theta)
        nobody = mech.sends_nobody(theta, n, big, idle)
        assert nobody == (mech.assign(view).robots.size == 0)
        told.append(nobody)
    assert 100 < sum(told) < len(told) - 100


def test_the_compiled_positive_feedback_row_is_quad_s_within_1e_11():
    rng = np.random.default_rng(5)
    for tasks in [POSITIVE_TASKS, (PositiveTask("forage", sigma=0.0), PositiveTask("survey", gamma=0.03)),
                  (PositiveTask("forage", sigma=0.2), PositiveTask("survey", gamma=0.03, sigma=0.0)),
                  (PositiveTask("forage", sigma=0.1), PositiveTask("survey", gamma=0.1, sigma=0.02))]:
        mech = TasksPositiveFeedback(tasks=tasks)
        params, out = compiled_positive.rule_of(mech), np.empty(3)
        for _ in range(300):
            n, theta = rng.integers(0, 12, 2).astype(np.float64), rng.uniform(-0.2, 1.2, 2)
            compiled_positive.row(params, n, theta, out)
            assert np.allclose(out, mech.probabilities(n, theta, 12), rtol=0.0, atol=1e-11), (tasks, n, theta)
        theta, present = rng.uniform(-0.2, 1.2, (40, 2)), rng.integers(1, 13, 40)
        stars = np.empty_like(theta)
        compiled_positive.equilibria(params, theta, present.astype(np.float64), stars)
        assert np.allclose(stars, mech.equilibria(theta, present), rtol=0.0, atol=1e-8)
    assert compiled_positive.rule_of(TasksPositiveFeedback(tasks=POSITIVE_TASKS[:1])) is None  # two tasks only


@pytest.mark.parametrize("mechanism", ["tasks_negative_feedback", "tasks_response_threshold", "tasks_centralised",
                                       "tasks_positive_feedback"])
@pytest.mark.parametrize(("seed", "timing"), [(0, "next_step"), (1, "next_step"), (2, "same_step")])
def test_the_compiled_steps_give_the_run_python_gives_step_by_step(seed, timing, mechanism):
    settings = {"timing.draft_moves": timing, "mechanism.name": mechanism}
    compiled_model = ColonyModel("paper_two_tasks", seed=seed, **settings)
    compiled_model.run()
    model = ColonyModel("paper_two_tasks", seed=seed, **settings)
    model.tasks.compiled_steps = False  # Python runs every step's start and decision
    model.run()
    assert compiled_model.tasks.kernel_starts and not model.tasks.kernel_starts
    fast, slow = collect(compiled_model), collect(model)
    pd.testing.assert_frame_equal(fast.timeseries, slow.timeseries)
    pd.testing.assert_frame_equal(fast.events, slow.events)
    # the authority's epochs, those the kernel passed (0 s: no program solved) included, in order
    assert [x == 0.0 for x in compiled_model.solve_seconds] == [x == 0.0 for x in model.solve_seconds]
    assert compiled_model.next_epoch == model.next_epoch


def test_a_snapshot_of_a_two_task_colony_keeps_the_survey_coverage(two_task_runs, paper):
    snap = two_task_runs[0].snapshots[0]
    assert snap.cells is not None and snap.coverage is not None and snap.cells.size == snap.coverage.size == 32
    assert np.all((snap.coverage >= 0.0) & (snap.coverage <= 1.0))
    one = run(paper, seed=0, overrides=SHORT | {"recording.snapshots": [10.0]}).snapshots[0]
    assert one.cells is None and one.coverage is None


def test_the_compiled_cuts_are_np_unique_s():
    rng = np.random.default_rng(3)
    for _ in range(500):
        cuts = rng.choice([0.0, -0.0, 0.25, 0.5, 1.0, rng.uniform()], 6)
        values, count = _sorted_unique(cuts.copy())
        assert values[:count].tolist() == np.unique(cuts).tolist()
    values, count = _sorted_unique(np.array([0.5, np.nan, 0.1, 0.1, 0.2, 0.3]))
    assert count == 5 and np.isnan(values[count - 1])


def test_the_compiled_threshold_rows_are_the_mechanism_s_choices():
    rng = np.random.default_rng(8)
    for tasks in [THRESHOLD_TASKS, (ThresholdTask("forage", 0.4, 0.4), ThresholdTask("survey", 0.4, 0.4))]:
        mech = TasksResponseThreshold(tasks=tasks)
        thresholds = mech.robot_values(12, rng)["threshold"]
        robots = np.array([0, 3, 4, 7, 11])
        split = 0
        for _ in range(300):
            theta = rng.choice([rng.uniform(-0.5, 1.5), 0.6, 0.7], 2)
            decision = TaskDecision(robots, np.zeros((5, 2)), np.tile(theta, (5, 1)), 12, np.ones((5, 2)),
                                    {"threshold": thresholds[robots]})
            ours = np.empty((5, 3))
            allocation.threshold_rows(thresholds, robots, theta, ours)
            theirs = mech.choices(decision)
            assert ours.tolist() == theirs.tolist()
            split += int(np.any(ours == 0.5))
        assert split > 0 or tasks is THRESHOLD_TASKS
