"""The colony as a Mesa model: robots, arena, energy store and one random generator.

:class:`ColonyModel` composes the pieces that each live in their own module
(energy rule, sources, foraging behaviour, safety step, mechanism, human) and
exposes the phases of a step that :mod:`colony_abm.core.clock.timeline` schedules
(the steps in which nothing happens are taken by :mod:`colony_abm.core.clock.advance`).
Time belongs to ``self.env`` (SimPy); Mesa's step counter is never used.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mesa
import numpy as np
import simpy

from colony_abm.config import (
    RECRUIT_CHOICES,
    Recruitment,
    Scenario,
    load,
    recruitments,
    with_mechanism,
)
from colony_abm.core.agents import engine as agents_engine
from colony_abm.core.clock import processes, timeline
from colony_abm.core.datacollection import Records, collecting
from colony_abm.core.information import beliefs
from colony_abm.core.information.state import Beliefs, beliefs_of
from colony_abm.core.motion import foraging, kinematics
from colony_abm.core.motion.separation import MOVABLE, roles
from colony_abm.core.recording import EventLog, Recorder, Snapshot, nans
from colony_abm.core.robots import Robot, Swarm, enrol, leave
from colony_abm.core.tasks.allocation import TaskColony
from colony_abm.core.world import human, layout, switching
from colony_abm.core.world.energy import Colony
from colony_abm.core.world.prepared import prepared
from colony_abm.core.world.sources import SourceField
from colony_abm.core.world.switching import State
from colony_abm.errors import ScenarioError
from colony_abm.fields import check_seed
from colony_abm.mechanisms import (
    Decision,
    Mechanism,
    checked_assignment,
    checked_probabilities,
    checked_probability,
)
from colony_abm.mechanisms.contract import ColonyView
from colony_abm.runtime import memo

IDLE, FORAGE, RETURN, REMOVED, SURVEY = (int(State.IDLE), int(State.FORAGE), int(State.RETURN),
                                     int(State.REMOVED), int(State.SURVEY))
_STATES = tuple(State)  # a state by its code (the codes are 0, 1, ... in order): cheaper than State(code)


def forage_cost(mechanism) -> float:
    """A robot's c_a when none of its own is given: the mechanism's forage cost, else 1.

    A multi-task mechanism's is its first task's (the energy store is always task 0); a mechanism
    without a cost (thresholds) leaves 1. ``robots.cost_spread`` spreads around it.
    """
    if hasattr(mechanism, "default_costs") and hasattr(mechanism.tasks[0], "cost"):
        return float(mechanism.default_costs()[0])
    return float(getattr(mechanism, "cost", 1.0))


_INT32_MAX = int(np.iinfo(np.int32).max)
_CONSTANTS: dict[int, tuple[Scenario, np.ndarray]] = {}  # a scenario's kinematic constants (step_constants)


def step_constants(scenario: Scenario) -> np.ndarray:
    """``kinematics.constants(scenario, scenario.time.dt)``, remembered for this very scenario object (its last
    16 in a process, as its prepared parts): every run of it reads the same array, which nothing writes."""
    return memo.by_identity(_CONSTANTS, scenario, lambda: kinematics.constants(scenario, scenario.time.dt))


def start_mesa(model: mesa.Model, rng: np.random.Generator) -> None:
    """``mesa.Model.__init__(model, rng=rng)`` of Mesa 3.3, without its per-call debug line and probes.

    The same attributes with the same values: ``rng`` itself and its state before anything is drawn
    (``_rng``); ``random``, a ``random.Random`` seeded with ``rng.integers(2**31 - 1)`` (``_seed``: one draw
    from ``rng``, as Mesa makes it, since a Generator is no seed of ``random.Random``); the step wrapped to
    count Mesa's steps; no agents (tests/test_mesa_idioms.py checks every attribute against Mesa's).
    """
    model.running = True
    model.steps = 0
    model.rng = rng
    model._rng = rng.bit_generator.state
    seed = int(rng.integers(_INT32_MAX))
    model.random = random.Random(seed)
    model._seed = seed
    model._user_step = model.step
    model.step = model._wrapped_step
    model._agents = {}
    model._agents_by_type = {}
    model._all_agents = mesa.agent.AgentSet([], random=model.random)


class ColonyModel(mesa.Model):
    """One run of the colony maintenance problem.

    All randomness comes from ``self.rng``, a ``numpy.random.Generator``
    built from ``SeedSequence(seed)``; nothing is seeded globally.

    Every argument is a keyword, so ``mesa.batch_run`` can drive it:
    ``scenario`` is what :func:`colony_abm.config.load` takes (a preset name, a
    TOML path, ``NAME@N``, a mapping or a Scenario); ``settings`` are dotted
    scenario keys, as ``--set`` takes them (``ColonyModel(**{"robots.count": 24})``);
    ``mechanism`` is a mechanism's name (``mechanism.name``) or an instance
    (``MonotoneUtility(function=f)``), which the scenario then describes.
    The robots are Mesa agents: ``self.agents`` (all of them are robots) and
    :attr:`robots`, the robots still in the system. ``self.datacollector`` is
    the run's own records read as a ``mesa.DataCollector``, or the one given,
    collected after every step (:mod:`colony_abm.core.datacollection`).
    """

    def __init__(self, scenario: str | Path | Mapping[str, Any] | Scenario = "paper",
                 seed: int | np.random.SeedSequence = 0, *, mechanism: str | Mechanism | None = None,
                 datacollector: mesa.DataCollector | None = None, **settings: Any) -> None:
        sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(check_seed(seed))
        start_mesa(self, np.random.default_rng(sequence))
        if isinstance(mechanism, str):
            settings = {"mechanism.name": mechanism, **settings}
        scenario = load(scenario, settings or None)
        if mechanism is None or isinstance(mechanism, str):  # the scenario's: its seed-free parts prepared once
            ready = prepared(scenario)
            self.mechanism: Any = ready.mechanism(scenario)
            start = ready.start
        else:
            scenario, self.mechanism = with_mechanism(scenario, mechanism), mechanism
            start = layout.start_positions(scenario.robots.count, scenario.arena.nest_radius, scenario.robots.radius)
        self.scenario = scenario
        self.seed = sequence.entropy
        self.env = processes.Clock()
        self.n_steps = scenario.time.steps
        self.dt = scenario.time.dt
        self.failure_time: float | None = None
        self.failed_task: str | None = None
        self._setup_world(start)
        self.log = EventLog()
        # several tasks: the survey and the multi-task decision (core/tasks/allocation.py); None: the paper's colony
        self.tasks = TaskColony(self) if len(scenario.tasks.names) > 1 else None
        if self.tasks is None:
            self.recorder = Recorder(self.n_steps, scenario.recording.every, scenario.energy.capacity,
                                     self.mechanism.equilibria)
        else:
            self.recorder = Recorder(self.n_steps, scenario.recording.every, scenario.energy.capacity,
                                     extend=self.tasks.columns)
        self.snapshots: list[Snapshot] = []
        self.energy_trace = nans(self.n_steps)  # system energy after each step (all steps kept)
        self._snapshot_steps = {self.step_at(t): t for t in scenario.recording.snapshots}
        self.recruitments = recruitments(scenario)
        self.failed = self.env.event()
        self.last_p = math.nan
        self.unresolved_steps = 0
        self.beliefs: Beliefs | None = beliefs_of(scenario, self.dt, self.theta(), self.n_active)
        if self.beliefs is not None:  # what each robot believes (docs/information.md), and its columns
            self.recorder.add_columns(self.beliefs.columns)
            self.beliefs.start(self.swarm.state, self.swarm.z, self.n_active, self.theta())
        self._arrival: dict[int, simpy.Event] = {}  # a loaded robot's arrival, its delivery as callback
        if scenario.engine.kind == "agents":  # every step through Robot.step, in plain Python
            agents_engine.start(self)
        else:
            timeline.start(self)
        self.datacollector: Any = Records(self) if datacollector is None else datacollector
        if datacollector is not None:
            self.env.process(collecting(self, datacollector))

    # ------------------------------------------------------------ set-up

    def _setup_world(self, start: np.ndarray) -> None:
        s = self.scenario
        n = s.robots.count
        self.swarm = Swarm(n)
        self.swarm.z[:] = start
        self.counts = [n, 0, 0, 0, 0]  # robots per State, kept by switch()
        self.deficit_total = 0.0  # sum of deficits of robots present, kept by every phase
        self._robot_of = enrol(self, n)  # registered with the model at once, as each Robot(self, i) would; by index
        self.colony = Colony(s.energy.capacity, s.energy.initial, s.energy.trickle_loss)
        self.sources = SourceField(s.sources.count, s.source_inner_radius, s.arena.radius, self.rng)
        self._setup_robot_attributes()
        self.edge = s.arena.radius - s.robots.radius
        self.swarm.role[:] = MOVABLE  # every robot starts idle: separation.roles of the start
        self.kinematic_constants = step_constants(s)  # the compiled step's, in its order (read only)
        timing = s.timing
        self._draft_later = timing.draft_moves == "next_step"
        self._signal_at_start = timing.redecision == "step_start"
        self._late_delivery = timing.delivery == "next_step"
        self.signal = (0, 0.0)  # (n, theta) broadcast at the current step's start

    def _setup_robot_attributes(self) -> None:
        """Per-robot cost and speed (and the mechanism's own attributes); fixes the decision path.

        Each is given (``costs``, ``speeds``), drawn uniformly within its spread, or
        the same for all; the generator is drawn from only when a spread is set.
        """
        s, mech, n = self.scenario, self.mechanism, self.scenario.robots.count
        base = forage_cost(mech)
        costs = self._per_robot(s.robots.costs, base, s.robots.cost_spread)
        self.swarm.cost[:] = costs
        self.swarm.max_speed[:] = self._per_robot(s.robots.speeds, s.robots.max_speed, s.robots.speed_spread)
        self.attributes = mech.robot_values(n, self.rng)
        obs = s.observation
        self.noisy = obs.theta_noise > 0 or obs.n_noise > 0
        self.centralised = mech.kind == "centralised"
        homogeneous = costs is base or bool((self.swarm.cost == base).all())  # base: the same for all
        # One probability per step serves every idle robot when they all know the same.
        self.uniform = mech.uniform and not self.noisy and homogeneous and not self.centralised
        self.next_epoch = 0.0  # a centralised mechanism's next decision epoch
        self.solve_seconds: list[float] = []

    def _per_robot(self, given: list, base: float, spread: float) -> np.ndarray | float:
        """A per-robot attribute: the values given, uniform in base +- spread, or base for all."""
        if given:
            return np.asarray(given, dtype=np.float64)
        if spread > 0:
            return self.rng.uniform(base - spread, base + spread, self.scenario.robots.count)
        return base

    def time_of(self, k: int) -> float:
        """t_k = k * dt."""
        return k * self.dt

    def step_at(self, t: float) -> int:
        """The first step at or after time ``t``."""
        return max(0, math.ceil(t / self.dt - 1e-9))

    # ------------------------------------------------------------ running

    def run(self) -> None:
        """Run to the horizon, or to the colony's failure."""
        end = self.env.timeout(self.time_of(self.n_steps - 1) - self.env.now + 1e-9 * self.dt)
        self.env.run(until=self.env.any_of([end, self.failed]))
        self._close_failed_step()
        self.running = False

    def step(self) -> None:
        """Advance by one step under SimPy: run every event of the next step instant.

        After the k-th call the model has completed step k (t = k dt, its
        timeseries row written); the first call also completes the initial
        row at t = 0. Stepping to the horizon gives exactly the run that
        :meth:`run` gives. At the horizon or on the colony's failure
        ``self.running`` becomes False and further calls do nothing. Mesa
        counts the calls in ``self.steps``: a count, never the clock.
        """
        if not self.running:
            return
        k = min(self.current_step + 1, self.n_steps - 1)
        end = processes.At(self.env, self.time_of(k), processes.STEP_END)
        self.env.run(until=self.env.any_of([end, self.failed]))
        self._close_failed_step()
        if self.failure_time is not None or k >= self.n_steps - 1:
            self.running = False

    @property
    def current_step(self) -> int:
        """The last step whose instant has been run (0 for a fresh model, which is about to run it)."""
        return self.step_at(self.env.now)

    def _close_failed_step(self) -> None:
        if self.failure_time is not None and self.recorder.last_time < self.failure_time:
            self.sample(self.step_at(self.failure_time), keep=True)  # the failing step's row

    @property
    def t_end(self) -> float:
        """When the run ended: the failure time, or the horizon."""
        return self.failure_time if self.failure_time is not None else self.time_of(self.n_steps - 1)

    @property
    def role(self) -> np.ndarray:
        """Each robot's part in the separation step (separation.MOVABLE, ABSENT or OBSTACLE)."""
        return self.swarm.role

    @property
    def n_present(self) -> int:
        """Robots still in the system."""
        c = self.counts
        return c[IDLE] + c[FORAGE] + c[RETURN] + c[SURVEY]

    @property
    def n_active(self) -> int:
        """Robots in Forage or Return."""
        return self.counts[FORAGE] + self.counts[RETURN]

    def theta(self) -> float:
        """The urgency signal theta = 1 - s, as every robot observes it."""
        return self.colony.theta(self.deficit_total)

    # ------------------------------------------------------------ phases

    @property
    def snapshot_steps(self) -> dict[int, float]:
        """The steps whose row comes with a snapshot, each with the time the scenario asked for."""
        return self._snapshot_steps

    @property
    def draft_later(self) -> bool:
        """Whether drafted robots switch to Forage after the step's move (``timing.draft_moves``)."""
        return self._draft_later

    @property
    def signal_at_start(self) -> bool:
        """Whether a delivering robot re-decides on the signal broadcast at its step's start (``timing.redecision``)."""
        return self._signal_at_start

    def decide(self) -> list[tuple[int, complex | None]]:
        """The idle robots' decisions of this step, on its decision draws (drawn at the step's start)."""
        return self._decide(self.swarm.decision_draws)

    def draft(self, drafts: list[tuple[int, complex | None]]) -> None:
        """Send the drafted robots foraging (toward a target, when the authority gave one)."""
        for i, target in drafts:
            if self.tasks is not None and i in self.tasks.to_survey:
                self.tasks.start(i)  # drawn for the survey
                continue
            self.switch(i, State.FORAGE, "draft")
            if target is not None:
                self.swarm.memory[i] = target
                self.swarm.has_memory[i] = True

    def after_move(self, drafts: list[tuple[int, complex | None]]) -> None:
        """The end of a step's tick: drafts made after the move, then its pick-ups and arrivals, then the failure rule.

        The drafted robots switch to Forage after the move when
        ``timing.draft_moves`` is ``next_step`` (they then stood still in it).
        """
        if drafts:
            self.draft(drafts)
        events = self.swarm.event.tolist()  # plain Python on the 12 codes: cheaper than NumPy's calls
        if any(events):
            self._handle_events(events)
        self.check_failure()

    def _handle_events(self, events: list[int]) -> None:
        """Each robot's pick-up or arrival of this step, in index order."""
        for i, code in enumerate(events):
            if code == foraging.PICKUP:
                self._pick_up(i, int(self.swarm.event_source[i]))
            elif code:
                arrival = self._arrival.get(i)
                if arrival is None:  # picked up by the compiled kernel: its arrival made now
                    arrival = self._arrival[i] = processes.delivery(self, i)
                self.env.fire(arrival, processes.DELIVERY)

    def _decide(self, u: np.ndarray) -> list[tuple[int, complex | None]]:
        """Which idle robots start foraging (or whom the authority sends where), in index order."""
        if self.tasks is not None:
            return self.tasks.decide(u)
        if self.centralised:
            return self._assign()
        if self.uniform and self.beliefs is not None:
            return self._decide_on_beliefs(u)
        if self.uniform:
            c = self.counts
            n_idle, active = c[IDLE], c[FORAGE] + c[RETURN]
            chance = checked_probability(self.mechanism, active, self.colony.theta(self.deficit_total),
                                         n_idle + active)
            self.last_p = chance
            if chance > 0.0 and n_idle:
                # Plain Python on the 12-element arrays: the same robots as a mask, in index order.
                return [(i, None) for i, (state, x) in enumerate(zip(self.swarm.state.tolist(), u.tolist(),
                                                                     strict=True)) if state == IDLE and x < chance]
            return []
        idle = np.flatnonzero(self.swarm.state == IDLE)
        if idle.size == 0:
            self.last_p = math.nan
            return []
        known = self.beliefs
        n_others = self.n_active if known is None else known.n[idle]
        p = checked_probabilities(self.mechanism, self.decision(idle, n_others, None if known is None
                                                                else known.theta[idle]))
        self.last_p = float(p.mean())
        return [(int(i), None) for i in idle[u[idle] < p]]

    def _decide_on_beliefs(self, u: np.ndarray) -> list[tuple[int, complex | None]]:
        """A uniform mechanism asked once per idle robot, on that robot's belief (the kernel's BELIEF_RULE)."""
        known, present = self.beliefs, self.swarm.state != REMOVED
        assert known is not None
        idle = np.flatnonzero(self.swarm.state == IDLE)
        if idle.size == 0:
            self.last_p = checked_probability(self.mechanism, beliefs.mean_exact(known.n, present),
                                              beliefs.mean_exact(known.theta, present), self.n_present)
            return []
        p = np.array([checked_probability(self.mechanism, float(known.n[i]), float(known.theta[i]), self.n_present)
                      for i in idle.tolist()])
        self.last_p = float(beliefs.mean_exact(p, np.ones(p.size, dtype=np.bool_)))
        return [(int(i), None) for i in idle[u[idle] < p]]

    def decision(self, robots: np.ndarray, n_others: float | np.ndarray,
                 theta: float | np.ndarray | None = None) -> Decision:
        """What ``robots`` know: n and theta (now, unless given; a value or one per robot) as each observes them.

        Observation noise, when set, is added on top; their own attributes come with them.
        """
        k = robots.size
        n = np.array(np.broadcast_to(np.asarray(n_others, dtype=np.float64), (k,)))
        thetas = np.array(np.broadcast_to(np.asarray(self.theta() if theta is None else theta, dtype=np.float64),
                                          (k,)))
        obs = self.scenario.observation
        if self.noisy:
            eps = self.rng.standard_normal((2, k))
            thetas += obs.theta_noise * eps[0]
            n = np.maximum(n + obs.n_noise * eps[1], 0.0)
        attrs = {name: values[robots] for name, values in self.attributes.items()}
        return Decision(robots, n, thetas, self.n_present, self.swarm.cost[robots], attrs)

    def _assign(self) -> list[tuple[int, complex | None]]:
        """A centralised mechanism's decision epoch: the robots it sends, each with its source."""
        self.last_p = math.nan
        if self.env.now + 1e-9 < self.next_epoch:
            return []
        mechanism: Any = self.mechanism  # centralised: epoch and assign
        self.next_epoch = self.env.now + mechanism.epoch
        idle = np.flatnonzero(self.swarm.state == IDLE)
        nobody = getattr(mechanism, "sends_nobody", None)  # most epochs: nothing to send, no view to build
        if nobody is not None and nobody(self.theta(), self.n_present, self.n_active, idle.size):
            self.solve_seconds.append(0.0)
            self.last_p = 0.0 if idle.size else math.nan
            return []
        present = np.isfinite(self.sources.z)
        view = ColonyView(idle, self.swarm.z[idle], self.swarm.cost[idle], self.sources.z[present],
                          self.n_active, self.n_present, self.theta())
        plan = mechanism.assign(view)
        chosen = checked_assignment(self.mechanism, plan.robots, idle)
        self.solve_seconds.append(plan.solve_seconds)
        self.last_p = chosen.size / idle.size if idle.size else math.nan
        return [(int(i), target) for i, target in zip(plan.robots, plan.targets, strict=True)]

    def _pick_up(self, i: int, j: int) -> None:
        s = self.scenario
        src = complex(self.sources.z[j])  # Python's complex arithmetic: the same IEEE operations as NumPy's scalars
        self.switch(i, State.RETURN, "pickup")
        scale = s.sources.memory_noise * abs(src)
        a, b = self.rng.standard_normal(2).tolist()
        remembered = src + complex(a * scale, b * scale)
        if abs(remembered) > self.edge:
            remembered *= self.edge / abs(remembered)
        self.swarm.memory[i] = remembered
        self.swarm.has_memory[i] = True
        self._replace_source(j)
        self._arrival[i] = processes.delivery(self, i)

    def _replace_source(self, j: int) -> None:
        s = self.scenario.sources
        if s.replacement == "same_place" and s.replacement_delay == 0.0:
            return
        self.sources.take(j)
        if s.replacement_delay == 0.0:
            self.restore_source(j)
        else:
            self.env.process(processes.restore_source(self, j, self.env.now + s.replacement_delay))

    def restore_source(self, j: int) -> None:
        """Source j reappears, at its place or a new one in its slice."""
        new_place = self.scenario.sources.replacement == "new_place"
        self.sources.restore(j, self.rng if new_place else None)

    def deliver(self, i: int) -> None:
        """Robot i delivers its source: J gains energy - deficit; then it re-decides or idles.

        A delivery in the step after the robot entered the nest (``timing.delivery
        = "next_step"``) comes before that step's move, as in the published
        simulation: the move is charged to the robot's next trip.
        """
        swarm = self.swarm
        fresh = self._moved_this_step(i) if self._late_delivery else 0.0
        spent = float(swarm.deficit[i]) - fresh
        brought = self.scenario.sources.energy - spent
        self.colony.deliver(brought)
        self.deficit_total -= spent
        swarm.deficit[i] = fresh
        self._arrival.pop(i, None)
        self.log.event(self.env.now, i, "delivery", amount=brought)
        if self.beliefs is not None:
            self.beliefs.read_at_delivery(i, self.theta(), self.env.now)
        if self._keeps_foraging(i):
            self.switch(i, State.FORAGE, "deliver_forage")
        else:
            self.switch(i, State.IDLE, "deliver_idle")
            swarm.has_memory[i] = False
        self.check_failure()

    def _moved_this_step(self, i: int) -> float:
        """The deficit robot i's move of this step added."""
        return self.scenario.robots.cost_per_metre * abs(self.swarm.z[i] - self.swarm.points[3][i])

    def _keeps_foraging(self, i: int) -> bool:
        """The post-delivery decision: the robot decides alone, not counting itself.

        It sees n and theta as broadcast at the step's start (``timing.redecision
        = "step_start"``, the published simulation) or as they are after its delivery.
        """
        if self.scenario.robots.after_delivery == "idle" or self.centralised:
            return False
        n: float
        n, theta = self.signal if self._signal_at_start else (self.n_active, self.theta())
        if self.beliefs is not None:  # what the robot itself believes
            n, theta = float(self.beliefs.n[i]), float(self.beliefs.theta[i])
        others = n - 1 + (1 if self.scenario.slips.double_count else 0)
        if self.tasks is not None:
            return self.tasks.keeps_foraging(i, others, theta)
        if self.beliefs is not None:
            others = max(0.0, others)  # a late or local belief may not count the robot itself
        if self.uniform:
            p = checked_probability(self.mechanism, others, theta, self.n_present)
        else:
            p = float(checked_probabilities(self.mechanism, self.decision(np.array([i]), others, theta))[0])
        return bool(self.rng.random() < p)

    def trickle(self) -> None:
        """The trickle loss of one step."""
        self.colony.trickle(self.dt)
        self.check_failure()

    def recruit(self, event: Recruitment) -> None:
        """The human takes robots away; they leave with what they carry."""
        chosen = human.choose(event.choice, event.count, self.swarm.state, self.rng, event.ids).tolist()
        # Mesa's agents are the robots in the system: those taken leave them, in index order, as remove() would
        leave(self, [self._robot_of[i] for i in sorted(set(chosen))])
        for i in chosen:
            carried = float(self.swarm.deficit[i])
            pending = self._arrival.pop(i, None)
            if pending is not None and pending.callbacks:  # it leaves before reaching the nest
                pending.callbacks.clear()
            self.switch(i, State.REMOVED, "recruit", amount=carried)
            self.deficit_total -= carried
            self.swarm.deficit[i] = 0.0
            self.swarm.has_memory[i] = False
        self.swarm.role[:] = roles(self.swarm.state, REMOVED, self.scenario.slips.removed_as_obstacles)
        self.check_failure()

    def recruit_now(self, count: int, choice: str = "random", ids: list[int] | None = None) -> Recruitment:
        """Schedule a recruitment of ``count`` robots at the next step, before its decisions.

        It goes through SimPy like a scenario's recruitments (priority RECRUIT)
        and is added to ``self.recruitments``; returns the scheduled event.
        """
        if not self.running:
            raise ScenarioError("recruit_now: the run has ended")
        if count < 0:
            raise ScenarioError(f"recruit_now: count must be >= 0, got {count}")
        if choice not in RECRUIT_CHOICES:
            raise ScenarioError(f"recruit_now: choice must be one of {', '.join(RECRUIT_CHOICES)}, "
                                f"got {choice!r}")
        event = Recruitment(self.time_of(self.current_step + 1), int(count), choice, list(ids or []))
        self.recruitments.append(event)
        self.recruitments.sort(key=lambda r: r.time)
        self.env.process(processes.recruit(self, event))
        return event

    @property
    def robots(self) -> mesa.agent.AgentSet:
        """The robots still in the system, as a Mesa AgentSet (a recruited robot leaves it)."""
        return self.agents_by_type[Robot]

    def switch(self, i: int, to: State, cause: str, amount: float = math.nan) -> None:
        """Robot i changes state by ``cause``; raise TransitionError if the switching graph forbids it.

        The only way a state changes: the transition is recorded as an event
        (``amount``: the energy it concerns, if any) and the counts follow (the
        compiled kernel's own drafts are logged and counted the same way by
        :meth:`colony_abm.core.clock.advance.Kernel.run`).
        """
        src = _STATES[self.swarm.state[i]]
        if self.tasks is None:
            switching.check(src, to, cause)
        else:
            switching.check(src, to, cause, self.tasks.graph, self.tasks.edges)
        self.swarm.state[i] = int(to)  # a plain int: NumPy converts an IntEnum member slowly
        self.log.event(self.env.now, i, cause, src, to, amount)
        self.counts[src] -= 1
        self.counts[to] += 1
        if self.tasks is not None and SURVEY in (src, to):
            self.tasks.counted()

    def check_failure(self) -> None:
        """Fire the failure event the moment the system energy is <= 0."""
        energy = self.colony.level - self.deficit_total
        if energy <= 0.0 and self.failure_time is None:
            self.fail("forage", energy)

    def fail(self, task: str, amount: float) -> None:
        """Task ``task`` has failed (``amount``: its signal's measure then): the colony fails, the run ends."""
        if self.failure_time is not None:
            return
        self.failure_time = self.env.now
        self.failed_task = task
        self.log.event(self.env.now, -1, "failure", amount=amount)
        self.env.fire(self.failed, processes.FAILURE)

    def sample(self, k: int, keep: bool = False) -> None:
        """Write timeseries row k if the recorder keeps it (or ``keep``); take a snapshot if due."""
        self.energy_trace[k] = self.colony.level - self.deficit_total  # every step, for attribution
        if k in self._snapshot_steps:
            self.snapshots.append(self.snapshot(self._snapshot_steps[k]))
        if not (keep or self.recorder.keeps(k)):
            return
        idle, forage, back = self.counts[:3]  # in State order
        if self.beliefs is not None:
            self.recorder.extra[self.recorder.rows] = self.beliefs.statistics
        # the rest of the row (system energy, theta, sums, n*) is derived by the recorder, per column
        self.recorder.write(k, (self.env.now, self.colony.level, self.deficit_total, idle, forage, back,
                                self.last_p))

    def snapshot(self, requested: float | None = None) -> Snapshot:
        """A copy of the arena now (``requested``: the time a scenario asked for)."""
        sw = self.swarm
        now = self.env.now
        links = None if self.beliefs is None else self.beliefs.drawn_links(sw.z, sw.state)
        field = None if self.tasks is None else self.tasks.field
        return Snapshot(now if requested is None else requested, now, sw.xy.copy(), sw.state.copy(),
                        sw.memory.copy(), sw.has_memory.copy(), self.sources.z.copy(), links,
                        None if field is None else field.centres.copy(),
                        None if field is None else field.coverage.copy())
