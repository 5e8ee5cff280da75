"""What the local pool's forkserver loads before it forks any worker, in this order.

Importing this module (the server's preload after :mod:`colony_abm.batch.lifeline`) leaves the
server holding everything a run calls, so each worker forked from it starts at once, with no
import, compilation or kernel load of its own. Nothing else should import it. The order:

1. The garbage collector off: nearly every object an import makes lives as long as the process,
   and each collection during the imports walks all of them (a tenth of the server's start).
2. Deferred to their first use (:mod:`colony_abm.runtime.deferred`): Mesa's subpackages that no
   run uses (its grids and continuous spaces, and through them SciPy's spatial module),
   ``scipy.linalg``'s ``__init__``, which Numba's check that BLAS exists loads whole for the one
   extension module it reads (``cython_blas``, still imported), and pandas: a run and its summary
   never read it (:mod:`colony_abm.core.recording` builds its tables' pandas parts at the first
   table), so a batch that keeps only summaries never loads it in any worker; one that keeps time
   series or events loads it in each worker, at its first table.
3. Mesa itself, before the simulation: its import names its loggers through ``inspect.stack()``,
   whose cost grows with the stack's depth times the modules loaded.
4. The worker module and the simulation.
5. Every compiled kernel (:func:`colony_abm.core.warm.kernels`, from the on-disk cache the batch's
   parent has written, or compiled once here).
6. Every object made so far frozen (``gc.freeze``: no worker's collection walks or writes them,
   so their memory pages stay shared with the server), and the collector on again.
"""

from __future__ import annotations

import gc

from colony_abm.runtime import deferred

MESA_UNUSED = ("discrete_space", "experimental", "space")


def _load() -> float:
    """Steps 1 to 6; the seconds the kernels took."""
    gc.disable()
    try:
        deferred.defer("mesa", MESA_UNUSED)
        deferred.defer("scipy", ["linalg"], alone=True)
        deferred.defer_package("pandas")
        import mesa  # noqa: F401

        from colony_abm.batch import worker  # noqa: F401
        from colony_abm.core import warm
        from colony_abm.runs import simulation  # noqa: F401

        return warm.kernels()
    finally:
        gc.freeze()
        gc.enable()


SECONDS = _load()  # how long the server took for the kernels (the workers take no time for them)
