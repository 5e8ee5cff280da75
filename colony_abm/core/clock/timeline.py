"""The steps of a run as one SimPy process: compiled stretches between the instants that matter.

SimPy owns the clock. The process wakes at a step's TICK, lets the compiled
kernel (:mod:`colony_abm.core.clock.advance`) take every step up to the next
thing that happens, moves the clock to that step, and runs the rest of the
step in Python through the model, phase by phase, as SimPy orders them
(:mod:`colony_abm.core.clock.processes`): the drafts, pick-ups and arrivals of
its tick (deliveries fire at DELIVERY), then its TRICKLE and its SAMPLE.
Every event goes through the model and its event log, as before; only the
steps in which nothing happens are never seen by Python. The clock reaches
the step the kernel stopped at through the tick's alarm, as every instant
does (SimPy's public API only). A step the kernel stops at is never partly
replayed: each phase is done once, by one side.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colony_abm.core.clock import advance
from colony_abm.core.clock.advance import Kernel
from colony_abm.core.clock.processes import SAMPLE, TICK, TRICKLE, Alarm, recruitment

if TYPE_CHECKING:
    from collections.abc import Generator

    from simpy.events import Event

    from colony_abm.core.model import ColonyModel


def steps(model: ColonyModel) -> Generator[Event, None, None]:
    """Every step of the run: the row at t = 0, then ticks, trickles and rows to the horizon (or the failure)."""
    env, kernel, alarm, dt = model.env, Kernel(model), Alarm(model.env), model.dt
    yield alarm.at(0.0, SAMPLE)
    model.sample(0)
    if model.n_steps < 2:
        return
    k, phase, held = 1, advance.START, False
    pending: list[tuple[int, complex | None]] = []  # drafts Python decided, made after the move
    yield alarm.at(dt, TICK)
    while True:
        s, why = kernel.run(k, phase, held, env.peek())
        if why == advance.DONE:
            if s >= model.n_steps:
                return
            k, phase, held = s, advance.START, False
            yield alarm.at(s * dt, TICK)  # s * dt: model.time_of(s), inlined
            continue
        if why == advance.TRICKLED:  # the trickle loss of step s made the colony fail
            yield alarm.at(s * dt, TRICKLE)
            model.check_failure()
            return
        if s != k:
            yield alarm.at(s * dt, TICK)
        k = s
        if why == advance.DECIDE:  # Python decides at step s; the kernel then moves it
            drafts = kernel.drafts() if kernel.decides else model.decide()
            if model.failure_time is not None:  # a task failed at the step's start (the survey's floor)
                return
            if drafts and not model.draft_later:
                model.draft(drafts)
                drafts = []
            pending, phase, held = drafts, advance.MOVE, bool(drafts)
            continue
        model.after_move(pending if held else kernel.drafts() if kernel.drafted_any else [])  # TICKED
        held = False
        if s in model.snapshot_steps:  # its row (and the snapshot) through Python
            yield alarm.at(s * dt, TRICKLE)
            model.trickle()
            yield alarm.at(s * dt, SAMPLE)
            model.sample(s)
            k, phase = s + 1, advance.START
            if k >= model.n_steps:
                return
            yield alarm.at(k * dt, TICK)
            continue
        if env.peek() <= env.now:  # deliveries (or the failure) at this instant come before the trickle
            yield alarm.at(s * dt, TRICKLE)
        phase = advance.TRICKLE


def start(model: ColonyModel) -> None:
    """Register every process of a run with the model's environment: the steps, and each recruitment's event."""
    model.env.process(steps(model))
    for event in model.recruitments:
        recruitment(model, event)
