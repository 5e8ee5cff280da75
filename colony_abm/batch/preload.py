"""What the local pool's forkserver imports before it forks any worker: the compiled kernels.

Importing this module loads every kernel a run calls (:func:`colony_abm.core.warm.kernels`,
from the on-disk cache the batch's parent has just written), so each worker
forked from the server starts with them in memory: no worker compiles or loads
a kernel itself. Nothing else should import it.
"""

from __future__ import annotations

from colony_abm.core import warm

SECONDS = warm.kernels()  # how long the server took (the workers take no time for it)
