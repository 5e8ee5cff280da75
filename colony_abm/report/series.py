"""The kept time series of a result set, read by columns and handed out group by group.

A store's time series are by far its largest table (a decimated ``compare --full`` keeps
about six million rows), so a report never reads them whole. :class:`StoredSeries` reads
the committed parts one at a time and only the columns asked for, identifying runs by
their number (``run``, an integer) rather than their key. :func:`by_group` streams the
rows of named groups of runs (the cells of an analysis) out of either a stored or an
in-memory table: each group is handed out as soon as every one of its runs has been
seen (a run's rows are all in one part, and the parts follow the design's order, so a
cell's runs complete together), sorted by run and time exactly as the whole table
would be, and then dropped. Memory is bounded by one part and the groups still open,
not by the runs.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterator, Mapping
from pathlib import Path
from typing import TypeVar

import numpy as np
import pandas as pd

RUN = "run"
Label = TypeVar("Label", bound=Hashable)


class StoredSeries:
    """The time series of a store's committed parts, read lazily by columns."""

    def __init__(self, parts: list[Path], flag: str = "RESULTS_DIR") -> None:
        self.paths = parts
        self.flag = flag

    @property
    def columns(self) -> list[str]:
        """The columns of the stored rows (those of the first part; every part has the same)."""
        import pyarrow.parquet as pq

        return list(pq.read_schema(self.paths[0]).names) if self.paths else []

    def __len__(self) -> int:
        import pyarrow.parquet as pq

        return sum(pq.ParquetFile(path).metadata.num_rows for path in self.paths)

    def __contains__(self, column: object) -> bool:
        return column in self.columns

    def parts(self, columns: list[str]) -> Iterator[pd.DataFrame]:
        """Each committed part's ``columns``, in part order."""
        from colony_abm.batch.store import read_part

        for path in self.paths:
            yield read_part(path, columns, self.flag)


def by_group(source: pd.DataFrame | StoredSeries, groups: Mapping[Label, pd.DataFrame],
             columns: list[str], on: str = RUN) -> Iterator[tuple[Label, pd.DataFrame]]:
    """(label, rows) for each group of ``groups`` (label -> its summary rows) holding some rows of ``source``.

    The rows are those of the group's runs (matched on ``on``: ``run`` by default, ``key`` for a
    table without run numbers), columns ``on`` and ``columns``, in the order a selection of the whole
    table would have them (a store's: by run and time). A run belongs to one group at most, and its
    rows are all in one part (a batch writes a run whole). Groups come out as they complete; those
    without rows never.
    """
    labels = list(groups)
    member: dict[object, int] = {}
    size = []
    for code, label in enumerate(labels):
        ids = pd.unique(groups[label][on])
        size.append(len(ids))
        for run in ids.tolist():
            if run in member:
                raise ValueError(f"run {run!r} is in two groups: {labels[member[run]]!r} and {label!r}")
            member[run] = code
    pieces: dict[int, list[pd.DataFrame]] = {}
    seen = [0] * len(labels)
    wanted = [on, *[c for c in columns if c != on]]
    stored = isinstance(source, StoredSeries)
    parts = source.parts(wanted) if isinstance(source, StoredSeries) else [source[wanted]]
    lookup = _lookup(member) if on == RUN else None
    for part in parts:
        codes = _codes(part[on], member, lookup)
        present = codes >= 0
        if not present.any():
            continue
        part, codes = part[present], codes[present]
        for code, rows in part.groupby(codes, sort=False):
            code = int(code)
            pieces.setdefault(code, []).append(rows)
            seen[code] += rows[on].nunique()
            if seen[code] >= size[code]:
                yield labels[code], _whole(pieces.pop(code), stored)
    for code, left in pieces.items():  # runs that kept no rows: the group is whole now
        yield labels[code], _whole(left, stored)


def _lookup(member: dict[object, int]) -> np.ndarray | None:
    """Run number -> group code (-1: none) as an array, when the run numbers are small integers."""
    if not member or not all(isinstance(r, int) and r >= 0 for r in member):
        return None
    numbers = np.fromiter(member.keys(), dtype=np.int64, count=len(member))
    table = np.full(int(numbers.max()) + 1, -1, dtype=np.int64)
    table[numbers] = np.fromiter(member.values(), dtype=np.int64, count=len(member))
    return table


def _codes(ids: pd.Series, member: dict[object, int], lookup: np.ndarray | None) -> np.ndarray:
    """Each row's group code, -1 for a run in no group."""
    if lookup is not None and pd.api.types.is_integer_dtype(ids):
        values = ids.to_numpy(dtype=np.int64)
        inside = (values >= 0) & (values < len(lookup))
        return np.where(inside, lookup[np.where(inside, values, 0)], -1)
    return ids.map(member).fillna(-1).to_numpy(dtype=np.int64)


def _whole(pieces: list[pd.DataFrame], stored: bool) -> pd.DataFrame:
    """One group's pieces as one table: a stored one sorted by run and time (stable) as the store's whole
    table is (:meth:`colony_abm.batch.store.Store.table`); an in-memory one in its own order."""
    rows = pd.concat(pieces, ignore_index=True) if len(pieces) > 1 else pieces[0].reset_index(drop=True)
    if stored:
        rows = rows.sort_values([c for c in (RUN, "t") if c in rows], kind="stable").reset_index(drop=True)
    return rows


def matching(summary: pd.DataFrame, source: pd.DataFrame | StoredSeries) -> str:
    """The column that matches ``source``'s rows to ``summary``'s runs: ``run`` when both have it, else ``key``."""
    return RUN if RUN in summary and RUN in source.columns else "key"
