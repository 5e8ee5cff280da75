"""The agents engine: every robot's plain-Python Robot.step gives the compiled kernel's run, table for table.

``engine.kind = "agents"`` takes every step through the Mesa agents (core/agents/engine.py,
Robot.step in core/robots.py); the default ``compiled`` takes the quiet steps in the Numba
kernel. Both draw from the run's one generator in the same order and compute with the same
floating-point operations, so the timeseries and the event log are equal, bit for bit.
"""

from __future__ import annotations

import pandas as pd
import pytest
from contract import refused

from colony_abm.config import load
from colony_abm.core.clock import advance
from colony_abm.core.model import ColonyModel
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import registry

SHORT = {"time.horizon": 250.0, "time.steps": 250, "recording.snapshots": [120.0]}
HUMAN = {"human.recruitments": [{"time": 150.0, "count": 4, "choice": "random"}]}


def tables(kind: str, seed: int, settings: dict) -> tuple[pd.DataFrame, pd.DataFrame, ColonyModel]:
    """The timeseries and events of one run under engine ``kind``, and its model."""
    model = ColonyModel(load("paper", {**SHORT, **HUMAN, **settings, "engine.kind": kind}), seed=seed)
    model.run()
    return model.recorder.frame(), model.log.frame(), model


def assert_identical(seed: int, settings: dict) -> ColonyModel:
    """Both engines give equal tables (values and dtypes); returns the agents engine's model."""
    ts_c, ev_c, compiled = tables("compiled", seed, settings)
    ts_a, ev_a, agents = tables("agents", seed, settings)
    pd.testing.assert_frame_equal(ts_a, ts_c, check_exact=True)
    pd.testing.assert_frame_equal(ev_a, ev_c, check_exact=True)
    assert agents.failure_time == compiled.failure_time
    assert [s.xy.tolist() for s in agents.snapshots] == [s.xy.tolist() for s in compiled.snapshots]
    # every robot's last position and memory, deficit and odometer, state and role, memory flag
    for block, rows in (("points", 2), ("reals", 2), ("codes", 2), ("flags", 1)):
        a, c = getattr(agents.swarm, block), getattr(compiled.swarm, block)
        assert a[:rows].tolist() == c[:rows].tolist(), block
    assert len(ev_a) > 10, "the case must exercise the switching system"
    return agents


SINGLE_TASK = registry.names()  # the multi-task mechanisms have a registry of their own (task_names)


@pytest.mark.parametrize("mechanism", SINGLE_TASK)
def test_every_single_task_mechanism_gives_the_compiled_tables(mechanism):
    assert_identical(3, {"mechanism.name": mechanism})


CASES = {
    "noisy observation": {"observation.theta_noise": 0.05, "observation.n_noise": 0.5},
    "noisy thresholds": {"mechanism.name": "response_threshold", "observation.theta_noise": 0.05},
    "heterogeneous costs and speeds": {"robots.cost_spread": 0.2, "robots.speed_spread": 0.3},
    "given costs and speeds": {"robots.costs": [0.8, 1.1, 0.9, 1.2, 1.0, 0.95, 1.05, 0.85, 1.15, 1.0, 0.9, 1.1],
                               "robots.speeds": [1.0, 0.8, 1.2, 0.9, 1.1, 1.0, 0.7, 1.3, 1.0, 0.9, 1.0, 1.1]},
    "overlap projection": {"safety.filter": "overlap"},
    "overlap projection, removed robots as obstacles": {"safety.filter": "overlap",
                                                       "slips.removed_as_obstacles": True},
    "simultaneous barrier": {"safety.order": "simultaneous"},
    "barrier through the grid": {"safety.index": "grid"},
    "barrier aiming at 2 u_d, removed robots as obstacles": {"safety.aim": 2.0, "slips.removed_as_obstacles": True},
    "the paper's text's timing": {"timing.draft_moves": "same_step", "timing.delivery": "on_entry",
                                  "timing.redecision": "after_delivery"},
    "the diagram's delivery to Idle": {"robots.after_delivery": "idle"},
    "published slips": {"slips.polar_heading": True, "slips.double_count": True, "slips.log_of_negative": True},
    "sources in new places after a delay": {"sources.replacement": "new_place", "sources.replacement_delay": 20.0},
    "foragers first, twice": {"human.recruitments": [{"time": 100.0, "count": 3, "choice": "foragers_first"},
                                                      {"time": 180.0, "count": 2, "choice": "idle_first"}]},
    "five robots, given ids": {"robots.count": 5,
                               "human.recruitments": [{"time": 150.0, "count": 2, "choice": "ids", "ids": [0, 3]}]},
    "sparse rows": {"recording.every": 7},
}


@pytest.mark.parametrize("settings", CASES.values(), ids=CASES.keys())
def test_the_agents_engine_gives_the_compiled_tables(settings):
    assert_identical(5, settings)


def test_a_failing_colony_fails_at_the_same_step_and_phase():
    agents = assert_identical(1, {"energy.initial": 4.0, "human.recruitments": []})
    assert agents.failure_time is not None


def test_the_agents_engine_never_calls_the_kernel(monkeypatch):
    def refuse(*args):
        raise AssertionError("the compiled kernel ran under engine.kind = agents")

    monkeypatch.setattr(advance, "run", refuse)
    _, events, model = tables("agents", 0, {})
    assert (events["kind"] == "pickup").any()
    assert model.scenario.engine.kind == "agents"


def test_the_robots_step_in_the_published_index_order():
    model = ColonyModel(load("paper", {**SHORT, **HUMAN, "engine.kind": "agents"}), seed=2)
    model.run()
    order = [robot.index for robot in model.robots]
    assert order == sorted(order) and len(order) == 8  # 12 less the 4 the human took


@pytest.mark.parametrize(("settings", "named"), [
    ({"engine.kind": "numba"}, "engine.kind: must be one of compiled, agents"),
    ({"engine.kind": "agents", "information.model": "delayed"}, "information.model = 'delayed'"),
    ({"engine.kind": "agents", "tasks.names": ["forage", "survey"], "mechanism.name": "tasks_negative_feedback"},
     "tasks.names"),
])
def test_what_the_agents_engine_does_not_run_is_refused_in_one_line(settings, named):
    with pytest.raises(ScenarioError, match=named.replace("(", r"\(").replace("[", r"\[")) as caught:
        load("paper", settings)
    assert "\n" not in str(caught.value)


def test_a_bad_engine_kind_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = refused(["run", "paper", "--set", "engine.kind=fast", "--out", str(tmp_path / "never")], capsys, tmp_path)
    assert "engine.kind" in line and "fast" in line


def test_stepping_the_agents_model_as_a_viewer_does_gives_the_same_run():
    ts_c, ev_c, _ = tables("compiled", 4, {})
    model = ColonyModel(load("paper", {**SHORT, **HUMAN, "engine.kind": "agents"}), seed=4)
    while model.running:
        model.step()
    pd.testing.assert_frame_equal(model.recorder.frame(), ts_c, check_exact=True)
    pd.testing.assert_frame_equal(model.log.frame(), ev_c, check_exact=True)
