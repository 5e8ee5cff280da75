"""SimPy owns time: the events and processes of a run, and the order of same-instant events.

The clock is the SimPy environment's ``now``, in seconds. Step k happens at
t_k = k * dt. Several things happen at one instant; their order is fixed by
the event priority (smaller first), never by creation order:

    FAILURE < RECRUIT < TICK < DELIVERY < RESTORE < TRICKLE < SAMPLE

so a recruitment due at a step happens before that step's decisions, the
deliveries of robots that reached the nest come right after the tick that
moved them, and the sample row sees the whole step. The failure event fires
before anything else still pending, so the run ends at the exact step (and
phase) where the system energy reached zero.
"""

from __future__ import annotations

import math
from heapq import heappush
from typing import TYPE_CHECKING

import simpy
from simpy.events import Event

if TYPE_CHECKING:
    from collections.abc import Callable, Generator

    from colony_abm.model import ColonyModel
    from colony_abm.robots import Robot
    from colony_abm.scenario import Recruitment

FAILURE, RECRUIT, TICK, DELIVERY, RESTORE, TRICKLE, SAMPLE = range(7)
STEP_END = SAMPLE + 1  # after everything of an instant: where ColonyModel.step() stops


class At(Event):
    """An event that fires at the absolute time ``t`` with ``priority``.

    Like ``simpy.Timeout``, but the delay is chosen so that ``env.now``
    becomes exactly ``t`` (float subtraction can be off by one ulp), so that
    events of one step share one instant and are ordered by priority alone.
    """

    def __init__(self, env: simpy.Environment, t: float, priority: int) -> None:
        # Event.__init__ inlined, as simpy.Timeout does: this runs several times a step.
        self.env = env
        self.callbacks = []
        self._ok = True
        self._value = None
        schedule_at(env, self, t, priority)


class Every(Event):
    """The event of one phase of every step k = ``first``, ..., steps - 1.

    Processed at t_k with ``priority``, it runs ``action(k)`` and is then
    scheduled again at t_{k+1}: one recurring event in place of a process
    that would create an event and resume a generator every step.
    """

    def __init__(self, model: ColonyModel, priority: int, action: Callable[[int], None],
                 first: int) -> None:
        self.env = model.env
        self._ok = True
        self._value = None
        self._priority = priority
        self._action = action
        self._dt = model.dt
        self._steps = model.n_steps
        self._k = first
        self._callback = self._fire
        self._arm()

    def _arm(self) -> None:
        self.callbacks = [self._callback]
        schedule_at(self.env, self, self._k * self._dt, self._priority)  # t_k = k dt, as model.time_of

    def _fire(self, _event: Event) -> None:
        k = self._k
        self._action(k)
        self._k = k = k + 1
        if k < self._steps:
            self._arm()


def schedule_at(env: simpy.Environment, event: Event, t: float, priority: int) -> None:
    """``env.schedule`` inlined, with the delay that lands exactly on ``t``."""
    now = env._now
    delay = t - now
    if now + delay != t:
        delay = _exact_delay(now, t)
    heappush(env._queue, (now + delay, priority, next(env._eid), event))


def _exact_delay(now: float, t: float) -> float:
    """The delay d >= 0 with now + d == t exactly (or as close as floats allow)."""
    delay = max(t - now, 0.0)
    while now + delay < t:
        delay = math.nextafter(delay, math.inf)
    while delay > 0.0 and now + delay > t:
        delay = math.nextafter(delay, -math.inf)
    return delay


def fire(env: simpy.Environment, event: Event, priority: int) -> None:
    """Trigger ``event`` now, processed after pending events of smaller priority."""
    event._ok = True
    event._value = None
    env.schedule(event, priority)


def start(model: ColonyModel) -> None:
    """Register every phase and process of a run with the model's environment.

    The kinematic tick and the trickle loss happen at every step after t = 0,
    always; the sampler writes one timeseries row per step, t = 0 included,
    after the step's events.
    """
    env = model.env
    Every(model, TICK, lambda _k: model.tick(), 1)
    Every(model, TRICKLE, lambda _k: model.trickle(), 1)
    Every(model, SAMPLE, model.sample, 0)
    for recruitment in model.recruitments:
        env.process(recruit(model, recruitment))


def recruit(model: ColonyModel, event: Recruitment) -> Generator[Event, None, None]:
    """The human takes robots away at the first step at or after ``event.time``."""
    yield At(model.env, model.time_of(model.step_at(event.time)), RECRUIT)
    model.recruit(event)


def delivery(model: ColonyModel, robot: Robot, arrival: Event) -> Generator[Event, None, None]:
    """A loaded robot delivers when it reaches the nest (unless the human takes it first)."""
    try:
        yield arrival
    except simpy.Interrupt:
        return
    model.deliver(robot)


def restore_source(model: ColonyModel, j: int, t: float) -> Generator[Event, None, None]:
    """A picked-up source reappears at the first step at or after ``t``."""
    yield At(model.env, model.time_of(model.step_at(t)), RESTORE)
    model.restore_source(j)
