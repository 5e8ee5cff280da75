"""SimPy owns time: the step grid, the order of same-instant events, the failure event."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm import run
from colony_abm.core.clock.processes import DELIVERY, RECRUIT, SAMPLE, TICK, TRICKLE, Alarm, At, Clock


def test_at_lands_exactly_on_the_requested_instant():
    env = Clock()
    dt = 1800 / 1799
    seen = []

    def proc():
        for k in range(1, 1800):
            yield At(env, k * dt, TICK)
            seen.append(env.now == k * dt)

    env.process(proc())
    env.run()
    assert all(seen)


def test_an_alarm_set_again_rings_at_each_instant_in_priority_order():
    env = Clock()
    dt = 1800 / 1799
    log = []

    def proc(name, priority):
        alarm = Alarm(env)
        for k in range(1, 1800):
            yield alarm.at(k * dt, priority)
            log.append((env.now == k * dt, k, name))

    env.process(proc("trickle", TRICKLE))
    env.process(proc("tick", TICK))
    env.run()
    assert all(exact for exact, _, _ in log)
    assert [(k, name) for _, k, name in log] == [(k, name) for k in range(1, 1800) for name in ("tick", "trickle")]


def test_an_alarm_cannot_be_set_twice_before_it_rings():
    env = Clock()
    alarm = Alarm(env).at(1.0, TICK)
    with pytest.raises(RuntimeError, match="already set"):
        alarm.at(2.0, TICK)
    env.run()
    assert env.now == 1.0
    alarm.at(2.0, TICK)  # once it has rung, it may be set again
    env.run()
    assert env.now == 2.0


def test_same_instant_events_run_in_priority_order_not_creation_order():
    env = Clock()
    log = []

    def proc(name, priority):
        yield At(env, 5.0, priority)
        log.append(name)

    for name, priority in [("sample", SAMPLE), ("trickle", TRICKLE), ("delivery", DELIVERY),
                           ("tick", TICK), ("recruit", RECRUIT)]:
        env.process(proc(name, priority))
    env.run()
    assert log == ["recruit", "tick", "delivery", "trickle", "sample"]


def test_the_time_grid_is_linspace_and_the_clock_is_simpy(paper):
    ts = run(paper, seed=0).timeseries
    np.testing.assert_array_equal(ts["t"], np.arange(1800) * (1800 / 1799))
    assert ts["t"].iloc[-1] == pytest.approx(1800.0)


def test_the_run_ends_at_the_exact_step_the_colony_fails(paper):
    # No robot ever forages (the cost makes pi <= 0), so J(t_k) = 1.05 - 0.1 k: fails at k = 11.
    doomed = paper.replace({"energy.initial": 1.05, "time.horizon": 100.0, "time.steps": 101,
                            "mechanism.params.cost": 50.0, "human.recruitments": []})
    result = run(doomed, seed=0)
    assert not result.survived
    assert result.summary["failure_time"] == pytest.approx(11.0)
    assert result.timeseries["t"].iloc[-1] == pytest.approx(11.0)
    assert result.timeseries["system_energy"].iloc[-1] <= 0.0
    assert result.timeseries["system_energy"].iloc[-2] > 0.0
    last = result.events.iloc[-1]
    assert last["kind"] == "failure" and last["t"] == pytest.approx(11.0)


def test_the_phases_come_after_simpys_own_priorities_in_their_documented_order():
    from simpy.events import NORMAL, URGENT

    from colony_abm.core.clock.processes import Phase

    assert min(Phase) > max(URGENT, NORMAL)
    assert [p.name for p in sorted(Phase)] == ["FAILURE", "RECRUIT", "TICK", "DELIVERY", "RESTORE", "TRICKLE",
                                               "SAMPLE", "COLLECT", "STEP_END"]


def test_an_event_fires_once():
    env = Clock()
    event = env.event()
    env.fire(event, RECRUIT)
    with pytest.raises(RuntimeError, match="already been triggered"):
        env.fire(event, RECRUIT)


def test_only_the_clock_touches_simpys_private_attributes():
    import ast
    from pathlib import Path

    import colony_abm

    private = {"_queue", "_eid", "_now", "_ok", "_value", "_active_proc"}
    offenders = []
    for path in sorted(Path(colony_abm.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in private:
                owner = node.value.id if isinstance(node.value, ast.Name) else "?"
                offenders.append((path.name, node.lineno, owner, node.attr))
    # the Clock's two methods, and Alarm's own attributes (Event.__init__ inlined, as simpy.Timeout does)
    allowed = {("processes.py", "self", "_queue"), ("processes.py", "self", "_eid"),
               ("processes.py", "event", "_ok"), ("processes.py", "event", "_value"),
               ("processes.py", "self", "_ok"), ("processes.py", "self", "_value")}
    assert [o for o in offenders if (o[0], o[2], o[3]) not in allowed] == []
