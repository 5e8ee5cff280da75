"""The multi-task negative-feedback game: one task is today's game, and the equilibrium is the brute force's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from colony_abm.mechanisms import NegativeFeedback
from colony_abm.mechanisms.multitask.equilibrium import CLOSED, NUMERICAL
from colony_abm.mechanisms.multitask.negative_feedback import NegativeTask, TasksNegativeFeedback
from colony_abm.theory import tasks as theory

THETAS = np.round(np.linspace(-1.5, 1.5, 121), 10)
PARAMETERS = [(1.0, 0.25, 5.5), (1.0, 0.25, 0.75 * math.e), (1.2, 0.0, 1.0), (0.8, 0.5, 10.0), (1.0, -0.25, 30.0)]


def one_task(cost: float, kappa: float, lam: float) -> TasksNegativeFeedback:
    return TasksNegativeFeedback(tasks=(NegativeTask("only", cost, kappa, lam),))


def game(*tasks: tuple[float, float, float]) -> TasksNegativeFeedback:
    return TasksNegativeFeedback(tasks=tuple(NegativeTask(f"t{i}", *t) for i, t in enumerate(tasks)))


# ---------------------------------------------------------------- one task is today's mechanism


@pytest.mark.parametrize("params", PARAMETERS)
@pytest.mark.parametrize("robots", [1, 6, 12, 40])
def test_one_task_gives_negative_feedbacks_probability_value_for_value(params, robots):
    single, multi = NegativeFeedback(*params), one_task(*params)
    for theta in THETAS:
        for n in range(robots):
            row = multi.probabilities(np.array([float(n)]), np.array([theta]), robots)
            assert row[1] == single.probability(n, float(theta), robots)
            assert row[0] == 1.0 - row[1]


@pytest.mark.parametrize("params", PARAMETERS)
def test_one_task_gives_the_same_probability_for_a_robot_with_its_own_cost(params):
    single, multi = NegativeFeedback(*params), one_task(*params)
    for cost in (0.5, 1.0, 1.3):
        for theta in THETAS[::4]:
            for n in (0.0, 2.5, 7.0):
                got = multi.probabilities(np.array([n]), np.array([theta]), 12, np.array([cost]))[1]
                assert got == single.probability(n, float(theta), 12, cost)


@pytest.mark.parametrize("params", PARAMETERS)
@pytest.mark.parametrize("robots", [1, 6, 12, 40])
def test_one_task_gives_negative_feedbacks_n_star_value_for_value(params, robots):
    single, multi = NegativeFeedback(*params), one_task(*params)
    for theta in THETAS:
        assert multi.equilibrium(np.array([theta]), robots)[0] == single.equilibrium(float(theta), robots)
    column = multi.equilibria(THETAS[:, None], np.full(THETAS.size, robots))[:, 0]
    assert column.tolist() == single.equilibria(THETAS, np.full(THETAS.size, robots)).tolist()


@pytest.mark.parametrize("params", PARAMETERS)
@pytest.mark.parametrize("robots", [1, 6, 12, 40])
def test_one_tasks_bounds_are_lemma_1s_value_for_value(params, robots):
    single, multi = NegativeFeedback(*params), one_task(*params)
    for theta in THETAS[::10]:
        (b,) = theory.task_bounds(multi, np.array([theta]), robots)
        assert b.unbounded == single.bounds()
        assert b.finite == single.bounds(robots)
        assert b.dominated_at_or_below == single.bounds(robots)[0]
        assert b.dominant_at_or_above == single.bounds(robots + 1)[1]  # the counts reach N, the robot included


@pytest.mark.parametrize("params", PARAMETERS)
def test_one_task_is_dominant_exactly_where_the_single_task_rule_sends_every_idle_robot(params):
    single, multi = NegativeFeedback(*params), one_task(*params)
    for theta in THETAS:
        (b,) = theory.task_bounds(multi, np.array([theta]), 12)
        if abs(theta - b.dominant_at_or_above) > 1e-9:
            assert b.dominant == (single.probability(0, float(theta), 12) == 1.0)


def test_one_task_passes_its_notes_on_naming_the_task():
    assert one_task(1.0, 0.25, 5.5).notes() == [f"task only: {line}" for line in NegativeFeedback().notes()]


# ---------------------------------------------------------------- the equilibrium's structure


def test_with_idle_robots_to_spare_each_task_follows_the_single_task_rule_over_the_colonys_idle_robots():
    m = game((1.0, 0.25, 5.5), (1.0, 0.25, 3.0))
    eq = m.solve(np.array([1.0, 0.0]), np.array([0.5, 0.5]), 12)
    assert eq.method == CLOSED and eq.level == 0.0 and eq.idle_played and eq.support == (0, 1)
    for k, g in enumerate(m.games):
        assert eq.probabilities[k + 1] == (g.expected_foragers(0.5) - [1.0, 0.0][k]) / 11
    assert eq.counts[0] == m.games[0].expected_foragers(0.5)


def test_when_robots_are_scarce_every_idle_robot_works_and_the_tasks_marginal_utilities_are_equal():
    m = game((1.0, 0.25, 5.5), (1.0, 0.25, 3.0))
    eq = m.solve(np.zeros(2), np.array([0.74, 0.74]), 12)  # n* = 5.7 and 5.7: 11.4 wanted... scarce at 0.745
    eq = m.solve(np.zeros(2), np.array([0.748, 0.748]), 12)
    assert eq.method == NUMERICAL and eq.probabilities[0] == 0.0 and eq.level > 0.0
    assert eq.probabilities.sum() == pytest.approx(1.0, abs=1e-12)
    u = [g.marginal_utility(c, 0.748) for g, c in zip(m.games, eq.counts, strict=True)]
    assert u == pytest.approx([eq.level, eq.level], abs=1e-12)


def test_a_dominant_task_takes_the_robots_the_others_do_not_want_more():
    m = game((1.0, 0.25, 5.5), (1.0, 0.25, 3.0))
    eq = m.solve(np.zeros(2), np.array([0.2, 0.9]), 12)  # theta_2 >= c - kappa: task 2 dominant over idling
    assert eq.probabilities[0] == 0.0 and eq.support == (0, 1)
    assert eq.level > 0.9 - 0.75
    assert m.games[0].marginal_utility(eq.counts[0], 0.2) == pytest.approx(eq.level, abs=1e-12)


def test_a_task_too_dear_or_without_urgency_leaves_the_support():
    m = game((1.0, 0.25, 5.5), (5.0, 0.25, 3.0))  # the second costs 5: pi_2 <= 0 for every theta <= 1
    for theta in np.linspace(0.0, 1.0, 11):
        eq = m.solve(np.zeros(2), np.array([theta, theta]), 12)
        assert eq.probabilities[2] == 0.0 and 1 not in eq.support
    calm = game((1.0, 0.25, 2.0), (1.0, 0.25, 2.0))
    eq = calm.solve(np.zeros(2), np.array([0.6, -0.5]), 12)  # no urgency on the second: lambda/e - 0.75 - 0.5 < 0
    assert eq.support == (0,) and eq.probabilities[2] == 0.0


def test_identical_tasks_get_identical_probabilities_in_both_cases():
    m = game((1.0, 0.25, 4.0), (1.0, 0.25, 4.0), (1.0, 0.25, 4.0))
    for theta in (0.3, 0.6, 0.749, 0.8):
        eq = m.solve(np.zeros(3), np.full(3, theta), 12)
        assert eq.probabilities[1] == eq.probabilities[2] == eq.probabilities[3]


def test_no_idle_robot_left_means_the_best_response_with_ties_split():
    m = game((1.0, 0.25, 4.0), (1.0, 0.25, 4.0))
    assert m.probabilities(np.array([6.0, 6.0]), np.array([0.9, 0.9]), 12).tolist() == [0.0, 0.5, 0.5]
    assert m.probabilities(np.array([6.0, 6.0]), np.array([0.1, 0.1]), 12).tolist() == [1.0, 0.0, 0.0]


def test_a_dominated_task_is_never_played():
    m = game((1.0, 0.25, 5.5), (1.0, 0.25, 0.5))
    theta = np.array([0.9, 0.0])  # task 1 dominant: its worst pi (11 others) beats task 2's best
    first, second = theory.task_bounds(m, theta, 12)
    assert first.dominant and second.dominated
    eq = m.solve(np.zeros(2), theta, 12)
    assert eq.probabilities.tolist() == [0.0, 1.0, 0.0]


def test_the_closed_form_and_the_root_meet_at_the_boundary_between_the_cases():
    m = game((1.0, 0.25, 5.5), (1.0, 0.25, 3.0))
    # theta on both tasks where the n* add up to exactly 12: both cases give the same strategy
    g0, g1 = m.games
    lo, hi = 0.0, 0.75
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g0.expected_foragers(mid) + g1.expected_foragers(mid) < 12 else (lo, mid)
    below, above = m.solve(np.zeros(2), np.full(2, lo), 12), m.solve(np.zeros(2), np.full(2, hi), 12)
    assert below.method == CLOSED and above.method == NUMERICAL
    assert below.probabilities == pytest.approx(above.probabilities, abs=1e-9)


# ---------------------------------------------------------------- against brute force


def _nearest_grid_point(p: np.ndarray, steps: int) -> np.ndarray:
    """The multiple of 1 / steps nearest p on the simplex (largest remainders)."""
    scaled = p * steps
    base = np.floor(scaled)
    rest = int(steps - base.sum())
    base[np.argsort(-(scaled - base), kind="stable")[:rest]] += 1
    return base / steps


def _check_against_brute_force(m: TasksNegativeFeedback, n: np.ndarray, theta: np.ndarray, robots: int,
                               steps: int) -> float:
    """Check the equilibrium against the grid; return the largest gap between the grid's best and it."""
    eq = m.solve(n, theta, robots)
    p = eq.probabilities
    assert theory.exploitability(m, p, n, theta, robots)[0] <= 1e-9  # it is an equilibrium
    grid = theory.simplex_grid(m.task_count + 1, steps)
    e = theory.exploitability(m, grid, n, theta, robots)
    assert e.min() >= -1e-12  # nothing beats an equilibrium
    near = theory.exploitability(m, _nearest_grid_point(p, steps), n, theta, robots)[0]
    best = grid[int(np.argmin(e))]
    assert e.min() <= near
    # e(q) >= sum_k mu_k(q) (q_k - p_k)^2 for every q (strong monotonicity): nothing on the grid is nearly an
    # equilibrium far from p, and the grid's best lies where the bound allows
    mu = theory.strong_monotonicity(m, grid, p, n, robots)
    distance = ((grid[:, 1:] - p[1:]) ** 2 * mu).sum(axis=1)
    assert np.all(e + 1e-12 >= distance)
    assert distance[int(np.argmin(e))] <= near + 1e-12
    return float(np.abs(best - p).max())


task = st.tuples(st.floats(0.5, 2.0), st.floats(-0.25, 0.5), st.floats(0.5, 10.0))


@settings(max_examples=60, deadline=None)
@given(tasks=st.lists(task, min_size=2, max_size=3), thetas=st.lists(st.floats(-0.5, 1.2), min_size=3, max_size=3),
       robots=st.integers(2, 12), busy=st.lists(st.integers(0, 4), min_size=3, max_size=3))
def test_the_equilibrium_is_the_brute_forces_on_a_grid(tasks, thetas, robots, busy):
    m = game(*tasks)
    k = m.task_count
    n = np.array(busy[:k], dtype=np.float64)
    assume(n.sum() < robots)
    _check_against_brute_force(m, n, np.array(thetas[:k]), robots, 60 if k == 2 else 30)


@settings(max_examples=200, deadline=None)
@given(tasks=st.lists(task, min_size=2, max_size=4), thetas=st.lists(st.floats(-1.0, 1.5), min_size=4, max_size=4),
       robots=st.integers(2, 20), busy=st.lists(st.integers(0, 4), min_size=4, max_size=4))
def test_a_dominated_task_is_never_played_and_a_dominant_one_takes_every_idle_robot(tasks, thetas, robots, busy):
    m = game(*tasks)
    n, theta = np.array(busy[:m.task_count], dtype=np.float64), np.array(thetas[:m.task_count])
    assume(n.sum() < robots)
    p = m.probabilities(n, theta, robots)
    for k, b in enumerate(theory.task_bounds(m, theta, robots)):
        if b.theta < b.dominated_at_or_below - 1e-9:
            assert p[k + 1] == 0.0
        if b.theta > b.dominant_at_or_above + 1e-9:
            assert p[k + 1] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("tasks, theta", [
    (((1.0, 0.25, 5.5), (9.0, 0.25, 3.0)), (0.5, 0.5)),     # the second far too dear: out of the support
    (((1.0, 0.25, 5.5), (1.0, 0.25, 3.0)), (0.5, -1.0)),    # the second without urgency: out
    (((1.0, 0.25, 5.5), (1.0, 0.25, 3.0)), (0.748, 0.748)),  # scarce robots: idle out of the support
    (((1.0, 0.25, 4.0), (1.0, 0.25, 4.0)), (0.6, 0.6)),     # a tie
    (((1.0, 0.25, 4.0), (1.0, 0.25, 4.0)), (0.9, 0.9)),     # a tie of dominant tasks
    (((1.0, 0.25, 5.5), (1.0, 0.25, 3.0)), (0.2, 0.9)),     # one dominant task
])
def test_named_cases_against_brute_force(tasks, theta):
    assert _check_against_brute_force(game(*tasks), np.zeros(2), np.array(theta), 12, 200) <= 2.0 / 200


# ---------------------------------------------------------------- the analysis


def test_the_analysis_names_the_support_the_probabilities_and_the_bounds():
    m = game((1.0, 0.25, 5.5), (5.0, 0.25, 3.0))
    a = theory.analyse_tasks(m, np.array([0.5, 0.5]), 12)
    text = a.text()
    assert "support: t0" in text and "p(t1) = 0.000000" in text and "Lemma 1" in text
    table = a.table()
    assert table["in_support"].tolist() == [True, False]
    assert table["verdict"].tolist() == ["neither", "dominated"]
    assert table["expected_count"].iloc[0] == pytest.approx(NegativeFeedback().expected_foragers(0.5))


# ---------------------------------------------------------------- the command


TWO_TASKS = """
[[task]]
name = "forage"
theta = 0.5
lambda = 5.5

[[task]]
name = "survey"
theta = 0.3
cost = 0.9
lambda = 3.0
active = 1
"""


def test_the_game_command_prints_the_support_probabilities_counts_and_bounds_of_several_tasks(tmp_path, capsys):
    from colony_abm.commands.main import main

    path = tmp_path / "two.toml"
    path.write_text(TWO_TASKS)
    assert main(["game", "--tasks", str(path), "--robots", "12"]) == 0
    out = capsys.readouterr().out
    eq = game((1.0, 0.25, 5.5), (0.9, 0.25, 3.0)).solve(np.array([0.0, 1.0]), np.array([0.5, 0.3]), 12)
    assert "support: forage, survey" in out
    assert f"p(forage) = {eq.probabilities[1]:.6f}, expected robots {eq.counts[0]:.4f}" in out
    assert f"p(survey) = {eq.probabilities[2]:.6f}" in out and f"p(idle) = {eq.probabilities[0]:.6f}" in out
    assert "task survey: Lemma 1 against idling" in out and "dominated (never played) for theta <=" in out


@pytest.mark.parametrize("text, extra, message", [
    ('[[task]]\nname = "a"\ntheta = "x"\n', [], "task[0].theta: must be a number, got str 'x'"),
    ('[[task]]\nname = "a"\n', [], "task[0].theta: missing"),
    ('[[task]]\nname = "a"\ntheta = 0.5\nlambda = -1\n', [], "task[0].lambda: must be > 0.0"),
    ('[[task]]\nname = "a"\ntheta = 0.5\n[[task]]\nname = "a"\ntheta = 0.1\n', [], "task[1].name: task names must be"),
    ('[[task]]\nname = "a"\ntheta = 0.5\nactive = 12\n', [], "must be fewer than --robots (12)"),
    ('[[task]\n', [], "--tasks: cannot read"),
    ('[[task]]\nname = "a"\ntheta = 0.5\n', ["--set", "lambda=2"], "--tasks: --set does not apply"),
    ('[[task]]\nname = "a"\ntheta = 0.5\n', ["negative_feedback"], "--tasks: MECHANISM does not apply"),
])
def test_the_game_command_rejects_a_bad_task_file_in_one_line_with_status_2(tmp_path, capsys, text, extra, message):
    from colony_abm.commands.main import main

    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["game", *extra, "--tasks", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_a_missing_task_file_is_one_line_with_status_2(tmp_path, capsys):
    from colony_abm.commands.main import main

    assert main(["game", "--tasks", str(tmp_path / "none.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tasks: cannot read" in err[0]
