"""The agents engine (``engine.kind = "agents"``): every step taken by the Mesa agents' own ``Robot.step``.

SimPy owns time as under the compiled engine: one process wakes at every step's
TICK, TRICKLE and SAMPLE (:mod:`colony_abm.core.clock.processes`), and the recruitments,
deliveries, a source's return and the failure are the same events of the same
processes. A step's tick, in the order the compiled kernel takes it:

1. the step's draws from the run's generator: one decision draw, then one walk
   draw, per robot (all robots, present or not: ``Generator.random``'s order);
2. the broadcast at the step's start: n (robots in Forage or Return) and theta;
   the mechanism's chance when one serves every robot (a uniform mechanism,
   exact and equal observations); each idle robot's observation noise, drawn
   for the idle robots at once (theta's, then n's); a centralised authority's
   choice at its epochs;
3. ``model.robots.do("step", broadcast)``: each robot present decides if idle,
   plans and moves through the safety filter (:meth:`Robot.step`), in index
   order (a Mesa AgentSet keeps its agents in the order they were added, the
   index order);
4. the overlap projection, when ``safety.filter = "overlap"``; then each robot
   settles (pays for the metres it moved, notes its arrival home);
5. the model acts on the step's events (``ColonyModel.after_move``): the drafts made
   after the move, the pick-ups, the arrivals (deliveries fire at DELIVERY), the
   failure rule.

Then the trickle loss and the row, as the compiled engine's Python phases do.
The tables are those of the compiled engine, bit for bit (tests/test_agents_engine.py);
the engine runs one task on the broadcast signals (``config.schema`` refuses the rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from colony_abm.core.agents import safety as agents_safety
from colony_abm.core.clock.processes import SAMPLE, TICK, TRICKLE, Alarm, recruit
from colony_abm.core.motion.foraging import NOTHING
from colony_abm.core.world.switching import State
from colony_abm.mechanisms import checked_probability

if TYPE_CHECKING:
    from collections.abc import Generator

    from simpy.events import Event

    from colony_abm.core.model import ColonyModel


@dataclass
class Broadcast:
    """What every robot hears at a step's start, and what the robots tell the colony back during the step."""

    n: int  # robots in Forage or Return
    theta: float
    n_present: int
    chance: float  # the mechanism's chance for every robot observing the above exactly (uniform mechanisms)
    start: list[complex]  # every robot's position at the step's start
    roles: list[int]  # every robot's part in the safety step
    noise: dict[int, tuple[float, float]] = field(default_factory=dict)  # idle robot -> (theta's, n's) noise
    assigned: dict[int, complex | None] | None = None  # a centralised authority's robots and targets
    chances: list[float] = field(default_factory=list)  # the deciding robots' chances, in index order
    drafts: list[tuple[int, complex | None]] = field(default_factory=list)  # to switch after the move
    infeasible: int = 0  # robots whose barrier problem was infeasible

    def draft(self, model: ColonyModel, i: int, target: complex | None) -> None:
        """Robot i starts foraging (toward ``target``): now, or after the move (``timing.draft_moves``)."""
        if model.draft_later:
            self.drafts.append((i, target))
        else:
            model.draft([(i, target)])


def start(model: ColonyModel) -> None:
    """Register every process of a run with the model's environment: the steps, and each recruitment."""
    model.env.process(steps(model))
    for recruitment in model.recruitments:
        model.env.process(recruit(model, recruitment))


def steps(model: ColonyModel) -> Generator[Event, None, None]:
    """Every step of the run: the row at t = 0, then tick, trickle and row to the horizon (or the failure)."""
    alarm, dt = Alarm(model.env), model.dt
    yield alarm.at(0.0, SAMPLE)
    model.sample(0)
    for k in range(1, model.n_steps):
        yield alarm.at(k * dt, TICK)
        tick(model)
        yield alarm.at(k * dt, TRICKLE)  # the deliveries of this tick come first
        model.trickle()
        yield alarm.at(k * dt, SAMPLE)
        model.sample(k)


def tick(model: ColonyModel) -> None:
    """One step's decisions and motion, robot by robot, then its events (see the module docstring)."""
    sw = model.swarm
    model.rng.random(out=sw.uniforms)
    broadcast = _broadcast(model)
    sw.points[3] = sw.z  # where every robot stood at the step's start
    sw.event[:] = NOTHING  # no pick-up or arrival yet (a robot gone keeps none)
    model.robots.do("step", broadcast)
    if model.scenario.safety.filter == "overlap":
        _separate(model)
    model.robots.do("settle", broadcast)
    total = 0.0
    for d in sw.deficit.tolist():  # the sum in index order (Python's sum() compensates: another number)
        total += d
    model.deficit_total = total
    if broadcast.infeasible:
        model.unresolved_steps += 1
    if not (model.uniform or model.centralised):  # the colony's p: the mean of the deciding robots' chances
        model.last_p = float(np.mean(broadcast.chances)) if broadcast.chances else math.nan
    model.after_move(broadcast.drafts)


def _broadcast(model: ColonyModel) -> Broadcast:
    """The step's broadcast: the signals, one chance for all (uniform), the noise drawn, the authority's choice."""
    sw = model.swarm
    n, theta = model.n_active, model.theta()
    if model.scenario.timing.redecision == "step_start":
        model.signal = (n, theta)  # what a robot delivering in this step re-decides with
    chance = math.nan
    if model.uniform:  # asked once, as every robot would ask it; the colony's p even when nobody is idle
        chance = checked_probability(model.mechanism, n, theta, model.n_present)
        model.last_p = chance
    broadcast = Broadcast(n, theta, model.n_present, chance, sw.z.tolist(), sw.role.tolist())
    if model.centralised:
        broadcast.assigned = dict(model.decide())  # the authority's epoch (it records the colony's p)
    elif model.noisy:
        idle = [i for i, state in enumerate(sw.state.tolist()) if state == State.IDLE]
        if idle:
            eps = model.rng.standard_normal((2, len(idle)))  # theta's for every idle robot, then n's
            broadcast.noise = {i: (float(eps[0, k]), float(eps[1, k])) for k, i in enumerate(idle)}
    return broadcast


def _separate(model: ColonyModel) -> None:
    """The overlap projection once every robot has moved freely (``safety.filter = "overlap"``)."""
    sw, s = model.swarm, model.scenario
    z = sw.z.tolist()
    sweeps = agents_safety.project(z, sw.role.tolist(), s.robots.radius, model.edge, s.safety.tolerance,
                                   s.safety.max_iterations)
    sw.z[:] = z  # (only movable robots were moved)
    if sweeps > s.safety.max_iterations:
        model.unresolved_steps += 1
