"""Mesa's habits work: keyword construction for mesa.batch_run, the robots as an AgentSet, a DataCollector."""

from __future__ import annotations

import mesa
import numpy as np
import pandas as pd
import pytest

import colony_abm
from colony_abm.core.model import ColonyModel, start_mesa
from colony_abm.core.robots import Robot, enrol, leave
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


def _mesa_parts(model: mesa.Model) -> dict:
    """Everything Mesa's Model.__init__ sets, comparable across two models."""
    out = {name: value for name, value in vars(model).items()
           if name not in ("random", "rng", "_all_agents", "_agents", "_agents_by_type", "_user_step", "step")}
    out.update(random=model.random.getstate(), rng=model.rng.bit_generator.state, step=model.step.__func__,
               user_step=model._user_step.__func__, agents=list(model._agents), all=list(model._all_agents),
               by_type={kind: list(agents) for kind, agents in model._agents_by_type.items()})
    return out


def test_start_mesa_sets_what_mesas_model_init_sets_and_draws_the_same():
    ours, theirs = mesa.Model.__new__(mesa.Model), mesa.Model.__new__(mesa.Model)
    start_mesa(ours, np.random.default_rng(np.random.SeedSequence(11)))
    mesa.Model.__init__(theirs, rng=np.random.default_rng(np.random.SeedSequence(11)))
    assert set(vars(ours)) == set(vars(theirs))
    assert _mesa_parts(ours) == _mesa_parts(theirs)
    assert ours.rng.random() == theirs.rng.random()  # the one draw for Python's random made by both


def test_enrolled_robots_are_the_agents_that_robot_init_registers_in_the_same_order():
    ours, theirs = (mesa.Model(rng=np.random.default_rng(5)) for _ in range(2))
    for model in ours, theirs:
        mesa.Agent(model)  # an agent of another type first (its own counter): the AgentSets continue after it
    made = enrol(ours, 5) + enrol(ours, 3)
    given = [Robot(theirs, i) for i in range(5)] + [Robot(theirs, i) for i in range(3)]
    assert [(r.index, r.unique_id, r.model) for r in made] == [(r.index, r.unique_id, ours) for r in given]
    assert [r.unique_id for r in ours.agents] == [r.unique_id for r in theirs.agents] == [1, *range(1, 9)]
    assert list(ours.agents_by_type) == list(theirs.agents_by_type) == [mesa.Agent, Robot]
    assert list(ours.agents_by_type[Robot]) == made and len(ours._agents) == 9
    assert enrol(mesa.Model(rng=np.random.default_rng(5)), 0) == []
    made[2].remove()
    assert made[2] not in ours.agents and made[2] not in ours.agents_by_type[Robot] and len(ours.agents) == 8


def test_robots_that_leave_are_gone_from_every_set_as_after_their_remove():
    ours, theirs = (mesa.Model(rng=np.random.default_rng(5)) for _ in range(2))
    mine, given = enrol(ours, 6), [Robot(theirs, i) for i in range(6)]
    leave(ours, [mine[1], mine[4], mine[4]])  # one twice: the second is skipped, as a second remove() is
    for i in (1, 4, 4):
        given[i].remove()
    assert [r.unique_id for r in ours.agents] == [r.unique_id for r in theirs.agents] == [1, 3, 4, 6]
    assert [r.index for r in ours.agents_by_type[Robot]] == [0, 2, 3, 5] and list(ours._agents) == list(ours.agents)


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
