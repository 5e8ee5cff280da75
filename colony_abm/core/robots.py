"""The robots: one set of arrays for the swarm, and Mesa agents that are views into it.

State that every robot has (position, state, memory, energy deficit, maximum
speed) lives in NumPy arrays owned by :class:`Swarm`, so the kinematic step is
vectorised.
A :class:`Robot` is a ``mesa.Agent`` whose attributes read and write its own
row of those arrays. Positions are complex numbers ``x + iy``: one array op
gives every distance; :attr:`Swarm.xy` is the same memory as an (N, 2) view.

A robot changes state only through :meth:`ColonyModel.switch` (the agent's
:meth:`Robot.switch` is its door to it), which checks the switching graph and
records the transition.

:meth:`Robot.step` is the model to read: one robot's switching system for one
step in plain Python. Under ``engine.kind = "agents"``
(:mod:`colony_abm.core.agents.engine`) the robots take every step through it;
the compiled kernel (:mod:`colony_abm.core.clock.advance`) is its fast form, the same
run bit for bit (tests/test_agents_engine.py).
"""

from __future__ import annotations

import itertools
import math
import weakref
from typing import TYPE_CHECKING

import mesa
import numpy as np

from colony_abm.core.agents import safety as agents_safety
from colony_abm.core.motion.foraging import ARRIVE, NOTHING, PICKUP, clamp_radius
from colony_abm.core.motion.separation import MOVABLE
from colony_abm.core.world.switching import State
from colony_abm.mechanisms import Decision, checked_probabilities

if TYPE_CHECKING:
    from colony_abm.core.agents.engine import Broadcast
    from colony_abm.core.model import ColonyModel


class Swarm:
    """The arrays of N robots' shared state, as rows of four blocks.

    The compiled kinematic step takes the blocks, not the rows: for the
    paper's 12 robots a call costs more in argument checking than in work,
    and each argument costs the same whatever its size. Every named array
    (``z``, ``state``, ``deficit``...) is a row of a block: read and write
    the rows in place, never rebind them.
    """

    def __init__(self, n: int) -> None:
        # z, memory, then the step's work rows (wanted displacement, position before the step)
        self.points = np.zeros((4, n), dtype=np.complex128)
        # deficit, odometer (metres moved in total), maximum speed (m/s, each its own), then the
        # step's two uniform draws per robot (decision, random walk)
        self.reals = np.zeros((5, n), dtype=np.float64)
        self.codes = np.zeros((3, n), dtype=np.int8)  # state, separation role, the step's event
        # has memory; restless: moved since the last separation (its memory of who moved)
        self.flags = np.zeros((2, n), dtype=bool)
        self.event_source = np.zeros(n, dtype=np.int64)  # the source of a PICKUP event
        self.z, self.memory = self.points[0], self.points[1]
        self.deficit, self.distance, self.max_speed = self.reals[0], self.reals[1], self.reals[2]
        self.uniforms, self.decision_draws = self.reals[3:5], self.reals[3]
        self.state, self.role, self.event = self.codes[0], self.codes[1], self.codes[2]
        self.has_memory, self.restless = self.flags[0], self.flags[1]
        self.restless[:] = True  # before the first separation, anyone may have moved
        self.cost = np.ones(n, dtype=np.float64)  # each robot's own cost c_a

    @property
    def xy(self) -> np.ndarray:
        """Positions as an (N, 2) float view of the complex array."""
        return self.z.view(np.float64).reshape(-1, 2)

    @property
    def present(self) -> np.ndarray:
        """Mask of robots still in the system."""
        return self.state != State.REMOVED

    def count(self, state: State) -> int:
        """How many robots are in ``state``."""
        return int(np.count_nonzero(self.state == state))


class _WeakIdCounters(weakref.WeakKeyDictionary):
    """Per-model unique_id counters that do not keep models alive.

    Mesa 3.3 keeps its counters in a class-level ``defaultdict`` keyed by the
    model, so every model ever built stays in memory; a batch of thousands of
    runs would grow without bound. Mesa looks the counters up as
    ``self._ids[model]``, so a weak mapping on the subclass replaces it.
    """

    def __getitem__(self, model: mesa.Model) -> itertools.count:
        try:
            return super().__getitem__(model)
        except KeyError:
            counter = itertools.count(1)
            self[model] = counter
            return counter


class Robot(mesa.Agent):
    """One robot; its attributes are views into the model's :class:`Swarm`."""

    _ids = _WeakIdCounters()

    def __init__(self, model: ColonyModel, index: int) -> None:
        self.index = index
        super().__init__(model)

    @property
    def pos(self) -> np.ndarray:
        """(x, y) in metres: a view into the swarm's position array."""
        return self.model.swarm.xy[self.index]

    @pos.setter
    def pos(self, value: None) -> None:
        # Mesa's Agent.__init__ sets pos = None; robots move only through the kinematic step.
        if value is not None:
            raise AttributeError("robots move only through the kinematic step")

    @property
    def state(self) -> State:
        """The robot's behavioural state."""
        return State(int(self.model.swarm.state[self.index]))

    @property
    def deficit(self) -> float:
        """Energy spent moving since the last delivery."""
        return float(self.model.swarm.deficit[self.index])

    @property
    def cost(self) -> float:
        """The robot's own cost of foraging c_a."""
        return float(self.model.swarm.cost[self.index])

    @property
    def memory(self) -> np.ndarray | None:
        """The remembered point (x, y), or None when the memory is empty."""
        swarm = self.model.swarm
        if not swarm.has_memory[self.index]:
            return None
        m = swarm.memory[self.index]
        return np.array([m.real, m.imag])

    def switch(self, to: State, cause: str, amount: float = np.nan) -> None:
        """Change state by ``cause`` (through :meth:`ColonyModel.switch`, which checks the graph and records it)."""
        self.model.switch(self.index, to, cause, amount)

    # ------------------------------------------------------------ the robot's own step (engine.kind = "agents")

    def step(self, broadcast: Broadcast) -> None:
        """This robot's part of one step: its switching system, in plain Python.

        The robots step one at a time in index order (the published order), each
        seeing the robots before it already moved:

        1. Idle: decide on the step's broadcast (:meth:`decide`): start foraging when
           its decision draw is below the mechanism's chance; with
           ``timing.draft_moves = "next_step"`` it switches after the move, having
           stood still in it.
        2. Plan (:meth:`plan`): Return heads home; Forage senses the nearest source
           within h, else its remembered point, else a fresh random-walk point h away.
        3. Move (:meth:`move`): through the barrier filter, or freely, the overlap
           projection following once every robot has moved.

        What the step raised is acted on once every robot has moved and settled
        (:meth:`settle`), robot by robot in index order, by
        ``ColonyModel.after_move``: a pick-up switches to Return with a noisy memory
        of the source; an arrival fires the robot's delivery, a SimPy event, where
        ``ColonyModel.deliver`` banks the energy and the robot re-decides (not
        counting itself) whether to forage again.
        """
        if self.model.swarm.state[self.index] == State.IDLE:
            self.decide(broadcast)
        self.move(self.plan(), broadcast)

    def decide(self, broadcast: Broadcast) -> None:
        """Idle: start foraging when the step's decision draw is below this robot's chance.

        Every robot that observes the same has the chance the broadcast carries (a
        uniform mechanism, asked once); else it asks the mechanism with what it
        observes itself: the broadcast n and theta, plus its own observation noise
        (``observation``), and its own cost and attributes. A centralised authority
        has chosen instead (``broadcast.assigned``: the robots it sends, each with
        its target).
        """
        model, i = self.model, self.index
        if broadcast.assigned is not None:
            if i in broadcast.assigned:
                broadcast.draft(model, i, broadcast.assigned[i])
            return
        chance = broadcast.chance if model.uniform else self.chance(broadcast)
        broadcast.chances.append(chance)
        if float(model.swarm.decision_draws[i]) < chance:
            broadcast.draft(model, i, None)

    def chance(self, broadcast: Broadcast) -> float:
        """The mechanism's chance for this robot, from what it observes of the broadcast."""
        model, i = self.model, self.index
        n, theta = float(broadcast.n), broadcast.theta
        if i in broadcast.noise:
            obs = model.scenario.observation
            eps_theta, eps_n = broadcast.noise[i]
            theta = theta + obs.theta_noise * eps_theta
            n = max(n + obs.n_noise * eps_n, 0.0)
        robots = np.array([i])
        attributes = {name: values[robots] for name, values in model.attributes.items()}
        decision = Decision(robots, np.array([n]), np.array([theta]), broadcast.n_present,
                            model.swarm.cost[robots], attributes)
        return float(checked_probabilities(model.mechanism, decision)[0])

    def plan(self) -> complex:
        """The wanted displacement of this step, at most v_i dt long; notes a pick-up.

        Return: straight for the colony centre. Forage: the nearest source within
        h (forgetting the memory), else the remembered point, else a fresh random-walk
        point h away in the direction of the step's walk draw, moved radially into the
        annulus between nest and arena (remembered). A source within r + v_i dt is
        picked up this step; a remembered point within v_i dt is reached and forgotten.
        Idle robots want to stay put.
        """
        model, sw, i = self.model, self.model.swarm, self.index
        s = model.scenario
        state = sw.state[i]
        z = complex(sw.z[i])
        reach = float(sw.max_speed[i]) * model.dt
        if state == State.RETURN:
            return _toward(-z, reach)
        if state != State.FORAGE:
            return 0j
        horizon = s.robots.sensing_horizon
        j, dist = _nearest(z, model.sources.z.tolist())
        fresh = False
        if dist <= horizon:
            target = complex(model.sources.z[j])
            sw.has_memory[i] = False
        elif sw.has_memory[i]:
            target = complex(sw.memory[i])
        else:
            angle = 2.0 * math.pi * float(sw.uniforms[1, i])
            step = complex(horizon * math.cos(angle), horizon * math.sin(angle))
            target = _clamp_radius(z + step, s.arena.nest_radius, model.edge)
            sw.memory[i] = target
            sw.has_memory[i] = True
            fresh = True
        delta = target - z
        if fresh and s.slips.polar_heading:  # the published slip: the point's polar angle, not its bearing
            phase = math.atan2(target.imag, target.real)
            want = complex(reach * math.cos(phase), reach * math.sin(phase))
        else:
            want = _toward(delta, reach)
        if dist <= s.robots.radius + reach:
            sw.event[i] = PICKUP
            sw.event_source[i] = j
        elif dist > horizon and abs(delta) <= reach:
            sw.has_memory[i] = False
        return want

    def move(self, want: complex, broadcast: Broadcast) -> None:
        """Move by ``want`` through the safety step (``safety.filter``).

        cbf: the velocity nearest ``aim`` x want / dt that keeps the barrier to every
        other robot present (as they stand now, or at the step's start with
        ``safety.order = "simultaneous"``) and to the arena wall, capped at the
        robot's own top speed; put back inside the wall if the step overshoots it.
        overlap: the wanted move itself (the projection comes after every robot's).
        """
        model, sw, i = self.model, self.model.swarm, self.index
        sw.points[2, i] = want
        if sw.role[i] != MOVABLE:
            return
        safety, r = model.scenario.safety, model.scenario.robots
        if safety.filter != "cbf":
            if want != 0.0:
                sw.z[i] = complex(sw.z[i]) + want
            return
        seen = sw.z.tolist() if safety.order == "index" else broadcast.start
        a = want * (safety.aim / model.dt)
        contact2 = 4.0 * r.radius * r.radius
        u, length, feasible = agents_safety.filtered_velocity(i, a, seen, broadcast.roles, safety.gain, contact2,
                                                              safety.speed_term * r.max_speed, model.edge)
        if not feasible:
            broadcast.infeasible += 1
        speed = float(sw.max_speed[i])
        if length > speed:
            u *= speed / length
        if u != 0.0:
            sw.z[i] = agents_safety.into_circle(broadcast.start[i] + u * model.dt, model.edge)

    def settle(self, broadcast: Broadcast) -> None:
        """After every robot's move: pay for the metres moved (pushed too), and note an arrival home.

        A returning robot arrives when its centre is inside the nest where it stands
        now, or where it stood at the step's start (``timing.delivery = "next_step"``).
        """
        model, sw, i = self.model, self.model.swarm, self.index
        start = broadcast.start[i]
        if sw.role[i] == MOVABLE:
            moved = abs(complex(sw.z[i]) - start)
            sw.deficit[i] = float(sw.deficit[i]) + model.scenario.robots.cost_per_metre * moved
            sw.distance[i] = float(sw.distance[i]) + moved
        where = start if model.scenario.timing.delivery == "next_step" else complex(sw.z[i])
        if sw.state[i] == State.RETURN and sw.event[i] == NOTHING and abs(where) <= model.scenario.arena.nest_radius:
            sw.event[i] = ARRIVE


def enrol(model: ColonyModel, n: int) -> list[Robot]:
    """Robots 0 .. n-1 of ``model``, registered with it as Mesa 3.3's ``Agent.__init__`` registers each, at once.

    The same agents as ``[Robot(model, i) for i in range(n)]``: each holds its model, its index and the
    next unique_id of the model's counter (1, 2, ...), and ``model.agents``, ``model.agents_by_type[Robot]``
    and the model's hard references hold them in index order (Mesa's ``register_agent``, per agent, makes
    an AgentSet for a type at its first agent: none for n = 0); only Mesa's per-agent calls and their debug
    lines are not made (tests/test_mesa_idioms.py checks it against ``Robot(model, i)``).
    """
    counter = Robot._ids[model]
    robots = []
    for i in range(n):
        robot = Robot.__new__(Robot)
        robot.index, robot.model, robot.unique_id = i, model, next(counter)
        robots.append(robot)
    if not robots:
        return robots
    keys = dict.fromkeys(robots)
    model._agents.update(keys)
    by_type = model._agents_by_type.get(Robot)
    if by_type is None:
        model._agents_by_type[Robot] = mesa.agent.AgentSet(robots, random=model.random)
    else:
        by_type._agents.update(keys)
    model._all_agents._agents.update(keys)
    return robots


def leave(model: ColonyModel, robots: list[Robot]) -> None:
    """Each of ``robots`` leaves ``model``'s agents, in the order given, as its ``remove()`` would (Mesa 3.3's
    ``deregister_agent``: the hard reference, ``agents_by_type[Robot]``, ``agents``; one already gone is skipped,
    as ``remove`` skips it), without Mesa's per-agent calls."""
    held, by_type, everyone = model._agents, model._agents_by_type[Robot]._agents, model._all_agents._agents
    for robot in robots:
        if robot in held:
            del held[robot], by_type[robot], everyone[robot]


def _toward(delta: complex, reach: float) -> complex:
    """The displacement along ``delta``, capped at length ``reach``."""
    d = abs(delta)
    if d <= reach:
        return delta
    return delta * (reach / d)


def _nearest(p: complex, sources: list[complex]) -> tuple[int, float]:
    """The nearest source to ``p`` and its distance (the lowest index on ties; a source away is at infinity)."""
    best, index = math.inf, -1
    for j, q in enumerate(sources):
        d = abs(q - p)
        if d < best:
            best, index = d, j
    return index, best


_clamp_radius = clamp_radius.py_func  # the kernel's own rule, in plain Python (no compiled call per robot)
