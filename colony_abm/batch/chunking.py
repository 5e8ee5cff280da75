"""How many runs go out in one chunk.

Two costs pull against each other. Every chunk pays the executor's round
trip (about 1 ms on the local pool, about 12 ms on a Dask LocalCluster on
this project's machine, more across a network), so chunks should be big;
at the end, a worker left with a long last chunk keeps the others idle, so
chunks should be small. The rules:

- guided: each chunk takes a quarter of the remaining runs per worker, at
  most ``MAX_CHUNK``, so chunks shrink toward the end;
- but never below the **floor** at which the round trip costs at most
  ``OVERHEAD`` of a chunk's compute time: ``latency / (OVERHEAD * per run)``,
  with the time per run learnt from the chunks that came back (the floor is
  1 until one has);
- a fixed size, when given, overrides both.

Chunking never changes results: each run's seed comes from its key.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from concurrent.futures import Executor

MAX_CHUNK = 64
MAX_FLOOR = 512  # even runs of a millisecond do not go out in chunks larger than this
OVERHEAD = 0.02  # the share of a chunk's compute time its round trip may cost


def _nothing() -> None:
    return None


def round_trip(executor: Executor, tries: int = 3) -> float:
    """The executor's shortest round trip for a call that does nothing, in seconds."""
    best = math.inf
    for _ in range(tries):
        start = time.perf_counter()
        executor.submit(_nothing).result()
        best = min(best, time.perf_counter() - start)
    return best


class Chunking:
    """The sizes of the chunks of ``todo`` runs for ``workers`` workers (see the module's rules)."""

    def __init__(self, todo: int, workers: int, latency: float = 0.0, fixed: int | None = None) -> None:
        if fixed is not None and fixed < 1:
            raise ValueError(f"chunk size must be a positive integer, got {fixed}")
        self.remaining = todo
        self.workers = max(1, workers)
        self.latency = latency
        self.fixed = fixed
        self._runs = 0
        self._seconds = 0.0

    def observe(self, runs: int, seconds: float) -> None:
        """A chunk of ``runs`` runs came back, having computed for ``seconds`` in its worker."""
        self._runs += runs
        self._seconds += seconds

    @property
    def floor(self) -> int:
        """The smallest chunk whose round trip costs at most OVERHEAD of its compute time."""
        if not self._runs or self._seconds <= 0.0:
            return 1
        per_run = self._seconds / self._runs
        return max(1, min(MAX_FLOOR, math.ceil(self.latency / (OVERHEAD * per_run))))

    def next_size(self) -> int:
        """The size of the next chunk (the remaining runs shrink by it)."""
        if self.fixed is not None:
            size = self.fixed
        else:
            guided = min(MAX_CHUNK, self.remaining // (self.workers * 4))
            size = max(1, self.floor, guided)
        self.remaining -= size
        return size

    def sizes(self) -> Iterator[int]:
        """Chunk sizes, one at a time, each decided when it is asked for."""
        while True:
            yield self.next_size()
