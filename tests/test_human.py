"""The human: which robots a recruitment takes, and what happens to them."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm import run
from colony_abm.core.world.human import choose
from colony_abm.core.world.switching import State

IDLE, F, R, X = State.IDLE, State.FORAGE, State.RETURN, State.REMOVED
STATE = np.array([IDLE, F, R, IDLE, X, F, IDLE, R], dtype=np.int8)


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def test_foragers_first_takes_every_active_robot_before_any_idle_one(rng):
    taken = choose("foragers_first", 5, STATE, rng)
    assert set(taken[:4]) == {1, 2, 5, 7}
    assert STATE[taken[4]] == IDLE


def test_idle_first_takes_every_idle_robot_before_any_active_one(rng):
    taken = choose("idle_first", 4, STATE, rng)
    assert set(taken[:3]) == {0, 3, 6}
    assert STATE[taken[3]] in (F, R)


S = State.SURVEY
TWO_TASKS = np.array([IDLE, F, S, IDLE, X, R, S, IDLE, F], dtype=np.int8)


def test_foragers_first_takes_the_foragers_then_the_surveyors_then_the_idle(rng):
    taken = choose("foragers_first", 7, TWO_TASKS, rng)
    assert set(taken[:3]) == {1, 5, 8} and set(taken[3:5]) == {2, 6}
    assert set(TWO_TASKS[taken[5:]]) == {IDLE}


def test_idle_first_counts_a_surveyor_as_working_not_idle(rng):
    taken = choose("idle_first", 5, TWO_TASKS, rng)
    assert set(taken[:3]) == {0, 3, 7}
    assert set(TWO_TASKS[taken[3:]]) <= {F, R, S}


def test_surveyors_and_foragers_are_shuffled_together_after_the_idle_ones():
    seen = set()
    for seed in range(40):
        taken = choose("idle_first", 4, TWO_TASKS, np.random.default_rng(seed))
        seen.add(int(TWO_TASKS[taken[3]]))
    assert seen == {F, R, S}  # the working robots form one group: any of them can come fourth


def test_with_no_surveyor_the_draws_are_the_one_task_rule():
    """The one-task order: the active robots permuted, then the idle ones (the rule before surveyors)."""
    for seed in range(20):
        old = np.random.default_rng(seed)
        present = np.flatnonzero(STATE != X)
        active = (STATE[present] == F) | (STATE[present] == R)
        expected = np.concatenate([old.permutation(present[active]), old.permutation(present[~active])])
        assert list(choose("foragers_first", 7, STATE, np.random.default_rng(seed))) == list(expected)
        old = np.random.default_rng(seed)
        expected = np.concatenate([old.permutation(present[~active]), old.permutation(present[active])])
        assert list(choose("idle_first", 7, STATE, np.random.default_rng(seed))) == list(expected)


def test_random_takes_distinct_robots_that_are_present(rng):
    taken = choose("random", 7, STATE, rng)
    assert len(set(taken)) == 7 and 4 not in taken


def test_random_takes_the_robots_numpys_choice_among_those_present_draws_in_index_order():
    """The rule as it was written: np.sort(rng.choice(present, size=count, replace=False)), draw for draw."""
    for seed in range(200):
        for count in (1, 3, 7):
            old = np.random.default_rng(seed)
            expected = np.sort(old.choice(np.flatnonzero(STATE != X), size=count, replace=False))
            new = np.random.default_rng(seed)
            assert list(choose("random", count, STATE, new)) == list(expected)
            assert new.random() == old.random()  # the generator left where the old rule left it


def test_given_ids_are_taken_and_those_already_gone_are_skipped(rng):
    assert list(choose("ids", 3, STATE, rng, [0, 4, 7])) == [0, 7]


def test_never_more_than_the_robots_present(rng):
    assert len(choose("random", 99, STATE, rng)) == 7


@pytest.mark.parametrize("choice", ["foragers_first", "idle_first"])
def test_a_recruitment_in_a_run_follows_its_policy(paper, choice):
    event = {"time": 900.0, "count": 3, "choice": choice}
    result = run(paper, seed=4, overrides={"human.recruitments": [event]})
    ev = result.events
    taken = ev[ev["kind"] == "recruit"]
    assert len(taken) == 3 and taken["t"].nunique() == 1
    t = taken["t"].iloc[0]
    assert t == pytest.approx(result.scenario.time.dt * 900)  # the first step at or after 900 s
    want = {"foragers_first": {"Forage", "Return"}, "idle_first": {"Idle"}}[choice]
    row = result.timeseries[result.timeseries["t"] < t].iloc[-1]
    available = row["n_active"] if choice == "foragers_first" else row["n_idle"]
    expected = min(3, int(available))
    assert (taken["from_state"].isin(want)).sum() == expected


@pytest.mark.parametrize("policy", ["random", "foragers_first", "idle_first"])
def test_taking_nobody_draws_nothing(policy):
    rng, untouched = np.random.default_rng(3), np.random.default_rng(3)
    assert choose(policy, 0, STATE, rng).size == 0
    assert rng.random() == untouched.random()


def test_a_recruitment_of_nobody_is_the_same_run_whatever_its_policy(paper):
    tables = [run(paper, seed=11, overrides={"human.recruitments": [{"time": 600.0, "count": 0, "choice": c}]})
              for c in ("random", "foragers_first", "idle_first")]
    for other in tables[1:]:
        assert other.timeseries.equals(tables[0].timeseries) and other.events.equals(tables[0].events)


def test_recruited_robots_leave_with_their_deficits_and_never_deliver(paper):
    ids = [0, 1, 2, 3, 4, 5]
    event = {"time": 600.0, "count": 6, "choice": "ids", "ids": ids}
    result = run(paper, seed=8, overrides={"human.recruitments": [event]})
    ev, ts = result.events, result.timeseries
    t = ev.loc[ev["kind"] == "recruit", "t"].iloc[0]
    assert sorted(ev.loc[ev["kind"] == "recruit", "robot"]) == ids
    later = ev[(ev["t"] > t) & ev["robot"].isin(ids)]
    assert later.empty
    assert (ts.loc[ts["t"] >= t, "n_present"] == 6).all()
    carried = ev.loc[ev["kind"] == "recruit", "amount"].sum()
    before = ts[ts["t"] < t].iloc[-1]
    at = ts[ts["t"] == t].iloc[0]
    # the deficit carried away stops counting: the system energy jumps up by about it
    assert at["robot_deficit"] <= before["robot_deficit"] - carried + 0.2


def test_several_events_and_the_paper_default(paper):
    # the published simulation's step 900 of 1800 (1-based): t = 899 dt = 899.4997 s
    assert [(r.time, r.count, r.choice) for r in paper.human.recruitments] == [(899.4997, 6, "random")]
    two = [{"time": 300.0, "count": 2, "choice": "random"},
           {"time": 600.0, "count": 3, "choice": "idle_first"}]
    ts = run(paper, seed=1, overrides={"human.recruitments": two}).timeseries
    assert ts["n_present"].iloc[0] == 12 and ts["n_present"].iloc[-1] == 7
    assert sorted(ts["n_present"].unique()) == [7, 10, 12]


@pytest.mark.parametrize("choice", ["foragers_first", "idle_first"])
def test_a_two_task_recruitment_counts_surveyors_as_working(choice):
    event = {"time": 900.0, "count": 8, "choice": choice}
    result = run("paper_two_tasks", seed=2, overrides={"human.recruitments": [event]})
    taken = result.events[result.events["kind"] == "recruit"]
    row = result.timeseries[result.timeseries["t"] < taken["t"].iloc[0]].iloc[-1]
    foragers, surveyors = int(row["n_task_forage"]), int(row["n_survey"])
    assert surveyors > 0  # the case the rule is about
    order = {"foragers_first": ["Forage", "Return"], "idle_first": ["Idle"]}[choice]
    first = int(taken["from_state"].isin(order).sum())
    if choice == "foragers_first":
        assert first == min(8, foragers)
        assert int((taken["from_state"] == "Survey").sum()) == min(8 - first, surveyors)
    else:
        idle = 12 - foragers - surveyors
        assert first == min(8, idle) and int((taken["from_state"] == "Survey").sum()) <= 8 - first


def test_recruitments_of_one_instant_act_in_the_scenarios_order_as_under_the_agents_engine(paper):
    """The kernel's timeline schedules each recruitment as one event; the agents engine runs it as a process."""
    takes = [{"time": 300.0, "count": 2, "choice": "ids", "ids": [0, 1]},
             {"time": 300.0, "count": 2, "choice": "ids", "ids": [1, 2]}]
    settings = {"human.recruitments": takes, "time.horizon": 400.0, "time.steps": 401}
    fast = run(paper, seed=2, overrides=settings)
    taken = fast.events[fast.events["kind"] == "recruit"]
    assert taken["robot"].tolist() == [0, 1, 2] and taken["t"].nunique() == 1
    slow = run(paper, seed=2, overrides={**settings, "engine.kind": "agents"})
    assert fast.events.equals(slow.events) and fast.timeseries.equals(slow.timeseries)
