"""Why a run failed, and what its foraging cost: per-run figures from the events and the energy trace.

Failure attribution (one ``failure_kind`` per run, the first rule that applies):

1. ``survived``: the colony lasted to the horizon;
2. ``pre_removal``: the scenario recruits robots, and the colony failed before
   the first recruitment took anyone;
3. ``capacity``: fewer robots were present at the failure than the capacity
   limit K (:func:`colony_abm.theory.regimes.capacity_limit`): even all of them
   could not out-forage the loss;
4. otherwise the *final descent* decides. Its floor is the energy that lasts
   one trip from scratch at the trickle loss, E_floor = loss * T_fresh (so
   theta_late = 1 - E_floor / J_max); t_floor is the last step at which the
   system energy was at or above E_floor (it stayed below until the
   failure), and the window is the T_fresh before t_floor, from the first
   recruitment that took someone on (from 0 without one). If it is shorter
   than one step, the window is from that recruitment (or 0) to the failure.
   ``congestion`` if on average at least K_fresh robots were active in the
   window (:attr:`colony_abm.theory.regimes.Capacity.fresh_limit`: enough to hold the
   colony even when every trip starts from scratch), so the robots were
   there but their deliveries stalled: with the CBF filter, a deadlock of
   robots leaving and entering the nest; else ``coordination`` if on average
   at least ``IDLE_ROBOTS`` = 0.5 robots were idle in the window (idle robots
   stayed idle while the energy fell through the floor), else ``capacity``
   (every present robot was active).

The idle and active counts come from the events (every state change is one,
whatever ``recording.every``), so the robot-seconds are exact; the energy
trace is the system energy at every step, kept by the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from colony_abm.core.recording import EVENT_KINDS, STATE_NAMES

IDLE_ROBOTS = 0.5
KINDS = ("survived", "pre_removal", "capacity", "congestion", "coordination")
FAILURES = KINDS[2:]  # the kinds of a failure after the removal

_DRAFT, _DELIVER_IDLE, _RECRUIT = (EVENT_KINDS.index(k) for k in ("draft", "deliver_idle", "recruit"))
_IDLE_CODE = STATE_NAMES.index("Idle")
_ACTIVE_DELTA = np.zeros(len(EVENT_KINDS), dtype=np.int64)   # per event kind: change of the active count
_ACTIVE_DELTA[[_DRAFT, _DELIVER_IDLE]] = (1, -1)
_IDLE_DELTA = -_ACTIVE_DELTA                                    # a draft leaves Idle, deliver_idle enters it
_ACTIVE_CODES = [STATE_NAMES.index("Forage"), STATE_NAMES.index("Return")]


@dataclass(frozen=True)
class Counts:
    """Idle and active robots as step functions: the value in [times[i], times[i + 1])."""

    times: np.ndarray
    idle: np.ndarray
    active: np.ndarray

    def robot_seconds(self, which: str, start: float, end: float) -> float:
        """The integral of ``which`` ("idle" or "active") over [start, end]."""
        values = getattr(self, which)
        left = np.maximum(self.times, start)
        right = np.minimum(np.r_[self.times[1:], np.inf], end)
        return float(np.sum(values * np.clip(right - left, 0.0, None)))


def counts(events: pd.DataFrame, robots: int) -> Counts:
    """The idle and active counts over time, from the state-change events (all robots idle at 0)."""
    kinds = events["kind"].array.codes.astype(np.intp)
    d_active, d_idle = _ACTIVE_DELTA[kinds], _IDLE_DELTA[kinds]
    taken = np.flatnonzero(kinds == _RECRUIT)
    if taken.size:  # a recruit leaves the state it was in
        src = events["from_state"].array.codes[taken]
        d_active[taken] = -np.isin(src, _ACTIVE_CODES).astype(np.int64)
        d_idle[taken] = -(src == _IDLE_CODE).astype(np.int64)
    t = events["t"].to_numpy()
    return Counts(np.r_[0.0, t], np.r_[robots, robots + np.cumsum(d_idle)].astype(np.float64),
                  np.r_[0, np.cumsum(d_active)].astype(np.float64))


@dataclass(frozen=True)
class Attribution:
    """A run's failure kind and the evidence for it."""

    kind: str
    descent_mean_idle: float  # mean idle robots in the final descent window (NaN if not reached)
    descent_mean_active: float = math.nan  # mean active robots in that window


def attribute(*, failure_time: float | None, scheduled_removal: bool, first_take: float | None,
              present_at_failure: int, capacity_limit: int, energy: np.ndarray, dt: float,
              floor: float, trip_time: float, states: Counts, enough: float = math.inf) -> Attribution:
    """The failure kind by the rules of the module docstring.

    ``energy`` is the system energy at steps 0, 1, ... up to the failing
    step; ``first_take`` the time of the first recruitment event (None if
    none); ``scheduled_removal`` whether the scenario recruits anyone;
    ``enough`` the active robots that hold the colony from scratch (K_fresh).
    """
    if failure_time is None:
        return Attribution("survived", math.nan)
    if scheduled_removal and (first_take is None or failure_time < first_take):
        return Attribution("pre_removal", math.nan)
    if present_at_failure < capacity_limit:
        return Attribution("capacity", math.nan)
    origin = first_take if first_take is not None else 0.0
    above = np.flatnonzero(energy >= floor)
    t_floor = float(above[-1]) * dt if above.size else 0.0
    start, end = max(t_floor - trip_time, origin), t_floor
    if end - start < dt:
        start, end = origin, failure_time
    if end - start <= 0.0:
        at = np.searchsorted(states.times, failure_time, side="right") - 1
        idle, active = float(states.idle[at]), float(states.active[at])
    else:
        idle = states.robot_seconds("idle", start, end) / (end - start)
        active = states.robot_seconds("active", start, end) / (end - start)
    if active >= enough:
        return Attribution("congestion", idle, active)
    return Attribution("coordination" if idle >= IDLE_ROBOTS else "capacity", idle, active)


def effort_per_energy(robot_energy_spent: float, energy_delivered: float) -> float:
    """Robot energy spent per unit of energy delivered (NaN if nothing was delivered)."""
    return robot_energy_spent / energy_delivered if energy_delivered > 0 else math.nan
