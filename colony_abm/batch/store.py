"""The result store: Parquet parts streamed to disk as runs finish, and a manifest.

Layout of an output folder::

    manifest.json              the experiment's fingerprint, run count and committed parts
    .lock                      held (flock) by the one process writing
    summary/part-000001.parquet      one row per finished run
    errors/part-000001.parquet       one row per run that raised (key, error, traceback)
    timeseries/part-000001.parquet   the runs' timeseries, if the experiment keeps them

The rule that loses nothing: every file is written through
:func:`colony_abm.runtime.safe_io.atomic_write` (a temporary sibling, flushed,
moved into place with ``os.replace``), so a file is whole or absent.
Part N's timeseries and errors are written first and its summary last: the
summary part is the commit. On opening, temporary files and the companions of
an uncommitted part are deleted, and the finished keys are read back from the
committed parts (summary and errors), which are the truth; the manifest is
rewritten from them. So a parent killed at any instant leaves a store that
``--resume`` completes with no run lost and none duplicated.

Never following a symlink: the folder, its table folders and every entry
touched must be real folders and files; a symlink is refused (one line,
exit 2), so ``--resume`` never deletes or overwrites anything outside the
store. A manifest that is not the store's JSON, or a committed part that is
not a readable Parquet file with the identity columns, is refused the same way.

Memory is bounded: the parent holds the keys already finished and at most
``part_size`` rows (or ``max_timeseries_rows`` timeseries rows) before they
are written.
"""

from __future__ import annotations

import fcntl
import json
import os
import time
from pathlib import Path
from typing import Any, Protocol

import pandas as pd

from colony_abm.batch import regimes, sampling
from colony_abm.batch.experiment import Experiment
from colony_abm.batch.worker import IDENTITY, ChunkResult
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io
from colony_abm.runtime.versions import versions

FORMAT = 1
MANIFEST = "manifest.json"
TABLES = ("summary", "errors", "timeseries")
TMP = ".tmp"
LOCK = ".lock"


class Recorded(Protocol):
    """What a store records of the work it holds: an Experiment, or a tuning (colony_abm.tune)."""

    @property
    def name(self) -> str: ...

    @property
    def design_kind(self) -> str: ...

    @property
    def replicates(self) -> int: ...

    @property
    def seed(self) -> int: ...

    @property
    def common(self) -> tuple[str, ...]: ...

    @property
    def plan(self) -> regimes.Plan: ...

    @property
    def sensitivity(self) -> sampling.Spec | None: ...

    @property
    def base(self) -> Any: ...

    @property
    def factor_names(self) -> list[str]: ...

    def fingerprint(self) -> str: ...

    def __len__(self) -> int: ...


class Store:
    """An experiment's output folder, open for reading or for adding results."""

    def __init__(self, folder: str | Path, flag: str = "--out") -> None:
        self.folder = Path(folder)
        self.flag = flag  # how messages name the store: --out when writing, RESULTS when replaying
        self.manifest: dict[str, Any] = {}
        self._buffer = ChunkResult()
        self._buffer_ts_rows = 0
        self._last_flush = time.monotonic()
        self.part_size = 500
        self.max_timeseries_rows = 200_000
        self.flush_seconds = 10.0
        self._lock_fd: int | None = None

    # ------------------------------------------------------------ opening

    @classmethod
    def open(cls, folder: str | Path, flag: str = "--out") -> Store:
        """An existing store, to read: it sees the committed parts and touches nothing.

        The reading rule: a manifest of another :data:`FORMAT` is refused (one
        line); a store of this format written by another colony_abm version is
        read, and :meth:`version_note` says so (a replay may then differ).
        """
        store = cls(folder, flag)
        path = store.folder / MANIFEST
        store._refuse_links()
        if not path.is_file():
            raise ScenarioError(f"{flag}: {store.folder} holds no experiment (no {MANIFEST})")
        store.manifest = _manifest(path, flag)
        return store

    def version_note(self) -> str | None:
        """One line if the store was written by another colony_abm version than this one, else None."""
        written = (self.manifest.get("versions") or {}).get("colony_abm")
        current = versions().get("colony_abm")
        if written is None or written == current:
            return None
        return (f"note: {self.folder} was written by colony_abm {written} (this is {current}); "
                f"its tables are read as they are, a replay may differ")

    def _refuse_links(self) -> None:
        """Refuse a store whose folder, table folders or entries are symlinks."""
        safe_io.refuse_symlink(self.folder, self.flag)
        for name in (*TABLES, MANIFEST, LOCK):
            safe_io.refuse_symlink(self.folder / name, self.flag)
        for table in TABLES:
            folder = self.folder / table
            if folder.is_dir():
                for entry in folder.iterdir():
                    safe_io.refuse_symlink(entry, self.flag)

    @classmethod
    def prepare(cls, folder: str | Path, experiment: Recorded, resume: bool) -> Store:
        """The store to write ``experiment`` into; refuse to mix two experiments or runs."""
        folder = Path(folder)
        safe_io.check_creatable(folder, "--out")
        if folder.exists() and not folder.is_dir():
            raise ScenarioError(f"--out: {folder} exists and is not a folder")
        if folder.is_dir():
            cls(folder)._refuse_links()
        if (folder / MANIFEST).is_file():
            if not resume:
                raise ScenarioError(
                    f"--out: {folder} already holds an experiment; add --resume to complete it")
            store = cls(folder)
            store._lock()
            try:
                store.manifest = _manifest(folder / MANIFEST)
            except ScenarioError:
                store._release()
                raise
            if store.manifest.get("fingerprint") != experiment.fingerprint():
                store._release()
                raise ScenarioError(f"--resume: {folder} holds a different experiment "
                                    f"({store.manifest.get('experiment')!r}, other settings)")
            store._tidy()
            return store
        if folder.is_dir() and any(folder.iterdir()):
            raise ScenarioError(f"--out: {folder} is not empty and holds no experiment")
        store = cls(folder)
        try:
            for table in TABLES:
                (folder / table).mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # /proc/x, a read-only mount: no resume can complete it (exit 2, not 3)
            raise safe_io.OutputError(f"--out: cannot create {folder} ({safe_io.describe_os_error(exc)})") from None
        store._lock()
        store.manifest = {"format": FORMAT, "experiment": experiment.name,
                          "fingerprint": experiment.fingerprint(), "runs": len(experiment),
                          "factors": experiment.factor_names, "design": experiment.design_kind,
                          "replicates": experiment.replicates, "seed": experiment.seed,
                          "versions": versions(), "base_scenario": experiment.base.to_dict(),
                          "wall_seconds": 0.0, "parts": []}
        if experiment.common:
            store.manifest["common_random_numbers"] = list(experiment.common)
        if experiment.sensitivity is not None:
            store.manifest["sensitivity"] = experiment.sensitivity.to_dict()
        if isinstance(experiment, Experiment):  # what replay.output_of reads (a tuning keeps no timeseries)
            store.manifest["output"] = {"timeseries": experiment.output.timeseries, "every": experiment.output.every}
        if isinstance(experiment, Experiment) and experiment.plan.regimes:
            store.manifest["regimes"] = regimes.provenance(experiment.plan.regimes, _mechanisms(experiment))
        store._write_manifest()
        return store

    def record(self, name: str, value: Any) -> None:
        """Add a top-level entry to the manifest (such as ``calibration``) and write it at once."""
        self.manifest[name] = value
        self._write_manifest()

    def _lock(self) -> None:
        """Hold an exclusive lock on the folder while writing: one writer at a time.

        The operating system releases it when the process ends, however it ends.
        """
        self._opened = time.monotonic()
        fd = os.open(self.folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ScenarioError(f"--out: another batch is writing to {self.folder}") from None
        self._lock_fd = fd

    def close(self) -> None:
        """Write what is buffered, add this session's wall time, and release the folder."""
        self.flush()
        if self._lock_fd is not None:
            elapsed = time.monotonic() - self._opened
            self.manifest["wall_seconds"] = round(self.manifest.get("wall_seconds", 0.0) + elapsed, 3)
            self._write_manifest()
        self._release()

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def _tidy(self) -> None:
        committed = {p.name for p in (self.folder / "summary").glob("part-*.parquet")}
        for path in self.folder.iterdir():
            if _temporary(path) and path.is_file():
                path.unlink()  # a manifest write cut short
        for table in TABLES:
            folder = self.folder / table
            folder.mkdir(exist_ok=True)
            for path in folder.iterdir():
                if _temporary(path) or (table != "summary" and path.name not in committed):
                    path.unlink()  # never a link's target: _refuse_links ran first
        self.manifest["parts"] = [self._describe(name) for name in sorted(committed)]
        self._write_manifest()

    def _describe(self, name: str) -> dict[str, Any]:
        counts = {t: _rows(self.folder / t / name) for t in TABLES}
        return {"part": name, "runs": counts["summary"], "failed": counts["errors"],
                "timeseries_rows": counts["timeseries"]}

    # ------------------------------------------------------------ reading

    def parts(self, table: str) -> list[Path]:
        """The committed parts of ``table`` (those whose summary part exists), in order."""
        committed = {p.name for p in (self.folder / "summary").glob("part-*.parquet")}
        folder = self.folder / table
        return sorted(p for p in folder.glob("part-*.parquet") if p.name in committed)

    def finished_keys(self) -> set[str]:
        """Keys of every run already recorded, finished or failed."""
        keys: set[str] = set()
        for table in ("summary", "errors"):
            for path in self.parts(table):
                keys.update(read_part(path, ["key"], self.flag)["key"].tolist())
        return keys

    def table(self, name: str) -> pd.DataFrame:
        """All committed rows of ``name`` (summary, errors, timeseries), in run order."""
        sort = ["run", "t"] if name == "timeseries" else ["run"]
        frames = [read_part(p, None, self.flag) for p in self.parts(name)]
        frames = [f for f in frames if len(f)]
        if not frames:
            return pd.DataFrame(columns=list(IDENTITY))
        return pd.concat(frames, ignore_index=True).sort_values(sort, kind="stable").reset_index(drop=True)

    def rows(self, name: str, key: str) -> pd.DataFrame:
        """The committed rows of table ``name`` for the run ``key`` (a Parquet filter: nothing else is read)."""
        frames = [pd.read_parquet(p, filters=[("key", "==", key)]) for p in self.parts(name)]
        frames = [f for f in frames if len(f)]
        if not frames:
            return pd.DataFrame(columns=list(IDENTITY))
        sort = ["run", "t"] if name == "timeseries" else ["run"]
        return pd.concat(frames, ignore_index=True).sort_values(sort, kind="stable").reset_index(drop=True)

    def summary(self) -> pd.DataFrame:
        """One row per finished run, sorted by its position in the design."""
        return self.table("summary")

    def errors(self) -> pd.DataFrame:
        """One row per run that raised: key, seed, factors, error and traceback."""
        return self.table("errors")

    def timeseries(self) -> pd.DataFrame:
        """The kept timeseries of every run (``run``, ``key``, then the run's columns)."""
        return self.table("timeseries")

    @property
    def done(self) -> int:
        """Runs recorded so far (finished or failed)."""
        return sum(p["runs"] + p["failed"] for p in self.manifest["parts"]) + len(self._buffer)

    @property
    def failed(self) -> int:
        """Runs that raised so far."""
        return sum(p["failed"] for p in self.manifest["parts"]) + len(self._buffer.errors)

    # ------------------------------------------------------------ writing

    def add(self, result: ChunkResult) -> None:
        """Buffer a chunk's rows; write a part when the buffer is full or old enough."""
        self._buffer.rows += result.rows
        self._buffer.errors += result.errors
        self._buffer.timeseries += result.timeseries
        self._buffer_ts_rows += sum(len(ts) for ts in result.timeseries)
        if (len(self._buffer) >= self.part_size or self._buffer_ts_rows >= self.max_timeseries_rows
                or time.monotonic() - self._last_flush >= self.flush_seconds):
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as the next part (companions first, the summary last)."""
        self._last_flush = time.monotonic()
        buffer, self._buffer, self._buffer_ts_rows = self._buffer, ChunkResult(), 0
        if not len(buffer):
            return
        name = f"part-{self._next_part():06d}.parquet"
        if buffer.timeseries:
            _write(pd.concat(buffer.timeseries, ignore_index=True), self.folder / "timeseries" / name)
        if buffer.errors:
            _write(pd.DataFrame(buffer.errors), self.folder / "errors" / name)
        summary = pd.DataFrame(buffer.rows) if buffer.rows else pd.DataFrame(
            {c: pd.Series(dtype="int64" if c != "key" else "str") for c in IDENTITY})
        _write(summary, self.folder / "summary" / name)
        self.manifest["parts"].append({"part": name, "runs": len(buffer.rows),
                                       "failed": len(buffer.errors),
                                       "timeseries_rows": sum(len(t) for t in buffer.timeseries)})
        self._write_manifest()

    def _next_part(self) -> int:
        numbers = [int(p["part"][5:11]) for p in self.manifest["parts"]]
        return max(numbers, default=0) + 1

    def _write_manifest(self) -> None:
        self.manifest["done"] = sum(p["runs"] + p["failed"] for p in self.manifest["parts"])
        self.manifest["failed"] = sum(p["failed"] for p in self.manifest["parts"])
        text = json.dumps(self.manifest, indent=1) + "\n"
        safe_io.atomic_write(self.folder / MANIFEST, lambda tmp: tmp.write_text(text))


def _mechanisms(experiment: Experiment) -> list[str]:
    """The mechanism names the experiment's points run (its ``mechanism`` levels, or the base's)."""
    names = []
    for point in experiment.points:
        level = point.get("mechanism", experiment.base.mechanism.name)
        names.append(level["name"] if isinstance(level, dict) else level)
    return list(dict.fromkeys(names))


def open_store(folder: str | Path, flag: str = "--out") -> Store:
    """An experiment's output folder, to read its tables (``flag``: how messages name it)."""
    return Store.open(folder, flag)


def _manifest(path: Path, flag: str = "--out") -> dict[str, Any]:
    """The store's manifest, checked for the keys a store needs."""
    data = safe_io.read_json(path, flag)
    parts = data.get("parts")
    if data.get("format") != FORMAT or not isinstance(parts, list) or not all(
            isinstance(p, dict) and isinstance(p.get("part"), str) for p in parts):
        raise ScenarioError(f"{flag}: {path} is not a colony_abm store manifest (format {FORMAT})")
    return data


def read_part(path: Path, columns: list[str] | None = None, flag: str = "--out") -> pd.DataFrame:
    """A committed part, or one line naming it if it is truncated, empty or not the store's."""
    try:
        frame = pd.read_parquet(path, columns=columns)
    except Exception as exc:  # pyarrow raises several kinds for a broken file
        raise ScenarioError(f"{flag}: {path} is not a readable Parquet part ({type(exc).__name__}); "
                            f"move it away and --resume redoes its runs") from None
    missing = [c for c in (columns or IDENTITY[:2]) if c not in frame.columns]
    if missing:
        raise ScenarioError(f"{flag}: {path} is not a part of this store (no column {missing[0]!r})")
    return frame


def _rows(path: Path) -> int:
    if not path.is_file():
        return 0
    import pyarrow.parquet as pq

    try:
        return pq.ParquetFile(path).metadata.num_rows
    except Exception as exc:  # a truncated or foreign file
        raise ScenarioError(f"--out: {path} is not a readable Parquet part ({type(exc).__name__}); "
                            f"move it away and --resume redoes its runs") from None


def _write(frame: pd.DataFrame, path: Path) -> None:
    safe_io.atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


def _temporary(path: Path) -> bool:
    """A write cut short: safe_io's temporary sibling, or the ``.tmp`` name of stores written before it."""
    return safe_io.TMP_MARK in path.name or path.name.endswith(TMP)
