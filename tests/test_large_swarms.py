"""Large swarms keep the model's invariants: no overlap above the tolerance, nobody outside, exact books."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm import load
from colony_abm.core.model import ColonyModel
from colony_abm.core.motion.foraging import plan
from colony_abm.core.motion.separation import MOVABLE, max_overlap_indexed
from colony_abm.core.recording import Recorder
from colony_abm.core.world.switching import State
from colony_abm.runs.simulation import collect


def books(model, result):
    """Energy spent moving = deficits delivered + carried away + still held (relative error)."""
    s, ev = model.scenario, result.events
    delivered = (s.sources.energy - ev.loc[ev["kind"] == "delivery", "amount"]).sum()
    carried = ev.loc[ev["kind"] == "recruit", "amount"].sum()
    present = model.swarm.state != State.REMOVED
    held = model.swarm.deficit[present].sum()
    spent = s.robots.cost_per_metre * model.swarm.distance.sum()
    return abs(spent - (delivered + carried + held)) / spent, abs(model.deficit_total - held)


@pytest.mark.parametrize(("n", "kappa", "safety"), [(100, 0.25, "cbf"), (1000, 0.25, "cbf"), (1000, 1.0, "cbf"),
                                                     (1000, 1.0, "overlap")])
def test_invariants_hold_at_scale(n, kappa, safety, watch):
    s = load(f"paper@{n}", {"time.horizon": 120.0, "time.steps": 121, "mechanism.params.kappa": kappa,
                            "human.recruitments": [{"time": 60.0, "count": n // 2, "choice": "random"}],
                            "safety.filter": safety})
    model = ColonyModel(s, seed=3)
    worst, farthest, levels = [], [], []

    def measure(m, k):
        worst.append(max_overlap_indexed(m.swarm.z, m.role, s.robots.radius))
        farthest.append(np.abs(m.swarm.z[m.role == MOVABLE]).max())
        levels.append(m.colony.level)

    watch(model, measure)
    model.run()
    result = collect(model)
    assert model.unresolved_steps == 0
    assert max(worst) <= s.safety.tolerance
    assert max(farthest) <= s.arena.radius - s.robots.radius + 1e-9
    motion, total = books(model, result)
    assert motion < 1e-12 and total < 1e-9
    deliveries = result.events[result.events["kind"] == "delivery"].groupby("t")["amount"].apply(list)
    level = s.energy.initial
    for k, t in enumerate(result.timeseries["t"].to_numpy()[1:], start=1):
        for brought in deliveries.get(t, []):
            level = min(s.energy.capacity, level + brought)
        level -= s.energy.trickle_loss * s.time.dt
        assert levels[k] == pytest.approx(level, abs=1e-9)
    if kappa == 1.0:  # all 1,000 leave the packed nest at once: the filter slows the rush to a crawl
        assert result.summary["deliveries"] > (50 if safety == "overlap" else 0)


@pytest.mark.slow
def test_invariants_hold_for_ten_thousand_robots(watch):
    s = load("paper@10000", {"time.horizon": 200.0, "time.steps": 201, "recording.every": 10})
    model = ColonyModel(s, seed=0)
    worst = []
    watch(model, lambda m, k: worst.append(max_overlap_indexed(m.swarm.z, m.role, s.robots.radius)))
    model.run()
    result = collect(model)
    assert max(worst) <= s.safety.tolerance and model.unresolved_steps == 0
    assert np.abs(model.swarm.z).max() <= s.arena.radius - s.robots.radius + 1e-9
    assert books(model, result)[0] < 1e-12


def test_decimated_recording_keeps_every_kth_row_and_the_last():
    s = load("paper", {"recording.every": 8})
    model = ColonyModel(s, seed=0)
    model.run()
    t = collect(model).timeseries["t"].to_numpy()
    k = np.round(t / s.time.dt).astype(int)
    assert k.tolist() == sorted({*range(0, s.time.steps, 8), s.time.steps - 1})
    assert model.recorder.data.shape[0] <= s.time.steps // 8 + 3


def test_the_recorder_s_memory_is_the_rows_it_keeps():
    assert Recorder(1800, 10).data.nbytes == Recorder(1800, 10).data.shape[1] * 8 * 182


def test_each_robot_moves_at_its_own_speed():
    n = 4
    z = np.full(n, 20.0 + 0j)
    speed = np.array([1.0, 0.5, 2.0, 0.1])
    state = np.full(n, int(State.RETURN), dtype=np.int8)
    want = np.zeros(n, dtype=complex)
    sources = np.array([100.0 + 0j])
    plan(z, state, np.zeros(n, complex), np.zeros(n, bool), sources, np.zeros(n), 5.0, speed, 1.5, 0.25,
         5.0, 29.75, False, True, want, np.zeros(n, np.int8), np.zeros(n, np.int64))
    np.testing.assert_allclose(np.abs(want), speed * 1.5)


def test_pick_up_reach_is_r_plus_the_robot_s_own_step():
    z = np.array([0.0 + 0j, 0.0 + 0j])
    speed = np.array([1.0, 3.0])
    state = np.full(2, int(State.FORAGE), dtype=np.int8)
    event = np.zeros(2, np.int8)
    sources = np.array([2.0 + 0j])  # 2 m away: beyond 0.25 + 1, within 0.25 + 3
    plan(z, state, np.zeros(2, complex), np.zeros(2, bool), sources, np.zeros(2), 5.0, speed, 1.0, 0.25,
         1.0, 29.75, False, True, np.zeros(2, complex), event, np.zeros(2, np.int64))
    assert event.tolist() == [0, 1]


def test_speeds_given_or_drawn_reach_the_swarm():
    given = [0.5 + 0.1 * i for i in range(12)]
    assert ColonyModel(load("paper", {"robots.speeds": given}), seed=0).swarm.max_speed.tolist() == given
    drawn = ColonyModel(load("paper", {"robots.speed_spread": 0.3}), seed=0).swarm.max_speed
    assert np.all(np.abs(drawn - 1.0) <= 0.3) and np.unique(drawn).size == 12
    assert np.all(ColonyModel(load("paper"), seed=0).swarm.max_speed == 1.0)


def test_no_robot_outruns_its_own_speed():
    speeds = [0.25 if i % 2 else 1.0 for i in range(12)]
    s = load("paper", {"time.horizon": 600.0, "time.steps": 601, "robots.speeds": speeds})
    model = ColonyModel(s, seed=1)
    model.run()
    travelled = model.swarm.distance
    pushes = s.robots.radius  # separation pushes add a little on top of a robot's own motion
    assert np.all(travelled <= np.asarray(speeds) * s.time.horizon + pushes)
    assert travelled[0::2].max() > 0.25 * s.time.horizon  # a fast robot goes farther than a slow one can


def test_a_large_colony_s_summary_does_not_measure_the_capacity_limit(monkeypatch):
    from colony_abm import run
    from colony_abm.runs import simulation
    from colony_abm.theory import capacity

    monkeypatch.setattr(capacity, "measure", lambda s: pytest.fail("measured the capacity of a large colony"))
    n = simulation.THEORY_ROBOTS + 1
    result = run(f"paper@{n}", seed=0, overrides={"time.horizon": 30.0, "time.steps": 31})
    assert result.summary["failure_kind"] == "survived"
    assert "capacity_limit" not in result.summary and "cascade_possible" not in result.summary
