"""A colony's record as the decisions its robots made: who could start foraging, seeing what, and who did.

One row per decision: an idle robot at a step, or a delivering robot re-deciding. Each row holds
what the deciding robot knew (``theta``, ``n``: the *other* robots active, ``n_present``) and
whether it started (``drafted``). Rows come from a run folder (``timeseries.parquet`` and
``events.parquet``, rebuilt step by step, rules below) or from a CSV table (:func:`from_table`).

Rules for a run folder (``recording.every = 1``; the model's order within a step, docs/running.md):

- step s's idle robots decide after that step's recruitment, on the state the row of step s - 1
  left: theta(s) = theta[s-1] - (deficits the recruited robots carried) / capacity,
  n(s) = n_active[s-1] minus the active robots recruited; the deciders are the robots idle then
  (each robot's state followed through the events: Idle from a ``deliver_idle`` until a
  ``draft`` or a ``recruit``), ``drafted`` if it has a ``draft`` event at t_s;
- a delivery at step s re-decides (``robots.after_delivery = "redecide"``) with the step's start
  signal (``timing.redecision = "step_start"``): theta(s), n(s) - 1 others (n(s) with the
  ``double_count`` slip); ``drafted`` = ``deliver_forage``. With ``after_delivery = "idle"`` no
  delivery decides. With ``redecision = "after_delivery"`` the signal after each delivery is not in
  the record, so those re-decisions are left out (the stated rule; :attr:`Observations.notes`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from colony_abm.errors import ColonyError

IDLE_DECISION, REDECISION = 0, 1
KIND_NAMES = ("idle", "redecision")
TABLE_STEP_COLUMNS = ("t", "theta", "n_active", "n_idle", "drafts")  # one row per step (a group of robots)
TABLE_ROBOT_COLUMNS = ("t", "theta", "n_active", "n_present", "robot", "drafted")  # one row per robot


class FitInputError(ColonyError, ValueError):
    """A record or table the fit can not use (one line naming what is wrong)."""


@dataclass(frozen=True)
class Observations:
    """Decisions, one row each: a group of ``deciders`` robots that saw the same, of whom ``drafts`` started.

    ``robot`` is each row's robot (a single decider) or -1 (a group of several, from a per-step
    table); ``record`` which record a row comes from (pooled runs); ``noise`` the observation
    noise (theta, n) the robots' views had, as the record's scenario says (0 for a table).
    """

    t: np.ndarray
    theta: np.ndarray
    n: np.ndarray
    n_present: np.ndarray
    deciders: np.ndarray
    drafts: np.ndarray
    kind: np.ndarray
    robot: np.ndarray
    record: np.ndarray
    noise: tuple[float, float] = (0.0, 0.0)
    notes: tuple[str, ...] = ()
    sources: tuple[str, ...] = field(default=())

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def per_robot(self) -> bool:
        """Whether every row is one identified robot (what the thresholds' likelihood needs)."""
        return bool(self.robot.size) and bool(np.all(self.robot >= 0))

    def frame(self) -> pd.DataFrame:
        """The rows as the per-robot CSV table (:data:`TABLE_ROBOT_COLUMNS` and ``kind``, ``record``)."""
        return pd.DataFrame({"t": self.t, "theta": self.theta, "n_active": self.n, "n_present": self.n_present,
                             "robot": self.robot, "drafted": self.drafts, "kind": np.array(KIND_NAMES)[self.kind],
                             "record": self.record})


def pooled(records: list[Observations]) -> Observations:
    """Several records as one: their decisions side by side (likelihoods add), robots kept apart."""
    if not records:
        raise FitInputError("fit: no record given")
    noises = {r.noise for r in records}
    if len(noises) > 1:
        raise FitInputError(f"fit: the records' observation noises differ ({sorted(noises)}); fit them apart")
    robot_offset, parts = 0, []
    for k, r in enumerate(records):
        robots = np.where(r.robot >= 0, r.robot + robot_offset, -1)
        robot_offset += int(r.robot.max()) + 1 if r.robot.size else 0
        parts.append((r, robots, np.full(len(r), k)))
    cat = np.concatenate
    out = Observations(
        cat([r.t for r, _, _ in parts]), cat([r.theta for r, _, _ in parts]), cat([r.n for r, _, _ in parts]),
        cat([r.n_present for r, _, _ in parts]), cat([r.deciders for r, _, _ in parts]),
        cat([r.drafts for r, _, _ in parts]), cat([r.kind for r, _, _ in parts]), cat([p[1] for p in parts]),
        cat([p[2] for p in parts]), records[0].noise,
        tuple(dict.fromkeys(n for r in records for n in r.notes)), tuple(s for r in records for s in r.sources))
    return checked(out)


def checked(obs: Observations) -> Observations:
    """``obs`` if something can be fitted to it; else :class:`FitInputError` (empty, or no idle robot ever)."""
    if len(obs) == 0:
        raise FitInputError("fit: the record is empty (no decision to fit)")
    if int(obs.deciders.sum()) == 0:
        raise FitInputError("fit: no idle robot ever decided in the record (nothing to fit)")
    return obs


def load(path: str | Path) -> Observations:
    """A run folder (timeseries.parquet, events.parquet, run.json) or a CSV table, as decisions."""
    p = Path(path)
    if p.is_dir():
        return from_run_folder(p)
    if p.suffix.lower() == ".csv" and p.is_file():
        return from_table(p)
    raise FitInputError(f"fit: {p}: not a run folder nor a .csv table")


def from_run_folder(folder: Path) -> Observations:
    """The decisions of the run written in ``folder`` (see the module docstring for the rules)."""
    for name in ("timeseries.parquet", "events.parquet", "run.json"):
        if not (folder / name).is_file():
            raise FitInputError(f"fit: {folder}: no {name} (a run folder holds timeseries, events and run.json)")
    try:
        info = json.loads((folder / "run.json").read_text())
        timeseries = pd.read_parquet(folder / "timeseries.parquet")
        events = pd.read_parquet(folder / "events.parquet")
    except (OSError, ValueError) as exc:
        raise FitInputError(f"fit: {folder}: unreadable record ({' '.join(str(exc).split())[:120]})") from None
    return checked(from_frames(timeseries, events, info.get("scenario", {}), str(folder)))


def from_frames(timeseries: pd.DataFrame, events: pd.DataFrame, scenario: dict, source: str = "run") -> Observations:
    """The decisions of one run from its two tables and its resolved scenario (a dict, as run.json holds it)."""
    notes = _scenario_notes(scenario, source)
    if len(timeseries) < 2:
        raise FitInputError(f"fit: {source}: the record is empty (fewer than two timeseries rows)")
    if "n_survey" in timeseries.columns or events["kind"].astype(str).isin(["survey_start", "survey_end"]).any():
        raise FitInputError(f"fit: {source}: a colony of several tasks; the fit takes single-task records")
    capacity = float(scenario.get("energy", {}).get("capacity", 100.0))
    t = timeseries["t"].to_numpy(np.float64)
    steps = len(t) - 1  # decisions at steps 1 .. len - 1
    kind = events["kind"].astype(str).to_numpy()
    ev_t = events["t"].to_numpy(np.float64)
    ev_robot = events["robot"].to_numpy(np.int64)
    ev_from = events["from_state"].astype(str).to_numpy()
    ev_step = _steps_of(ev_t, t, source)
    robots = int(scenario.get("robots", {}).get("count", 0)) or int(timeseries["n_present"].iloc[0])

    recruited = kind == "recruit"
    carried = np.bincount(ev_step[recruited], weights=events["amount"].to_numpy(np.float64)[recruited],
                          minlength=steps + 1)
    active_gone = np.bincount(ev_step[recruited & np.isin(ev_from, ["Forage", "Return"])], minlength=steps + 1)
    idle_gone = np.bincount(ev_step[recruited & (ev_from == "Idle")], minlength=steps + 1)
    theta_s = timeseries["theta"].to_numpy(np.float64)[:-1] - carried[1:] / capacity
    n_s = timeseries["n_active"].to_numpy(np.int64)[:-1] - active_gone[1:]
    idle_s = timeseries["n_idle"].to_numpy(np.int64)[:-1] - idle_gone[1:]
    present_s = n_s + idle_s

    step, robot, drafted = _idle_decisions(kind, ev_step, ev_robot, robots, steps)
    counted = np.bincount(step, minlength=steps + 1)[1:]
    if not np.array_equal(counted, idle_s):
        worst = int(np.flatnonzero(counted != idle_s)[0]) + 1
        raise FitInputError(f"fit: {source}: the events and the timeseries disagree at t = {t[worst]:g} "
                            f"({counted[worst - 1]} robots idle by the events, {idle_s[worst - 1]} by the row)")
    rows = [(step, robot, drafted, np.zeros(step.size), IDLE_DECISION)]
    redecide, redecision_notes = _redecisions(scenario, kind, ev_step)
    notes += redecision_notes
    if redecide.any():
        others = -1.0 + (1.0 if scenario.get("slips", {}).get("double_count", False) else 0.0)
        rows.append((ev_step[redecide], ev_robot[redecide], (kind[redecide] == "deliver_forage").astype(np.int64),
                     np.full(int(redecide.sum()), others), REDECISION))
    at = np.concatenate([r[0] for r in rows]) - 1  # index into the step arrays (step s -> s - 1)
    order = np.lexsort((np.concatenate([r[1] for r in rows]), at))
    obs = Observations(
        t=t[at + 1][order], theta=theta_s[at][order],
        n=(n_s[at] + np.concatenate([r[3] for r in rows]))[order].astype(np.float64),
        n_present=present_s[at][order], deciders=np.ones(at.size, dtype=np.int64)[order],
        drafts=np.concatenate([r[2] for r in rows])[order].astype(np.int64),
        kind=np.concatenate([np.full(r[0].size, r[4]) for r in rows])[order].astype(np.int64),
        robot=np.concatenate([r[1] for r in rows])[order], record=np.zeros(at.size, dtype=np.int64),
        noise=_noise(scenario), notes=notes, sources=(source,))
    return obs


def _steps_of(ev_t: np.ndarray, t: np.ndarray, source: str) -> np.ndarray:
    """The timeseries row of each event's instant (every step's row is kept)."""
    at = np.clip(np.searchsorted(t, ev_t - 1e-9), 0, len(t) - 1)
    off = np.abs(t[at] - ev_t) > 1e-6
    if off.any():
        raise FitInputError(f"fit: {source}: an event at t = {ev_t[off][0]:g} has no timeseries row "
                            "(the fit needs every step's row: recording.every = 1)")
    return at


def _idle_decisions(kind: np.ndarray, ev_step: np.ndarray, ev_robot: np.ndarray, robots: int,
                    steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(step, robot, drafted) for every idle robot at every decision step 1..steps, from its idle spells.

    Every robot starts Idle; a spell that begins with a ``deliver_idle`` at step a decides from
    step a + 1; it ends at a ``draft`` (that step decided, drafted) or a ``recruit`` (that step
    not: the human came first) at step b, or at the record's end.
    """
    start = np.ones(robots, dtype=np.int64)  # the step from which robot i decides, while Idle
    idle = np.ones(robots, dtype=bool)
    spells: list[tuple[int, int, int, int]] = []  # robot, first step, last step, drafted at the last
    for k, step, i in zip(kind.tolist(), ev_step.tolist(), ev_robot.tolist(), strict=True):
        if i < 0:
            continue
        if k == "deliver_idle":
            idle[i], start[i] = True, step + 1
        elif k in ("draft", "recruit") and idle[i]:
            idle[i] = False
            last = step if k == "draft" else step - 1
            if last >= start[i]:
                spells.append((i, int(start[i]), last, int(k == "draft")))
    spells += [(i, int(start[i]), steps, 0) for i in range(robots) if idle[i] and start[i] <= steps]
    if not spells:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    who, first, last, drafted_last = (np.array(c, dtype=np.int64) for c in zip(*spells, strict=True))
    length = last - first + 1
    within = np.arange(int(length.sum())) - np.repeat(np.cumsum(length) - length, length)
    step = np.repeat(first, length) + within
    drafted = np.zeros(step.size, dtype=np.int64)
    drafted[np.cumsum(length) - 1] = drafted_last
    return step, np.repeat(who, length), drafted


def _redecisions(scenario: dict, kind: np.ndarray, ev_step: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
    """Which events are post-delivery decisions the fit counts, and the note when some are left out."""
    delivered = np.isin(kind, ["deliver_forage", "deliver_idle"])
    after = scenario.get("robots", {}).get("after_delivery", "redecide")
    mechanism = scenario.get("mechanism", {}).get("name", "")
    if after == "idle" or mechanism == "centralised":
        return np.zeros(kind.size, dtype=bool), ()
    if scenario.get("timing", {}).get("redecision", "step_start") != "step_start":
        note = ("post-delivery re-decisions left out: with timing.redecision = after_delivery the signal "
                "each delivering robot saw is not in the record")
        return np.zeros(kind.size, dtype=bool), (note,) if delivered.any() else ()
    return delivered & (ev_step >= 1), ()


def _noise(scenario: dict) -> tuple[float, float]:
    obs = scenario.get("observation", {})
    return float(obs.get("theta_noise", 0.0)), float(obs.get("n_noise", 0.0))


def _scenario_notes(scenario: dict, source: str) -> tuple[str, ...]:
    """What the record does not hold that robots knew, and the approximation the fit makes for it."""
    every = int(scenario.get("recording", {}).get("every", 1))
    if every != 1:
        raise FitInputError(f"fit: {source}: recording.every = {every}; the fit needs every step's row (every = 1)")
    notes = []
    info = scenario.get("information", {}).get("model", "broadcast")
    if info != "broadcast":
        notes.append(f"information.model = {info}: each robot's belief is not in the record; the fit takes the "
                     "broadcast truth as what every robot knew (an approximation)")
    robots = scenario.get("robots", {})
    if robots.get("costs") or float(robots.get("cost_spread", 0.0) or 0.0) > 0:
        notes.append("robots' own costs differ: the fit takes one cost for all (an approximation)")
    noise = _noise(scenario)
    if any(x > 0 for x in noise):
        notes.append(f"observation noise (theta {noise[0]:g}, n {noise[1]:g}) integrated out on normal "
                     "quantiles, per robot and step; the thresholds' likelihood ignores it")
    return tuple(notes)


def from_table(path: Path) -> Observations:
    """A CSV table of decisions: per step (t, theta, n_active, n_idle, drafts[, n_present]) or per robot.

    Per robot: t, theta, n_active (the others active), n_present, robot, drafted (0 or 1). Counts
    must be whole, non-negative and present; drafts <= n_idle; theta finite.
    """
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise FitInputError(f"fit: {path}: unreadable CSV ({' '.join(str(exc).split())[:120]})") from None
    source = str(path)
    if table.empty:
        raise FitInputError(f"fit: {source}: the table is empty (no decision to fit)")
    per_robot = "robot" in table.columns
    needed = TABLE_ROBOT_COLUMNS if per_robot else TABLE_STEP_COLUMNS
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise FitInputError(f"fit: {source}: missing column {missing[0]!r} (a table needs {', '.join(needed)})")
    counts = ["n_active", "n_present", "robot", "drafted"] if per_robot else ["n_active", "n_idle", "drafts"]
    if not per_robot and "n_present" in table.columns:
        counts.append("n_present")
    for name in ["t", "theta", *counts]:
        values = pd.to_numeric(table[name], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.to_numpy(np.float64))
        if bad.any():
            raise FitInputError(f"fit: {source}: column {name!r} has a missing or non-numeric value "
                                f"(row {int(np.flatnonzero(bad.to_numpy())[0]) + 2})")
        table[name] = values
    for name in counts:
        v = table[name].to_numpy(np.float64)
        if (v < 0).any() or (v != np.round(v)).any():
            row = int(np.flatnonzero((v < 0) | (v != np.round(v)))[0]) + 2
            raise FitInputError(f"fit: {source}: column {name!r} must hold whole counts >= 0, got {v[row - 2]:g} "
                                f"(row {row})")
    if per_robot:
        return checked(_robot_rows(table, source))
    return checked(_step_rows(table, source))


def _step_rows(table: pd.DataFrame, source: str) -> Observations:
    n, idle, drafts = (table[c].to_numpy(np.int64) for c in ("n_active", "n_idle", "drafts"))
    present = table["n_present"].to_numpy(np.int64) if "n_present" in table.columns else n + idle
    _check_rows(drafts > idle, "drafts", "more drafts than idle robots", source)
    _check_rows(present < n + idle, "n_present", "fewer robots present than active and idle", source)
    size = len(table)
    return Observations(table["t"].to_numpy(np.float64), table["theta"].to_numpy(np.float64), n.astype(np.float64),
                        present, idle, drafts, np.zeros(size, dtype=np.int64), np.full(size, -1, dtype=np.int64),
                        np.zeros(size, dtype=np.int64), sources=(source,))


def _robot_rows(table: pd.DataFrame, source: str) -> Observations:
    n, present, drafted = (table[c].to_numpy(np.int64) for c in ("n_active", "n_present", "drafted"))
    _check_rows(drafted > 1, "drafted", "must be 0 or 1", source)
    _check_rows(present < n + 1, "n_present", "fewer robots present than the active ones and the decider", source)
    kinds = table["kind"].astype(str).to_numpy() if "kind" in table.columns else np.full(len(table), "idle")
    _check_rows(~np.isin(kinds, KIND_NAMES), "kind", f"must be one of {', '.join(KIND_NAMES)}", source)
    size = len(table)
    return Observations(table["t"].to_numpy(np.float64), table["theta"].to_numpy(np.float64), n.astype(np.float64),
                        present, np.ones(size, dtype=np.int64), drafted,
                        (kinds == KIND_NAMES[REDECISION]).astype(np.int64), table["robot"].to_numpy(np.int64),
                        np.zeros(size, dtype=np.int64), sources=(source,))


def _check_rows(bad: np.ndarray, column: str, what: str, source: str) -> None:
    if bad.any():
        raise FitInputError(f"fit: {source}: column {column!r}: {what} (row {int(np.flatnonzero(bad)[0]) + 2})")

