"""The human colonist: which robots a recruitment takes.

Policies:

- ``random``: uniformly among the robots present;
- ``foragers_first``: robots in Forage or Return first (in random order), then idle ones;
- ``idle_first``: idle robots first (in random order), then active ones;
- ``ids``: the given robot indices (those already gone are skipped).
"""

from __future__ import annotations

import numpy as np

from colony_abm.core.switching import State


def choose(policy: str, count: int, state: np.ndarray, rng: np.random.Generator,
           ids: list[int] | None = None) -> np.ndarray:
    """Indices of the robots the human takes, at most the robots present."""
    present = np.flatnonzero(state != State.REMOVED)
    if policy == "ids":
        wanted = np.asarray(ids or [], dtype=np.int64)
        return wanted[state[wanted] != State.REMOVED]
    count = min(count, present.size)
    if policy == "random":
        return np.sort(rng.choice(present, size=count, replace=False))
    active = (state[present] == State.FORAGE) | (state[present] == State.RETURN)
    first, second = (present[active], present[~active])
    if policy == "idle_first":
        first, second = second, first
    order = np.concatenate([rng.permutation(first), rng.permutation(second)])
    return order[:count]
