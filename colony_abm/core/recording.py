"""Typed records of a run: one timeseries row per step, one event row per event.

The timeseries is preallocated column arrays (its cost does not grow with
the run beyond the rows kept); events are appended as tuples of a fixed
shape and become a tidy DataFrame at the end.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from colony_abm.core.world.energy import urgency
from colony_abm.core.world.switching import State

TIMESERIES_COLUMNS = (
    "t", "colony_energy", "robot_deficit", "system_energy", "theta", "n_present",
    "n_active", "n_idle", "n_forage", "n_return", "n_star", "p",
)
# What a step writes; the other columns follow from these (see Recorder.frame).
RECORDED_COLUMNS = ("t", "colony_energy", "robot_deficit", "n_idle", "n_forage", "n_return", "p")
_INT_COLUMNS = {"n_present", "n_active", "n_idle", "n_forage", "n_return"}
_FORAGE, _RETURN = RECORDED_COLUMNS.index("n_forage"), RECORDED_COLUMNS.index("n_return")
# the timeseries' two blocks: where its float columns and its int32 columns go
_INT_PLACES = np.array([j for j, name in enumerate(TIMESERIES_COLUMNS) if name in _INT_COLUMNS])
_FLOAT_PLACES = np.array([j for j, name in enumerate(TIMESERIES_COLUMNS) if name not in _INT_COLUMNS])

EVENT_KINDS = ("draft", "pickup", "deliver_idle", "deliver_forage", "delivery",
               "recruit", "failure", "message_lost", "survey_start", "survey_end")
STATE_NAMES = [s.label for s in State] + ["-"]
_KIND_CODE = {kind: code for code, kind in enumerate(EVENT_KINDS)}


# the events table's blocks: t and amount, robot, then one categorical each (kind, from_state, to_state)
_EVENT_FLOATS, _EVENT_ROBOT, _EVENT_KIND, _EVENT_FROM, _EVENT_TO = (
    np.array(places) for places in ([0, 5], [1], [2], [3], [4]))
_EVENT_NAMES = ["t", "robot", "kind", "from_state", "to_state", "amount"]


class _Frames(NamedTuple):
    """What the tables are built with: pandas' block constructor, the categoricals' dtypes, the column indexes."""

    from_blocks: Callable[..., Any]
    kind: Any  # a categorical made with a ready dtype skips validating its categories
    state: Any
    columns: Any  # the timeseries' (TIMESERIES_COLUMNS)
    events: Any  # the events' (_EVENT_NAMES)


@functools.cache
def _frames() -> _Frames:
    """The pandas parts of the tables, built at the first table: a run that builds none never loads pandas
    (a batch's forkserver defers it, colony_abm.batch.preload)."""
    from pandas.api.internals import create_dataframe_from_blocks

    return _Frames(create_dataframe_from_blocks, pd.CategoricalDtype(EVENT_KINDS), pd.CategoricalDtype(STATE_NAMES),
                   pd.Index(TIMESERIES_COLUMNS), pd.Index(_EVENT_NAMES))


def nans(size: int) -> np.ndarray:
    """``np.full(size, np.nan)``, without its Python wrapper."""
    out = np.empty(size)
    out.fill(np.nan)
    return out


class Event(NamedTuple):
    """One row of ``events.parquet``."""

    t: float
    robot: int
    kind: str
    from_state: int
    to_state: int
    amount: float


class EventColumns(NamedTuple):
    """The events as arrays, row for row: kinds as codes of EVENT_KINDS, states of STATE_NAMES ('-': the last)."""

    t: np.ndarray
    robot: np.ndarray
    kind: np.ndarray
    from_state: np.ndarray
    to_state: np.ndarray
    amount: np.ndarray


class EventLog:
    """Events in the order they happened: rows appended one by one (:meth:`event`), or as blocks (:meth:`extend`).

    A block is what the compiled kernel made (colony_abm.core.clock.advance): float rows of (t, robot,
    kind as a code of EVENT_KINDS, from state, to state, amount), -1 for no state, the same values
    :meth:`event` would have stored.
    """

    def __init__(self) -> None:
        self._pieces: list[np.ndarray] = []  # the rows before the last block, as blocks, in order
        self._written: list[Event] = []  # the rows appended one by one since the last block

    def event(self, t: float, robot: int, kind: str, src: int = -1, dst: int = -1,
              amount: float = float("nan")) -> None:
        """Append one event; ``src``/``dst`` are states (-1 when not a transition)."""
        self._written.append(Event(float(t), int(robot), kind, int(src), int(dst), float(amount)))

    def extend(self, block: np.ndarray) -> None:
        """Append a block of events (rows of t, robot, kind code, from, to, amount), after those before it.

        The log keeps ``block`` itself: give it one nothing else writes to.
        """
        if self._written:
            self._pieces.append(_as_block(self._written))
            self._written = []
        self._pieces.append(block)

    @property
    def rows(self) -> list[Event]:
        """Every event so far, as :class:`Event` rows in order (a new list: append through :meth:`event`)."""
        out: list[Event] = []
        for block in self._pieces:
            out += [Event(t, int(robot), EVENT_KINDS[int(kind)], int(src), int(dst), amount)
                    for t, robot, kind, src, dst, amount in block.tolist()]
        return out + self._written

    def times(self, kind: str) -> list[float]:
        """The distinct instants of the events of ``kind``, in order (from the arrays, not the rows)."""
        c = self.columns()
        return sorted(set(c.t[c.kind == _KIND_CODE[kind]].tolist()))

    def columns(self) -> EventColumns:
        """The events as arrays (what :meth:`frame` is made of, without the DataFrame)."""
        blocks = [*self._pieces, _as_block(self._written)] if self._written or not self._pieces else self._pieces
        rows = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
        return EventColumns(rows[:, 0].copy(), rows[:, 1].astype(np.int32), rows[:, 2].astype(np.int8),
                            _state_codes(rows[:, 3]), _state_codes(rows[:, 4]), rows[:, 5].copy())

    def frame(self, columns: EventColumns | None = None) -> pd.DataFrame:
        """The events as a tidy DataFrame with categorical kinds and state names (built from its blocks).

        ``columns``: this log's :meth:`columns`, when they are at hand.
        """
        c, f = self.columns() if columns is None else columns, _frames()
        blocks = [
            (np.stack([c.t, c.amount]), _EVENT_FLOATS),
            (c.robot.reshape(1, -1), _EVENT_ROBOT),
            (pd.Categorical.from_codes(c.kind, dtype=f.kind), _EVENT_KIND),
            (pd.Categorical.from_codes(c.from_state, dtype=f.state), _EVENT_FROM),
            (pd.Categorical.from_codes(c.to_state, dtype=f.state), _EVENT_TO),
        ]
        return f.from_blocks(blocks, index=pd.RangeIndex(len(c.t)), columns=f.events)


def _as_block(rows: list[Event]) -> np.ndarray:
    """Events as a block of :meth:`EventLog.extend` (kinds as codes of EVENT_KINDS)."""
    if not rows:
        return np.zeros((0, len(Event._fields)))
    cols = list(zip(*rows, strict=True))
    cols[2] = tuple(_KIND_CODE[kind] for kind in cols[2])
    return np.array(cols, dtype=np.float64).T


def _state_codes(codes: np.ndarray) -> np.ndarray:
    """States (as floats) as codes of STATE_NAMES; -1 (not a transition) becomes '-'."""
    values = codes.astype(np.int8)
    values[values < 0] = len(STATE_NAMES) - 1
    return values


class Recorder:
    """The timeseries, preallocated for the rows it keeps.

    With ``every = k`` it keeps the rows of steps 0, k, 2k, ... and of the last
    step (and any row written with ``keep``, such as the failing step's), so its
    memory is (steps / k + 2) rows whatever the number of robots. Rows go
    straight into :attr:`table`, written by :meth:`write` or, for the steps
    the compiled kernel takes, by the kernel itself (which then sets
    :attr:`rows`).

    A step writes only :data:`RECORDED_COLUMNS`; :meth:`frame` derives the rest
    for the whole column at once, with the same operations a step would use:
    system energy = J - deficits, theta by :func:`colony_abm.core.world.energy.urgency`,
    the counts' sums, and n* from ``equilibria(theta, n_present)`` (a
    mechanism's :meth:`equilibria`). ``extend`` (a colony of several tasks,
    :meth:`colony_abm.core.tasks.allocation.TaskColony.columns`) takes those columns and
    returns them with its own added after them.
    """

    def __init__(self, steps: int, every: int = 1, capacity: float = 1.0,
                 equilibria: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 extend: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]] | None = None) -> None:
        self.steps = steps
        self.every = every
        self.capacity = capacity
        self.equilibria = equilibria
        self.extend = extend
        self.table = np.zeros((-(-steps // every) + 2, len(RECORDED_COLUMNS)))
        self.rows = 0
        self._n_star = nans(self.table.shape[0])  # derived once per row: frame() may run often
        self._derived = 0
        self.extra_columns: tuple[str, ...] = ()
        self.extra = np.zeros((self.table.shape[0], 0))  # more recorded columns (the beliefs'), row for row

    def add_columns(self, names: tuple[str, ...]) -> np.ndarray:
        """Record ``names`` too, after TIMESERIES_COLUMNS; returns their rows (written with each row)."""
        self.extra_columns = tuple(names)
        self.extra = np.zeros((self.table.shape[0], len(names)))
        return self.extra

    def keeps(self, k: int) -> bool:
        """Whether row ``k`` is one the recorder keeps."""
        return k % self.every == 0 or k == self.steps - 1

    def write(self, k: int, values: tuple) -> None:
        """Store the row of step ``k`` (values in RECORDED_COLUMNS order) after those kept so far."""
        self.table[self.rows] = values
        self.rows += 1

    @property
    def data(self) -> np.ndarray:
        """The preallocated rows (of RECORDED_COLUMNS), those written so far first."""
        return self.table

    @property
    def last_time(self) -> float:
        """The time of the last row written (-inf before any)."""
        return float(self.table[self.rows - 1, 0]) if self.rows else -np.inf

    def active(self) -> np.ndarray:
        """:meth:`columns`' ``n_active`` alone, as it computes it (the others not derived)."""
        if self.extend is not None:  # a colony of several tasks: its columns as extend makes them
            return self.columns()["n_active"]
        rows = self.data[: self.rows]
        return rows[:, _FORAGE] + rows[:, _RETURN]

    def columns(self) -> dict[str, np.ndarray]:
        """The rows written so far, column by column: TIMESERIES_COLUMNS (counts as floats), the extra, extend's."""
        rows = self.data[: self.rows]
        col = {name: rows[:, j] for j, name in enumerate(RECORDED_COLUMNS)}
        col["system_energy"] = col["colony_energy"] - col["robot_deficit"]
        col["theta"] = urgency(col["colony_energy"], col["robot_deficit"], self.capacity)
        col["n_active"] = col["n_forage"] + col["n_return"]
        col["n_present"] = col["n_idle"] + col["n_active"]
        new = slice(self._derived, self.rows)
        if self.equilibria is not None and self._derived < self.rows:
            counts = col["n_present"][new].astype(np.int64)
            self._n_star[new] = self.equilibria(col["theta"][new], counts)
        self._derived = self.rows
        col["n_star"] = self._n_star[: self.rows]
        for j, name in enumerate(self.extra_columns):
            col[name] = self.extra[: self.rows, j]
        return col if self.extend is None else self.extend(col)

    def frame(self, columns: dict[str, np.ndarray] | None = None) -> pd.DataFrame:
        """The rows written so far as a DataFrame of TIMESERIES_COLUMNS (counts as integers), the extra ones after.

        ``columns``: this recorder's :meth:`columns`, when they are at hand. Built from its two blocks (floats,
        counts), filled column by column: pandas' dict constructor costs ten times as much for the same frame.
        """
        col = self.columns() if columns is None else columns
        if self.extend is not None:  # a colony of several tasks: its own columns after the others
            return self._extended(col)
        extra, width, f = len(self.extra_columns), len(TIMESERIES_COLUMNS), _frames()
        floats = np.empty((len(_FLOAT_PLACES) + extra, self.rows))
        ints = np.empty((len(_INT_PLACES), self.rows), dtype=np.int32)
        for block, places in ((floats, _FLOAT_PLACES), (ints, _INT_PLACES)):
            for k, j in enumerate(places):
                block[k] = col[TIMESERIES_COLUMNS[j]]
        if not extra:
            return f.from_blocks([(floats, _FLOAT_PLACES), (ints, _INT_PLACES)],
                                 index=pd.RangeIndex(self.rows), columns=f.columns)
        for k, name in enumerate(self.extra_columns):  # the extra columns, after the others
            floats[len(_FLOAT_PLACES) + k] = col[name]
        places = np.concatenate([_FLOAT_PLACES, np.arange(width, width + extra)])
        return f.from_blocks([(floats, places), (ints, _INT_PLACES)], index=pd.RangeIndex(self.rows),
                             columns=pd.Index(TIMESERIES_COLUMNS + self.extra_columns))


    def _extended(self, col: dict[str, np.ndarray]) -> pd.DataFrame:
        """The frame with ``extend``'s columns (several tasks) after TIMESERIES_COLUMNS and the extra ones."""
        names = TIMESERIES_COLUMNS + self.extra_columns
        names = names + tuple(name for name in col if name not in names and name not in RECORDED_COLUMNS)
        ints = set(_INT_COLUMNS) | {"n_survey"} | {name for name in names if name.startswith("n_task_")}
        return pd.DataFrame({name: col[name].astype(np.int32) if name in ints else col[name] for name in names})

@dataclass(frozen=True)
class Snapshot:
    """The arena at one instant, for the snapshot figures.

    ``requested`` is the time the scenario asked for; ``t`` is the time of
    the first step at or after it. ``links`` are the communication graph's
    edges when the information model is ``local`` (docs/information.md);
    ``cells`` and ``coverage`` the survey's, when the colony has one (docs/tasks.md).
    """

    requested: float
    t: float
    xy: np.ndarray
    state: np.ndarray
    memory: np.ndarray
    has_memory: np.ndarray
    sources: np.ndarray
    links: np.ndarray | None = None  # the communication graph's edges (E x 2 robot indices), local models
    cells: np.ndarray | None = None  # the survey's cell centres (complex), a colony with a survey task
    coverage: np.ndarray | None = None  # and each cell's coverage then
