"""The progress of a batch: runs done, rate and ETA, on stderr.

On a terminal it is a tqdm bar redrawn in place. Off a terminal (a log file,
a job scheduler's output) it is a plain line every :data:`EVERY` seconds,
so that the log of a long job shows it moving; a job shorter than that
writes nothing. ``enabled=False`` silences both.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

from tqdm import tqdm

EVERY = 5.0  # seconds between two lines off a terminal


def bar(total: int, initial: int, label: str, enabled: bool | None = None, unit: str = "run") -> Any:
    """A progress display over ``total`` runs (or other units: a long run's steps), ``initial`` of them done.

    ``enabled``: None chooses by stderr (a bar on a terminal, lines off one),
    True forces the bar, False shows nothing.
    """
    if enabled is None and not sys.stderr.isatty():
        return Lines(total, initial, label, unit=unit)
    return tqdm(total=total, initial=initial, desc=label, unit=unit, disable=enabled is False,
                file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


class Lines:
    """Progress as plain lines: ``label: done/total runs (percent), rate runs/s, ETA``.

    The rate counts the runs of this session only (a resumed job's earlier runs
    took no time here); the ETA is the runs left at that rate. A line is
    written at the first update at least ``every`` seconds after the previous
    one (or the start), and a last one on closing if any was written.
    """

    def __init__(self, total: int, initial: int, label: str, every: float = EVERY, file: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic, unit: str = "run") -> None:
        self.total, self.initial, self.done, self.label, self.unit = total, initial, initial, label, unit
        self.every, self.file, self.clock = every, file, clock
        self.start = self.last = clock()
        self.written = 0
        self.postfix = ""

    def update(self, n: int = 1) -> None:
        """``n`` more runs done."""
        self.done += n
        now = self.clock()
        if now - self.last >= self.every:
            self.last = now
            self._write(now)

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        """Text shown after the counts in the next line (as tqdm's postfix; ``refresh`` is ignored)."""
        self.postfix = text

    def line(self, now: float) -> str:
        """The progress line at time ``now``."""
        elapsed = now - self.start
        rate = (self.done - self.initial) / elapsed if elapsed > 0 else math.nan
        left = self.total - self.done
        eta = left / rate if rate > 0 else math.inf
        share = 100.0 * self.done / self.total if self.total else 100.0
        line = (f"{self.label}: {self.done}/{self.total} {self.unit}s ({share:.1f} %), {rate:.1f} {self.unit}s/s, "
                f"ETA {_duration(eta)}")
        return f"{line}; {self.postfix}" if self.postfix else line

    def _write(self, now: float) -> None:
        print(self.line(now), file=self.file or sys.stderr, flush=True)
        self.written += 1

    def close(self) -> None:
        """The last line (runs done, rate), if a line was written at all."""
        if self.written:
            self._write(self.clock())

    def __enter__(self) -> Lines:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _duration(seconds: float) -> str:
    """``3 min 05 s``, ``1 h 02 min``, ``12 s``; ``?`` when unknown."""
    if not math.isfinite(seconds):
        return "?"
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60:02d} min"
    if s >= 60:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s} s"
