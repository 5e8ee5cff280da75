"""Multi-task mechanisms keep the contract; with one task each is its single-task mechanism; bad input is one line."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import Bounds, LinearConstraint, milp

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import ColonyView, Decision, MechanismError, build, registry
from colony_abm.mechanisms.assignment import solve_assignment
from colony_abm.mechanisms.multitask.centralised import TasksCentralised, solve_task_assignment
from colony_abm.mechanisms.multitask.check import check_task_mechanism
from colony_abm.mechanisms.multitask.contract import (
    TaskAssignment,
    TaskColonyView,
    TaskDecision,
    checked_task_assignment,
    checked_task_probabilities,
)
from colony_abm.mechanisms.multitask.equilibrium import solve
from colony_abm.mechanisms.multitask.negative_feedback import NegativeTask
from colony_abm.mechanisms.multitask.positive_feedback import (
    PositiveTask,
    TasksPositiveFeedback,
    best_response_chances,
)
from colony_abm.mechanisms.multitask.response_threshold import (
    TasksResponseThreshold,
    ThresholdTask,
    winning_chances,
)

THETAS = np.round(np.linspace(-1.0, 1.5, 51), 10)


def test_the_task_registry_holds_the_four_mechanisms_and_the_single_task_registry_does_not():
    assert registry.task_names() == ["tasks_centralised", "tasks_negative_feedback", "tasks_positive_feedback",
                                     "tasks_response_threshold"]
    assert not set(registry.task_names()) & set(registry.names())


@pytest.mark.parametrize("name", registry.task_names())
def test_every_registered_multi_task_mechanism_passes_the_checker(name):
    check_task_mechanism(name)


@pytest.mark.parametrize("name", registry.task_names())
def test_every_multi_task_mechanism_with_one_task_passes_the_checker(name):
    check_task_mechanism(registry.build_tasks(name, {"tasks": [{"name": "only"}]}))


# ---------------------------------------------------------------- bad parameters: one line naming the field


@pytest.mark.parametrize("name, params, field", [
    ("tasks_negative_feedback", {"tasks": [{"name": "a", "lambda": 0}]}, "mechanism.params.tasks[0].lambda"),
    ("tasks_negative_feedback", {"tasks": [{"name": "a"}, {"name": "a"}]}, "mechanism.params.tasks[1].name"),
    ("tasks_negative_feedback", {"tasks": []}, "mechanism.params.tasks"),
    ("tasks_negative_feedback", {"tasks": [{"name": "a", "lamda": 2}]}, "mechanism.params.tasks[0].lamda"),
    ("tasks_negative_feedback", {"tasks": {"name": "a"}}, "mechanism.params.tasks"),
    ("tasks_negative_feedback", {"lambda": 2}, "mechanism.params.lambda"),
    ("tasks_response_threshold", {"tasks": [{"name": "a", "low": 0.9, "high": 0.1}]},
     "mechanism.params.tasks[0].low"),
    ("tasks_positive_feedback", {"tasks": [{"name": "a", "sigma": -0.1}]}, "mechanism.params.tasks[0].sigma"),
    ("tasks_centralised", {"solver": "simplex"}, "mechanism.params.solver"),
    ("tasks_centralised", {"solver": "milp"}, "mechanism.params.solver"),
    ("tasks_centralised", {"epoch": 0}, "mechanism.params.epoch"),
    ("tasks_nothing", {}, "mechanism.name"),
])
def test_a_bad_parameter_is_one_line_naming_the_field(name, params, field):
    with pytest.raises(ScenarioError) as caught:
        registry.build_tasks(name, params)
    message = str(caught.value)
    assert message.startswith(field + ":") and "\n" not in message


def test_a_threshold_list_of_the_wrong_length_names_its_task():
    mech = TasksResponseThreshold(tasks=(ThresholdTask("a"), ThresholdTask("b", thresholds=(0.5, 0.5))))
    with pytest.raises(ScenarioError, match=r"^mechanism.params.tasks\[1\].thresholds: needs one per robot \(3\)"):
        mech.robot_values(3, np.random.default_rng(0))


def test_the_same_parameters_build_the_same_instance():
    params = {"tasks": [{"name": "a", "lambda": 2.0}, {"name": "b"}]}
    assert registry.build_tasks("tasks_negative_feedback", params) is registry.build_tasks(
        "tasks_negative_feedback", params)


# ---------------------------------------------------------------- the framework's checks


def test_a_row_that_does_not_sum_to_one_or_leaves_0_1_is_rejected_naming_the_mechanism():
    class Broken(TasksPositiveFeedback):
        def choices(self, decision):
            return np.array([[0.5, 0.6, 0.0]])

    mech = Broken()
    decision = TaskDecision(np.array([4]), np.zeros((1, 2)), np.zeros((1, 2)), 12, np.ones((1, 2)))
    with pytest.raises(MechanismError, match=r"'tasks_positive_feedback' returned probabilities summing to 1\.1"):
        checked_task_probabilities(mech, decision)


def test_a_plan_sending_a_busy_robot_or_to_an_unknown_task_is_rejected():
    mech = TasksCentralised()
    with pytest.raises(MechanismError, match="robot 3, which is not idle"):
        checked_task_assignment(mech, TaskAssignment(np.array([3]), np.array([0]), np.array([0j])), np.array([1, 2]))
    with pytest.raises(MechanismError, match=r"robot 3, which is not idle"):  # the lowest of those not idle
        checked_task_assignment(mech, TaskAssignment(np.array([5, 3]), np.array([0, 0]), np.array([0j, 0j])),
                                np.array([1, 2]))
    with pytest.raises(MechanismError, match=r"the same robot twice: \[1, 1\]"):
        checked_task_assignment(mech, TaskAssignment(np.array([1, 1]), np.array([0, 1]), np.array([0j, 0j])),
                                np.array([1, 2]))
    with pytest.raises(MechanismError, match="task 2"):
        checked_task_assignment(mech, TaskAssignment(np.array([1]), np.array([2]), np.array([0j])), np.array([1, 2]))


# ---------------------------------------------------------------- one task is the single-task mechanism


@pytest.mark.parametrize("params", [{}, {"gamma": 0.2, "sigma": 0.3}, {"sigma": 0.0}, {"kappa": -0.25}])
def test_one_positive_task_is_the_best_response_value_for_value(params):
    single = build("positive_feedback_best_response", params)
    multi = TasksPositiveFeedback(tasks=(PositiveTask("only", **params),))
    for theta in THETAS:
        for n in range(12):
            for cost in (None, 0.7):
                c = None if cost is None else np.array([cost])
                row = multi.probabilities(np.array([float(n)]), np.array([theta]), 12, c)
                assert row[1] == single.probability(n, float(theta), 12, cost)
    for theta in THETAS[::5]:
        assert multi.equilibrium(np.array([theta]), 12)[0] == single.equilibrium(float(theta), 12)


@pytest.mark.parametrize("params", [{}, {"low": 0.5, "high": 0.5}, {"shift": 0.2}, {"low": 0.1, "high": 0.9}])
def test_one_threshold_task_is_response_threshold_value_for_value(params):
    single = build("response_threshold", params)
    multi = TasksResponseThreshold(tasks=(ThresholdTask("only", **params),))
    a, b = single.robot_values(12, np.random.default_rng(7)), multi.robot_values(12, np.random.default_rng(7))
    assert b["threshold"][:, 0].tolist() == a["threshold"].tolist()  # the same draws from the same generator
    for theta in THETAS:
        assert multi.probabilities(np.zeros(1), np.array([theta]), 12)[1] == single.probability(0, float(theta), 12)
        decision = TaskDecision(np.arange(12), np.zeros((12, 1)), np.full((12, 1), theta), 12, np.ones((12, 1)), b)
        rows = checked_task_probabilities(multi, decision)
        one = single.probabilities(Decision(np.arange(12), np.zeros(12), np.full(12, theta), 12, np.ones(12), a))
        assert rows[:, 1].tolist() == one.tolist()


def _views(rng: np.random.Generator, count: int, tasks: int):
    for _ in range(count):
        idle = np.sort(rng.choice(12, size=int(rng.integers(0, 13)), replace=False))
        sites = tuple(rng.uniform(-30, 30, int(rng.integers(0, 7))) + 1j * rng.uniform(-30, 30) for _ in range(tasks))
        cost = rng.uniform(0.5, 1.5, (idle.size, tasks))
        yield TaskColonyView(idle, rng.uniform(-5, 5, idle.size) + 1j * rng.uniform(-5, 5, idle.size), cost, sites,
                             rng.integers(0, 4, tasks).astype(np.float64), 12, rng.uniform(-0.2, 1.2, tasks))


@pytest.mark.parametrize("solver", ["assignment", "milp"])
def test_one_central_task_is_centralised_value_for_value(solver):
    single = build("centralised", {"solver": solver})
    multi = TasksCentralised(tasks=(NegativeTask("only", 1.0, 0.25, 5.5),), solver=solver)
    for theta in THETAS:
        for active in range(13):
            sent = multi.demands(np.array([theta]), np.array([float(active)]), 12, 12 - active)[0]
            assert sent == max(0, min(single.target(float(theta), 12) - active, 12 - active))
            assert multi.equilibrium(np.array([theta]), 12)[0] == single.equilibrium(float(theta), 12)
    for view in _views(np.random.default_rng(3), 150, 1):
        plan = multi.assign(view)
        one = single.assign(ColonyView(view.idle, view.positions, view.cost[:, 0], view.sites[0],
                                       int(view.n_active[0]), 12, float(view.theta[0])))
        assert plan.robots.tolist() == one.robots.tolist() and plan.targets.tolist() == one.targets.tolist()
        assert set(plan.tasks.tolist()) <= {0}


def test_the_multi_task_program_on_one_task_is_the_single_task_program():
    rng = np.random.default_rng(5)
    for _ in range(200):
        n, f = int(rng.integers(1, 10)), int(rng.integers(1, 6))
        robots, sources = rng.normal(size=n) + 1j * rng.normal(size=n), rng.normal(size=f) + 1j * rng.normal(size=f)
        cost, m = rng.uniform(0.5, 1.5, n), int(rng.integers(1, n + 1))
        rows, tasks, sites = solve_task_assignment(robots, (sources,), cost[:, None], np.array([m]))
        one = solve_assignment(robots, sources, cost, m)
        assert rows.tolist() == one[0].tolist() and sites.tolist() == one[1].tolist() and set(tasks) <= {0}


# ---------------------------------------------------------------- the central program is exact


def _plan_cost(robots, sites, cost, rows, tasks, where):
    return sum(cost[i, k] * abs(robots[i] - sites[k][s]) for i, k, s in zip(rows, tasks, where, strict=True))


def _exhaustive(robots, sites, cost, demand):
    """The least cost over every plan: each robot idle or at one slot, each task exactly its demand, sites capped."""
    n = robots.size
    options = [(-1, -1)] + [(k, s) for k in range(len(sites)) for s in range(sites[k].size) if demand[k]]
    caps = [math.ceil(d / sites[k].size) if d else 0 for k, d in enumerate(demand)]
    best = math.inf
    for choice in itertools.product(options, repeat=n):
        per_task = [sum(1 for k, _ in choice if k == t) for t in range(len(sites))]
        if per_task != list(demand):
            continue
        per_site = {}
        for k, s in choice:
            if k >= 0:
                per_site[k, s] = per_site.get((k, s), 0) + 1
        if any(v > caps[k] for (k, _), v in per_site.items()):
            continue
        best = min(best, sum(cost[i, k] * abs(robots[i] - sites[k][s]) for i, (k, s) in enumerate(choice) if k >= 0))
    return best


def test_the_multi_task_program_equals_an_exhaustive_search_on_tiny_instances():
    rng = np.random.default_rng(11)
    for _ in range(120):
        n, tasks = int(rng.integers(1, 6)), int(rng.integers(2, 4))
        robots = rng.integers(-3, 4, n) + 1j * rng.integers(-3, 4, n)  # integer points: ties happen
        sites = tuple(rng.integers(-3, 4, int(rng.integers(1, 3))) + 1j * rng.integers(-3, 4, 1)
                      for _ in range(tasks))
        cost = rng.choice([0.5, 1.0], (n, tasks))
        demand = np.zeros(tasks, dtype=np.int64)
        for _ in range(int(rng.integers(0, n + 1))):
            demand[int(rng.integers(0, tasks))] += 1
        rows, task_of, where = solve_task_assignment(robots, sites, cost, demand)
        assert np.bincount(task_of, minlength=tasks).tolist() == demand.tolist()
        assert rows.tolist() == sorted(set(rows.tolist()))
        for k in range(tasks):
            if demand[k]:
                assert np.bincount(where[task_of == k], minlength=sites[k].size).max() <= math.ceil(
                    demand[k] / sites[k].size)
        assert _plan_cost(robots, sites, cost, rows, task_of, where) == pytest.approx(
            _exhaustive(robots, sites, cost, demand), rel=1e-12, abs=1e-12)


def _milp_cost(robots, sites, cost, demand):
    """The same program handed to HiGHS as an integer program."""
    columns = [(i, k, s) for i in range(robots.size) for k in range(len(sites)) for s in range(sites[k].size)]
    c = np.array([cost[i, k] * abs(robots[i] - sites[k][s]) for i, k, s in columns])
    rows, lo, hi = [], [], []

    def add(member, low, high):
        rows.append([1.0 if member(col) else 0.0 for col in columns])
        lo.append(low)
        hi.append(high)

    for i in range(robots.size):
        add(lambda col, i=i: col[0] == i, 0, 1)
    for k in range(len(sites)):
        add(lambda col, k=k: col[1] == k, demand[k], demand[k])
        cap = math.ceil(demand[k] / sites[k].size) if demand[k] else 0
        for s in range(sites[k].size):
            add(lambda col, k=k, s=s: col[1:] == (k, s), 0, cap)
    result = milp(c, constraints=LinearConstraint(np.array(rows), lo, hi), integrality=np.ones(len(columns)),
                  bounds=Bounds(0, 1))
    return float(result.fun)


def test_the_multi_task_program_equals_the_integer_program_on_random_instances():
    rng = np.random.default_rng(13)
    for _ in range(60):
        n, tasks = int(rng.integers(2, 14)), int(rng.integers(2, 4))
        robots = rng.normal(size=n) * 5 + 1j * rng.normal(size=n) * 5
        sites = tuple(rng.normal(size=int(rng.integers(1, 5))) * 20 + 1j * rng.normal() * 20 for _ in range(tasks))
        cost = rng.uniform(0.5, 1.5, (n, tasks))
        demand = rng.multinomial(int(rng.integers(0, n + 1)), np.ones(tasks) / tasks)
        rows, task_of, where = solve_task_assignment(robots, sites, cost, demand)
        assert _plan_cost(robots, sites, cost, rows, task_of, where) == pytest.approx(
            _milp_cost(robots, sites, cost, demand), rel=1e-9, abs=1e-9)


def test_the_central_authority_sends_what_the_game_wants_at_most_the_idle_robots():
    mech = TasksCentralised()
    for view in _views(np.random.default_rng(17), 200, 2):
        plan = checked_task_assignment(mech, mech.assign(view), view.idle)
        d = mech.demands(view.theta, view.n_active, view.n_present, view.idle.size)
        have_sites = np.array([s.size > 0 for s in view.sites])
        assert np.bincount(plan.tasks, minlength=2).tolist() == np.where(have_sites, d, 0).tolist()
        assert d.sum() <= view.idle.size


def test_scarce_robots_are_split_as_the_game_splits_them():
    mech = TasksCentralised()
    theta, active = np.array([0.748, 0.748]), np.array([3.0, 1.0])  # alone, n* = 6.9 and 6.3: 13.2 > 12 robots
    counts = solve(mech.games, active, theta, 12).counts  # water-filling: 6.30 and 5.70
    d = mech.demands(theta, active, 12, 8)
    assert counts.sum() == pytest.approx(12.0)
    assert d.sum() == 8 and np.all(np.abs(d + active - counts) < 1.0)


# ---------------------------------------------------------------- the numerical chances against sampling

# no spread, or a spread sampling can resolve (a spread of a few ulps draws ties that the exact chances do not have)
SPREAD = st.one_of(st.just(0.0), st.floats(1e-3, 0.6))


@settings(max_examples=25, deadline=None)
@given(a=st.lists(st.floats(-0.5, 0.5), min_size=2, max_size=3), sigma=st.lists(SPREAD, min_size=3, max_size=3))
def test_the_best_response_chances_are_what_sampling_finds(a, sigma):
    a_, s_ = np.array(a), np.array(sigma[:len(a)])
    rng = np.random.default_rng(0)
    draws = a_ + s_ * rng.standard_normal((200_000, a_.size))
    choice = np.hstack([np.zeros((draws.shape[0], 1)), draws]).argmax(axis=1)
    sampled = np.bincount(choice, minlength=a_.size + 1)[1:] / draws.shape[0]
    exact = best_response_chances(a_, s_)
    if np.unique(a_[s_ == 0]).size == (s_ == 0).sum():  # no tie between points (sampling breaks ties to the first)
        assert exact == pytest.approx(sampled, abs=5e-3)
    assert exact.sum() <= 1.0 + 1e-9


@settings(max_examples=25, deadline=None)
@given(lo=st.lists(st.floats(-0.6, 0.4), min_size=2, max_size=3), width=st.lists(SPREAD, min_size=3, max_size=3))
def test_the_threshold_populations_chances_are_what_sampling_finds(lo, width):
    lo_ = np.array(lo)
    hi_ = lo_ + np.array(width[:lo_.size])
    rng = np.random.default_rng(0)
    draws = rng.uniform(lo_, hi_, (200_000, lo_.size))
    choice = np.hstack([np.zeros((draws.shape[0], 1)), draws]).argmax(axis=1)
    sampled = np.bincount(choice, minlength=lo_.size + 1)[1:] / draws.shape[0]
    points = lo_[hi_ <= lo_]
    if np.unique(points).size == points.size:
        assert winning_chances(lo_, hi_) == pytest.approx(sampled, abs=5e-3)


def test_a_robot_stimulated_by_two_tasks_starts_the_one_furthest_below_its_threshold():
    mech = TasksResponseThreshold()
    thresholds = np.array([[0.6, 0.5], [0.6, 0.5], [0.2, 0.2], [0.55, 0.55]])
    decision = TaskDecision(np.arange(4), np.zeros((4, 2)), np.array([[0.5, 0.6]] * 4), 12, np.ones((4, 2)),
                            {"threshold": thresholds})
    rows = checked_task_probabilities(mech, decision)
    # signals 0.5 and 0.4: excesses 0.1 / 0.1 (a tie), 0.1 / 0.1, none, 0.05 / 0.15
    assert rows.tolist() == [[0, 0.5, 0.5], [0, 0.5, 0.5], [1, 0, 0], [0, 0, 1]]
