"""Every compiled kernel of a run, compiled once before the processes that use them start.

Numba compiles a kernel at its first call and caches the machine code on
disk (``cache=True``, next to the module). A batch calls :func:`kernels` in
its parent before any worker starts, so that the cache is written once and
complete; workers then load it instead of compiling, and the local pool's
forkserver loads it once for all the workers it forks
(:mod:`colony_abm.batch.preload`).
"""

from __future__ import annotations

import time

from colony_abm.config import load
from colony_abm.core.model import ColonyModel

# The shortest run that calls every kernel of a step: both safety filters' code is in one compiled step.
TINY = {"time.horizon": 2.0, "time.steps": 3, "human.recruitments": [], "recording.snapshots": []}


def kernels() -> float:
    """Compile (or load from the on-disk cache) the kernels a run calls; return the seconds it took."""
    start = time.perf_counter()
    ColonyModel(load("paper", TINY), seed=0).run()
    return time.perf_counter() - start
