"""Why a run failed, and what its foraging cost: per-run figures from the events and the energy trace.

Failure attribution: one ``failure_kind`` per run, the first rule that applies.
Every rule reads the run's own time series; its thresholds are the fields of
:class:`Settings` (defaults in brackets).

1. ``survived``: the colony lasted to the horizon;
2. ``pre_removal``: the scenario recruits robots, and the colony failed before
   the first recruitment took anyone;
3. ``capacity``: fewer robots were present at the failure than the capacity
   limit K (:mod:`colony_abm.theory.capacity`; every robot counts when no team
   of at most N robots out-forages the loss): even all of them could not
   out-forage the loss.

Otherwise the *final window* decides: the time the trickle alone takes to
drain the floor E_floor = ``WINDOW_SHARE`` [0.1] x J_max, W = E_floor / loss
(100 s in ``paper``), before the failure: [t_fail - W, t_fail], starting no
earlier than the first recruitment that took someone (0 without one); with
no loss, from there. If it is empty, the instant of the failure. In the window: D deliveries, the trickle's
drain L = loss * length, the robots' movement drain M = D * source energy -
L - (change of the system energy) (a delivery raises the system energy by the
source's energy; the deficits the robots run up lower it), at least 0; the
share of the window with an idle robot present (idle count >= IDLE_ROBOTS =
0.5, so at least one), the mean active count; and the colony's own energy J
held at the failure (= the deficits then).

4. ``own_cost`` (over-drafting): M > L, the robots' movement, not the trickle,
   drained the system, and either deliveries kept coming (D * source energy
   >= L: they would have paid for the trickle alone) or the colony still held
   J >= ``held_share`` [0.1] x J_max at the failure;
5. ``congestion``: at least T_fresh passed from the first take (or 0) to the
   failure (time for a trip from scratch), on average at least min(K_fresh,
   ``crowd_share`` [0.9] x robots present) robots were active in the window
   (enough to hold the colony from scratch, or nearly all there are:
   reachable whenever the robots exist), yet they delivered fewer than
   ``stall_share`` [0.5] of the deliveries they would make at one per T_fresh
   each, of which at least ``min_expected`` [3] were due (fewer are not told
   from chance: none of 3 due has probability 0.05): with the CBF filter,
   robots jammed at the nest's edge;
6. ``coordination``: an idle robot was present for at least ``idle_share``
   [0.8] of the window (idle robots stayed idle while the energy fell
   through the floor);
7. ``capacity``: an idle robot was present for at most ``working_share``
   [0.2] of the window (every present robot was working, and it was not enough);
8. ``unattributed``: none of these (idle robots present for part of the window only).

:func:`sensitivity` counts the kinds again with each threshold moved by a
stated amount, from the evidence columns every run carries (:data:`EVIDENCE`).

The idle and active counts come from the events (every state change is one,
whatever ``recording.every``), so the robot-seconds are exact; the energy
trace is the system energy at every step, kept by the model.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from colony_abm.core.recording import EVENT_KINDS, STATE_NAMES

WINDOW_SHARE = 0.1  # the final window: the trickle's time to drain this share of J_max
IDLE_ROBOTS = 0.5   # an idle robot is present while the idle count is at least this (so at least one)
KINDS = ("survived", "pre_removal", "capacity", "own_cost", "congestion", "coordination", "unattributed")
FAILURES = KINDS[2:]  # the kinds of a failure after the removal
# the per-run evidence the rules read, as summary columns (``descent_`` + name)
EVIDENCE = ("length", "since_origin", "idle_share", "mean_idle", "mean_active", "deliveries", "expected_deliveries",
            "movement_drain", "trickle_drain", "delivered_energy", "held", "capacity", "present", "fresh_limit",
            "trip_time")


@dataclass(frozen=True)
class Settings:
    """The thresholds of the rules (module docstring): shares, and a count of deliveries."""

    idle_share: float = 0.8      # coordination: an idle robot present for at least this share of the window
    working_share: float = 0.2   # capacity: an idle robot present for at most this share
    crowd_share: float = 0.9     # congestion: of the robots present, when K_fresh is more
    stall_share: float = 0.5     # congestion: deliveries below this share of the expected
    held_share: float = 0.1      # own cost: J held at the failure, a share of J_max
    min_expected: float = 3.0    # congestion: judged only where at least this many deliveries were due


SETTINGS = Settings()


_DRAFT, _DELIVER_IDLE, _RECRUIT = (EVENT_KINDS.index(k) for k in ("draft", "deliver_idle", "recruit"))
_IDLE_CODE = STATE_NAMES.index("Idle")
_ACTIVE_DELTA = np.zeros(len(EVENT_KINDS), dtype=np.int64)   # per event kind: change of the active count
_ACTIVE_DELTA[[_DRAFT, _DELIVER_IDLE]] = (1, -1)
_IDLE_DELTA = -_ACTIVE_DELTA                                    # a draft leaves Idle, deliver_idle enters it
_ACTIVE_CODES = [STATE_NAMES.index("Forage"), STATE_NAMES.index("Return")]
# per from-state code: 1 for an active state (a lookup: np.isin sorts its arguments, ten times slower here)
_IS_ACTIVE_STATE = np.isin(np.arange(len(STATE_NAMES)), _ACTIVE_CODES).astype(np.int64)
_DELTAS = np.stack([_IDLE_DELTA, _ACTIVE_DELTA])  # per event kind: the change of the idle, then the active count


@dataclass(frozen=True)
class Counts:
    """Idle and active robots as step functions: the value in [times[i], times[i + 1])."""

    times: np.ndarray
    idle: np.ndarray
    active: np.ndarray

    @cached_property
    def ends(self) -> np.ndarray:
        """Where each value ends: the next time, and infinity after the last."""
        out = np.empty(self.times.size)
        out[:-1], out[-1] = self.times[1:], np.inf
        return out

    def robot_seconds(self, which: str, start: float, end: float) -> float:
        """The integral of ``which`` ("idle" or "active") over [start, end]."""
        values = getattr(self, which)
        left = np.maximum(self.times, start)
        right = np.minimum(self.ends, end)
        # np.maximum(x, 0.0): np.clip(x, 0.0, None)'s values (NaN and -0.0 alike) without its wrappers
        return float((values * np.maximum(right - left, 0.0)).sum())

    def share_idle_present(self, start: float, end: float) -> float:
        """The share of [start, end] with an idle robot present (idle >= IDLE_ROBOTS)."""
        left = np.maximum(self.times, start)
        right = np.minimum(self.ends, end)
        seconds = np.maximum(right - left, 0.0)
        return float(seconds[self.idle >= IDLE_ROBOTS].sum() / (end - start))


def counts(events: pd.DataFrame, robots: int) -> Counts:
    """The idle and active counts over time, from the state-change events (all robots idle at 0)."""
    return counts_of(events["t"].to_numpy(), events["kind"].array.codes, events["from_state"].array.codes, robots)


def counts_of(t: np.ndarray, kind_codes: np.ndarray, from_codes: np.ndarray, robots: int) -> Counts:
    """:func:`counts` from the events' columns: times, kinds' and from-states' categorical codes.

    The counts are integer sums, exact as floats; times, idle and active are the rows of one block.
    """
    kinds = kind_codes.astype(np.intp)
    deltas = _DELTAS[:, kinds]  # the idle row, then the active row
    taken = (kinds == _RECRUIT).nonzero()[0]  # np.flatnonzero of a 1-D array, without its wrapper
    if taken.size:  # a recruit leaves the state it was in
        src = from_codes[taken].astype(np.intp)
        deltas[0, taken] = -(src == _IDLE_CODE).astype(np.int64)
        deltas[1, taken] = -_IS_ACTIVE_STATE[src]
    block = np.empty((3, t.size + 1))
    block[:, 0] = 0.0, robots, 0.0
    block[0, 1:] = t
    np.cumsum(deltas, axis=1, out=block[1:, 1:])
    block[1, 1:] += robots
    return Counts(block[0], block[1], block[2])


@dataclass(frozen=True)
class Evidence:
    """What the rules read of the final window (the module docstring's quantities)."""

    length: float = math.nan             # s (0: the instant of the failure)
    idle_share: float = math.nan         # of the window with an idle robot present
    mean_idle: float = math.nan
    mean_active: float = math.nan
    since_origin: float = math.nan       # s from the first take (or 0) to the failure
    deliveries: float = math.nan         # D
    expected_deliveries: float = math.nan  # mean active x length / T_fresh
    movement_drain: float = math.nan     # M, units
    trickle_drain: float = math.nan      # L, units
    delivered_energy: float = math.nan   # D x source energy
    held: float = math.nan               # J at the failure
    capacity: float = math.nan           # J_max
    present: float = math.nan            # robots present at the failure
    fresh_limit: float = math.nan        # K_fresh (inf: no team holds the colony from scratch)
    trip_time: float = math.nan          # T_fresh


@dataclass(frozen=True)
class Attribution:
    """A run's failure kind and the evidence for it."""

    kind: str
    descent_mean_idle: float  # mean idle robots in the final window (NaN if not reached)
    descent_mean_active: float = math.nan  # mean active robots in that window
    evidence: Evidence = Evidence()

    def columns(self) -> dict[str, float]:
        """``descent_<name>`` for every field of the evidence (the summary's columns)."""
        return {f"descent_{name}": float(getattr(self.evidence, name)) for name in EVIDENCE}


SURVIVED = Attribution("survived", math.nan)  # rule 1's verdict: it reads nothing of the run


def attribute(*, failure_time: float | None, scheduled_removal: bool, first_take: float | None,
              present_at_failure: int, capacity_limit: int, energy: np.ndarray, dt: float,
              floor: float, trip_time: float, states: Counts, enough: float = math.inf,
              deliveries: np.ndarray | None = None, source_energy: float = math.nan, loss: float = math.nan,
              held: float = math.nan, capacity: float = math.nan,
              settings: Settings = SETTINGS) -> Attribution:
    """The failure kind by the rules of the module docstring.

    ``energy`` is the system energy at steps 0, 1, ... up to the failing
    step; ``first_take`` the time of the first recruitment event (None if
    none); ``scheduled_removal`` whether the scenario recruits anyone;
    ``enough`` the active robots that hold the colony from scratch (K_fresh);
    ``floor`` the energy the trickle drains in the final window (E_floor),
    ``trip_time`` a trip from scratch (T_fresh);
    ``deliveries`` the delivery times, ``source_energy`` one source's energy,
    ``loss`` the trickle loss, ``held`` J at the failure and ``capacity``
    J_max (without them the own-cost rule cannot apply).
    """
    if failure_time is None:
        return SURVIVED
    if scheduled_removal and (first_take is None or failure_time < first_take):
        return Attribution("pre_removal", math.nan)
    if present_at_failure < capacity_limit:
        return Attribution("capacity", math.nan)
    start, end = _window(failure_time, first_take, floor, loss)
    origin = first_take if first_take is not None else 0.0
    found = _evidence(start, end, origin, failure_time, energy, dt, states, trip_time,
                      np.asarray([] if deliveries is None else deliveries, dtype=np.float64),
                      source_energy, loss, held, capacity)
    found = dataclasses.replace(found, present=float(present_at_failure), fresh_limit=float(enough),
                                trip_time=float(trip_time))
    return Attribution(classify(found, settings), found.mean_idle, found.mean_active, found)


def _window(failure_time: float, first_take: float | None, floor: float, loss: float) -> tuple[float, float]:
    """[t_fail - floor / loss, t_fail], from the first take on (the whole run from it without a loss)."""
    origin = first_take if first_take is not None else 0.0
    length = floor / loss if loss > 0 else math.inf
    return min(failure_time, max(origin, failure_time - length)), failure_time


def _evidence(start: float, end: float, origin: float, failure_time: float, energy: np.ndarray, dt: float,
              states: Counts, trip_time: float, deliveries: np.ndarray, source_energy: float, loss: float, held: float,
              capacity: float) -> Evidence:
    length = end - start
    if length <= 0.0:  # the instant of the failure
        at = np.searchsorted(states.times, failure_time, side="right") - 1
        idle, active = float(states.idle[at]), float(states.active[at])
        share = 1.0 if idle >= IDLE_ROBOTS else 0.0
    else:
        idle = states.robot_seconds("idle", start, end) / length
        active = states.robot_seconds("active", start, end) / length
        share = states.share_idle_present(start, end)
    count = float(np.count_nonzero((deliveries > start) & (deliveries <= end)))
    last = len(energy) - 1
    change = float(energy[min(last, round(end / dt))] - energy[min(last, round(start / dt))])
    delivered, trickle = count * source_energy, loss * length
    expected = active * length / trip_time if trip_time > 0 and math.isfinite(trip_time) else math.nan
    return Evidence(length=length, since_origin=failure_time - origin, idle_share=share, mean_idle=idle,
                    mean_active=active, deliveries=count, expected_deliveries=expected,
                    movement_drain=max(0.0, delivered - trickle - change), trickle_drain=trickle,
                    delivered_energy=delivered, held=held, capacity=capacity)


def classify(found: Evidence, settings: Settings = SETTINGS) -> str:
    """The kind of a failure after the removal with K robots present, rules 4 to 8, from its evidence."""
    held = found.held >= settings.held_share * found.capacity
    if found.movement_drain > found.trickle_drain and (found.delivered_energy >= found.trickle_drain or held):
        return "own_cost"
    needed = min(found.fresh_limit, settings.crowd_share * found.present)
    due = found.expected_deliveries >= settings.min_expected
    stalled = due and found.deliveries < settings.stall_share * found.expected_deliveries
    if found.mean_active >= needed and found.since_origin >= found.trip_time and stalled:
        return "congestion"
    if found.idle_share >= settings.idle_share:
        return "coordination"
    if found.idle_share <= settings.working_share:
        return "capacity"
    return "unattributed"


def effort_per_energy(robot_energy_spent: float, energy_delivered: float) -> float:
    """Robot energy spent per unit of energy delivered (NaN if nothing was delivered)."""
    return robot_energy_spent / energy_delivered if energy_delivered > 0 else math.nan


SENSITIVITY_STEP = 0.1   # each share moved by this much, down and up
SENSITIVITY_COUNT = 1.0  # and min_expected by this many deliveries


def reclassify(summary: pd.DataFrame, settings: Settings = SETTINGS) -> pd.Series:
    """Each run's ``failure_kind`` again under ``settings``, from its ``descent_*`` evidence columns.

    Runs without evidence (survived, pre_removal, capacity by count) keep their kind.
    """
    kinds = summary["failure_kind"].astype(str).to_numpy(dtype=object)
    judged = summary["descent_length"].notna().to_numpy() if "descent_length" in summary \
        else np.zeros(len(summary), dtype=bool)
    evidence = {name: summary[f"descent_{name}"].to_numpy(dtype=np.float64)[judged] for name in EVIDENCE}
    kinds[judged] = classify_all(evidence, settings)
    return pd.Series(kinds, index=summary.index, name="failure_kind").astype(str)


def classify_all(found: dict[str, np.ndarray], settings: Settings = SETTINGS) -> np.ndarray:
    """:func:`classify` of many failures at once, ``found`` the columns of their evidence (:data:`EVIDENCE`):
    the same kinds, the same comparisons on the same floats (Python's ``min``: the first unless the second
    is smaller)."""
    held = found["held"] >= settings.held_share * found["capacity"]
    own_cost = (found["movement_drain"] > found["trickle_drain"]) & (
        (found["delivered_energy"] >= found["trickle_drain"]) | held)
    crowd = settings.crowd_share * found["present"]
    needed = np.where(crowd < found["fresh_limit"], crowd, found["fresh_limit"])
    due = found["expected_deliveries"] >= settings.min_expected
    stalled = due & (found["deliveries"] < settings.stall_share * found["expected_deliveries"])
    congestion = (found["mean_active"] >= needed) & (found["since_origin"] >= found["trip_time"]) & stalled
    coordination = found["idle_share"] >= settings.idle_share
    capacity = found["idle_share"] <= settings.working_share
    return np.select([own_cost, congestion, coordination, capacity],
                     np.array(["own_cost", "congestion", "coordination", "capacity"], dtype=object),
                     np.array("unattributed", dtype=object))


def sensitivity(summary: pd.DataFrame, step: float = SENSITIVITY_STEP,
                count: float = SENSITIVITY_COUNT) -> pd.DataFrame:
    """Counts per kind at the default thresholds and with each one moved down and up.

    Shares by ``step`` (clipped to [0, 1]), ``min_expected`` by ``count``.
    One row per setting: ``threshold`` (``default`` or ``name -step`` / ``name +step``),
    ``value``, then the count of each kind of :data:`KINDS`.
    """
    rows = [("default", math.nan, SETTINGS)]
    for field in dataclasses.fields(Settings):
        base = getattr(SETTINGS, field.name)
        move = count if field.name == "min_expected" else step
        for sign in (-1, 1):
            value = base + sign * move if field.name == "min_expected" else min(1.0, max(0.0, base + sign * step))
            rows.append((f"{field.name} {'+' if sign > 0 else '-'}{move:g}", value,
                         dataclasses.replace(SETTINGS, **{field.name: value})))
    out = []
    for label, value, settings in rows:
        counts = reclassify(summary, settings).value_counts()
        out.append({"threshold": label, "value": value, **{k: int(counts.get(k, 0)) for k in KINDS}})
    return pd.DataFrame(out)
