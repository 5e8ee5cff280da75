"""SimPy owns time: the processes of a run, and the order of same-instant events.

The clock is the SimPy environment's ``now``, in seconds. Step k happens at
t_k = k * dt. Several things happen at one instant; their order is fixed by
the event priority (smaller first), never by creation order:

    FAILURE < RECRUIT < TICK < DELIVERY < RESTORE < TRICKLE < SAMPLE < COLLECT

(:class:`Phase`, numbered after SimPy's own URGENT and NORMAL, so that no
phase shares a priority with an event SimPy schedules itself)

so a recruitment due at a step happens before that step's decisions, the
deliveries of robots that reached the nest come right after the tick that
moved them, and the sample row sees the whole step. The failure event fires
before anything else still pending, so the run ends at the exact step (and
phase) where the system energy reached zero. The steps themselves are one
process, :func:`colony_abm.core.clock.timeline.steps`; this module holds the phases,
the alarms, the processes of single events (recruitment, a source's return)
and a delivery's arrival event.
"""

from __future__ import annotations

import enum
import heapq
import math
from typing import TYPE_CHECKING

import simpy
from simpy.events import NORMAL, Event, EventPriority

if TYPE_CHECKING:
    from collections.abc import Generator

    from colony_abm.config import Recruitment
    from colony_abm.core.model import ColonyModel



class Phase(enum.IntEnum):
    """The order of the events of one instant (smaller first), after SimPy's URGENT and NORMAL."""

    FAILURE = NORMAL + 1
    RECRUIT = enum.auto()
    TICK = enum.auto()
    DELIVERY = enum.auto()
    RESTORE = enum.auto()
    TRICKLE = enum.auto()
    SAMPLE = enum.auto()
    COLLECT = enum.auto()  # a user's mesa.DataCollector, when given (colony_abm.core.datacollection)
    STEP_END = enum.auto()  # after everything of an instant: where ColonyModel.step() stops


FAILURE, RECRUIT, TICK, DELIVERY, RESTORE, TRICKLE, SAMPLE, COLLECT, STEP_END = Phase


class Clock(simpy.Environment):
    """SimPy's environment, with the two ways of scheduling the model needs that SimPy keeps private.

    SimPy's public API schedules an event after a float delay, or succeeds it
    with the NORMAL priority. The model needs an event at an absolute time that
    no float delay reaches from ``now``, and an event triggered with a chosen
    priority; both are written here, the only place the project touches SimPy's
    private attributes (``_queue``, ``_eid``, an event's ``_ok`` and ``_value``;
    :class:`Alarm`'s constructor sets its own two, as ``simpy.Timeout`` does).
    """

    def schedule_at(self, event: Event, priority: int, t: float) -> None:
        """Put ``event`` into the queue at the absolute time ``t`` (as ``schedule`` would at ``now + delay``)."""
        heapq.heappush(self._queue, (t, EventPriority(priority), next(self._eid), event))

    def fire(self, event: Event, priority: Phase) -> None:
        """Trigger ``event`` now, processed after pending events of smaller priority; an event fires once.

        Like SimPy's ``succeed`` (which refuses a second trigger), with the priority chosen.
        """
        if event.triggered:
            raise RuntimeError(f"{event} has already been triggered")
        event._ok = True
        event._value = None
        self.schedule(event, EventPriority(priority))


class Alarm(Event):
    """One process's alarm clock: set it for an instant, wait for it, set it again.

    ``alarm.at(t, priority)`` schedules the alarm so that ``env.now`` becomes
    exactly ``t`` (a plain ``t - now`` delay can be off by one ulp, and from
    some ``now`` no float delay reaches ``t``: then the alarm goes into SimPy's
    queue at ``t`` itself, as ``Environment.schedule`` would put it), so that
    events of one step share one instant and are ordered by priority alone.
    A process that waits for one instant after another (every step's tick,
    trickle and sample) yields the same alarm each time, re-armed once it
    has rung, instead of a new event per step. Only its owner may wait on it.
    """

    def __init__(self, env: Clock) -> None:
        # Event.__init__ inlined, as simpy.Timeout does.
        self.env = env
        self.callbacks = None  # type: ignore[assignment]  # not set: as far as SimPy can tell, processed
        self._ok = True
        self._value = None

    def at(self, t: float, priority: int) -> Alarm:
        """Set the alarm for the absolute time ``t`` with ``priority``; return it, to be yielded."""
        if self.callbacks is not None:
            raise RuntimeError("Alarm.at: the alarm is already set and has not rung yet")
        self.callbacks = []
        env = self.env
        now = env.now
        delay = t - now
        if now + delay != t:
            delay = _exact_delay(now, t)
            if now + delay != t:  # no float delay reaches t from now: SimPy's schedule, with t itself
                env.schedule_at(self, priority, t)
                return self
        env.schedule(self, EventPriority(priority), delay)
        return self


class At(Alarm):
    """A one-off event that fires at the absolute time ``t`` with ``priority`` (see :class:`Alarm`)."""

    def __init__(self, env: Clock, t: float, priority: int) -> None:
        super().__init__(env)
        self.at(t, priority)


def _exact_delay(now: float, t: float) -> float:
    """The delay d >= 0 with now + d == t exactly (or as close as floats allow)."""
    delay = max(t - now, 0.0)
    while now + delay < t:
        delay = math.nextafter(delay, math.inf)
    while delay > 0.0 and now + delay > t:
        delay = math.nextafter(delay, -math.inf)
    return delay


def recruit(model: ColonyModel, event: Recruitment) -> Generator[Event, None, None]:
    """The human takes robots away at the first step at or after ``event.time``."""
    yield At(model.env, model.time_of(model.step_at(event.time)), RECRUIT)
    model.recruit(event)


def recruitment(model: ColonyModel, event: Recruitment) -> At:
    """:func:`recruit` as one event, scheduled now, whose callback recruits (no process, no start event).

    The same instant and priority: SimPy orders the two ways alike (a recruitment's alarm shares its
    instant and priority only with other recruitments', scheduled in the same order either way).
    """
    alarm = At(model.env, model.time_of(model.step_at(event.time)), RECRUIT)
    alarm.callbacks.append(lambda _: model.recruit(event))
    return alarm


def delivery(model: ColonyModel, i: int) -> Event:
    """The arrival of loaded robot i: fired (at DELIVERY) when it reaches the nest, it makes the robot deliver.

    The delivery is the event's callback, run where SimPy processes the
    event, as a process waiting on it would be resumed; no process is made
    per trip. The human taking the robot first clears the callback.
    """
    arrival = Event(model.env)
    arrival.callbacks.append(lambda _: model.deliver(i))
    return arrival


def restore_source(model: ColonyModel, j: int, t: float) -> Generator[Event, None, None]:
    """A picked-up source reappears at the first step at or after ``t``."""
    yield At(model.env, model.time_of(model.step_at(t)), RESTORE)
    model.restore_source(j)
