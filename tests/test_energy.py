"""The energy rule: trickle loss, deliveries with deficits, the cap, the signal."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm import run
from colony_abm.core.model import ColonyModel
from colony_abm.core.world.energy import Colony


def test_trickle_takes_rate_times_dt():
    colony = Colony(capacity=100.0, level=50.0, trickle_rate=0.1)
    assert colony.trickle(2.0) == pytest.approx(0.2)
    assert colony.level == pytest.approx(49.8)


def test_delivery_adds_energy_minus_deficit_up_to_the_cap():
    colony = Colony(capacity=100.0, level=97.0, trickle_rate=0.1)
    assert colony.deliver(5.0 - 0.5) == pytest.approx(3.0)
    assert colony.level == 100.0


def test_signal_counts_the_deficits_of_robots_present():
    colony = Colony(capacity=100.0, level=60.0, trickle_rate=0.1)
    assert colony.system_energy(10.0) == 50.0
    assert colony.theta(10.0) == pytest.approx(0.5)


def replay_colony_energy(result) -> np.ndarray:
    """J at every step, rebuilt from J(0), the trickle loss and the delivery events alone."""
    s = result.scenario
    ts, ev = result.timeseries, result.events
    deliveries = ev[ev["kind"] == "delivery"].groupby("t")["amount"].apply(list).to_dict()
    level = s.energy.initial
    out = [level]
    for t in ts["t"].to_numpy()[1:]:
        for brought in deliveries.get(t, []):
            level = min(s.energy.capacity, level + brought)
        level -= s.energy.trickle_loss * s.time.dt
        out.append(level)
    return np.array(out)


@pytest.mark.parametrize(("initial", "trickle"), [(50.0, 0.1), (99.5, 0.01)])  # 2nd: the cap binds
def test_colony_energy_follows_trickle_and_deliveries_exactly_over_a_whole_run(paper, initial, trickle):
    result = run(paper, seed=11, overrides={"energy.initial": initial, "energy.trickle_loss": trickle})
    assert result.summary["deliveries"] >= 10
    np.testing.assert_allclose(result.timeseries["colony_energy"], replay_colony_energy(result),
                               rtol=0, atol=1e-9)
    if initial == 99.5:  # a capped delivery, then that step's trickle loss
        top = 100.0 - trickle * result.scenario.time.dt
        assert result.timeseries["colony_energy"].max() == pytest.approx(top, abs=1e-12)


def test_system_energy_is_colony_energy_minus_deficits(paper):
    ts = run(paper, seed=3).timeseries
    np.testing.assert_allclose(ts["system_energy"], ts["colony_energy"] - ts["robot_deficit"],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(ts["theta"], 1 - ts["system_energy"] / 100.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("delivery", ["next_step", "on_entry"])
def test_every_metre_moved_is_charged_and_a_delivery_brings_energy_minus_deficit(short, watch, delivery):
    # next_step (the published simulation): the robot delivers before the step's move, which its next trip pays
    model = ColonyModel(short.replace({"timing.delivery": delivery}), seed=5)
    positions, deficits = [], []

    def record(m, k):
        positions.append(m.swarm.z.copy())
        deficits.append(m.swarm.deficit.copy())

    watch(model, record)
    model.run()
    z, d = np.array(positions), np.array(deficits)
    cost = short.robots.cost_per_metre
    charged = cost * np.abs(np.diff(z, axis=0))  # metres moved per step, pushed or not
    events = model.log.frame()
    delivered = events[events["kind"] == "delivery"]
    step_of = {t: k for k, t in enumerate(model.recorder.frame()["t"])}
    reset = np.zeros_like(charged, dtype=bool)
    for t, robot, brought in delivered[["t", "robot", "amount"]].itertuples(index=False):
        k = step_of[t]
        reset[k - 1, robot] = True
        if delivery == "on_entry":
            carried = d[k - 1, robot] + charged[k - 1, robot]
        else:
            carried = d[k - 1, robot]
            assert d[k, robot] == pytest.approx(charged[k - 1, robot], abs=1e-15)
        assert brought == pytest.approx(short.sources.energy - carried, abs=1e-12)
    removed = events[events["kind"] == "recruit"]
    for t, robot in removed[["t", "robot"]].itertuples(index=False):
        reset[step_of[t] - 1:, robot] = True  # gone: its deficit no longer counts
    grew = np.diff(d, axis=0)
    np.testing.assert_allclose(grew[~reset], charged[~reset], rtol=0, atol=1e-12)
    assert len(delivered) > 5
    assert np.all(d[-1][model.swarm.state == 3] == 0.0)


def test_idle_robots_pushed_aside_pay_for_the_motion(paper, watch):
    # An idle robot holds a deficit only if it was moved while idle: it starts at 0,
    # and a delivery (the only way into Idle) resets it. The overlap projection pushes idle
    # robots aside; the CBF filter never moves a standing robot in paper (every pair stays > d0).
    model = ColonyModel(paper.replace({"safety.filter": "overlap", "timing.delivery": "on_entry"}), seed=0)
    idle_moves = []

    def record(m, k):
        idle = m.swarm.state == 0
        idle_moves.append(float(m.swarm.deficit[idle].sum()))

    watch(model, record)
    model.run()
    assert max(idle_moves) > 0.0, "some idle robot was pushed and paid for it"
