"""Mesa's habits work: keyword construction for mesa.batch_run, the robots as an AgentSet, a DataCollector."""

from __future__ import annotations

import mesa
import numpy as np
import pandas as pd
import pytest

import colony_abm
from colony_abm.core.model import ColonyModel
from colony_abm.core.robots import Robot
from colony_abm.errors import ColonyError

SHORT = {"time.horizon": 60.0, "time.steps": 61}


def test_mesa_batch_run_drives_the_model_from_keyword_arguments():
    rows = mesa.batch_run(ColonyModel, parameters={"scenario": "paper", "seed": [1, 2], "robots.count": [6, 12],
                                                   **SHORT}, iterations=2, max_steps=100, display_progress=False)
    assert len(rows) == 2 * 2 * 2  # seeds x colony sizes x iterations, one row per run at its end
    for row in rows:
        # Mesa's last row is the state after model.steps - 1 steps: the timeseries' row 59
        expected = colony_abm.run("paper", seed=row["seed"], overrides={"robots.count": row["robots.count"],
                                                                        **SHORT}).timeseries.iloc[59]
        assert row["Step"] == 59 and row["n_present"] == row["robots.count"]
        assert {k: row[k] for k in expected.index} == expected.to_dict()
    by_iteration = pd.DataFrame(rows).drop(columns=["RunId"]).groupby("iteration")
    first, second = (group.drop(columns="iteration").reset_index(drop=True) for _, group in by_iteration)
    pd.testing.assert_frame_equal(first, second)  # a run is its seed: the two iterations are the same runs


def test_the_robots_are_the_models_agentset_and_a_recruited_robot_leaves_it(short):
    model = ColonyModel(short, seed=3)
    assert isinstance(model.robots, mesa.agent.AgentSet) and len(model.robots) == len(model.agents) == 12
    assert sorted(r.index for r in model.robots) == list(range(12))
    assert all(isinstance(r, Robot) and r.model is model for r in model.agents)
    model.run()
    recruited = model.log.frame().query("kind == 'recruit'")["robot"]
    assert len(recruited) == 6
    assert sorted(r.index for r in model.robots) == sorted(set(range(12)) - set(recruited))
    assert model.robots.agg("state", lambda states: all(int(s) != 3 for s in states))


def test_a_robot_switches_only_through_the_model_which_records_it(short):
    model = ColonyModel(short, seed=3)
    robot = next(iter(model.robots))
    robot.switch(colony_abm.core.world.switching.State.FORAGE, "draft")
    assert robot.state.name == "FORAGE" and model.counts[1] == 1
    assert model.log.frame().iloc[-1][["robot", "kind", "to_state"]].tolist() == [robot.index, "draft", "Forage"]


def test_the_default_datacollector_is_the_runs_own_timeseries(short):
    model = ColonyModel(short, seed=5)
    for _ in range(10):
        model.step()
    frame = model.datacollector.get_model_vars_dataframe()
    assert len(frame) == 11 and list(frame["t"]) == [model.time_of(k) for k in range(11)]
    assert model.datacollector.model_vars["colony_energy"] == frame["colony_energy"].tolist()


def test_the_default_datacollector_needs_every_row(short):
    model = ColonyModel(short.replace({"recording.every": 10}), seed=5)
    model.run()
    with pytest.raises(ColonyError, match=r"^datacollector: its rows are steps, so it needs recording.every = 1"):
        model.datacollector.get_model_vars_dataframe()


def reporters() -> mesa.DataCollector:
    return mesa.DataCollector(model_reporters={"energy": lambda m: m.colony.level, "present": "n_present"},
                              agent_reporters={"state": lambda r: r.state.name, "deficit": "deficit"})


@pytest.mark.parametrize("drive", ["run", "step"])
def test_a_users_datacollector_is_collected_after_every_step_keyed_by_the_step(short, drive):
    plain = colony_abm.run(short, seed=6)
    collector = reporters()
    model = ColonyModel(short, seed=6, datacollector=collector)
    if drive == "run":
        model.run()
    else:
        while model.running:
            model.step()
    result = colony_abm.runs.simulation.collect(model)
    pd.testing.assert_frame_equal(result.timeseries, plain.timeseries)  # collecting changes nothing
    pd.testing.assert_frame_equal(result.events, plain.events)
    steps = plain.timeseries
    model_vars = collector.get_model_vars_dataframe()
    assert model_vars["energy"].tolist() == steps["colony_energy"].tolist()
    assert model_vars["present"].tolist() == steps["n_present"].tolist()
    agents = collector.get_agent_vars_dataframe()
    per_step = agents.groupby(level="Step")
    assert list(per_step.size()) == steps["n_present"].tolist()  # a recruited robot has no rows
    forage = per_step["state"].agg(lambda s: int((s == "FORAGE").sum()))
    assert forage.tolist() == steps["n_forage"].tolist()
    deficit = per_step["deficit"].sum().to_numpy()
    np.testing.assert_allclose(deficit, steps["robot_deficit"].to_numpy(), rtol=1e-12, atol=1e-12)
    assert model.steps == (0 if drive == "run" else len(steps) - 1)  # Mesa's count of step() calls, untouched
