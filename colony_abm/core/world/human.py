"""The human colonist: which robots a recruitment takes.

Policies:

- ``random``: uniformly among the robots present;
- ``foragers_first``: robots in Forage or Return first, then those working on another task
  (Survey), then idle ones; each group in random order;
- ``idle_first``: idle robots first (in random order), then every working robot (Forage,
  Return or Survey alike, in random order).
- ``ids``: the given robot indices (those already gone are skipped).

A surveyor is working, as a forager is: neither policy counts it as idle. With one
task there is no surveyor, and the draws are the same as before surveyors existed
(a permutation of no robots draws nothing).
"""

from __future__ import annotations

import numpy as np

from colony_abm.core.world.switching import State

# the states as plain ints: NumPy compares an array with an IntEnum member after probing it (four times slower)
IDLE, FORAGE, RETURN, REMOVED = int(State.IDLE), int(State.FORAGE), int(State.RETURN), int(State.REMOVED)


def choose(policy: str, count: int, state: np.ndarray, rng: np.random.Generator,
           ids: list[int] | None = None) -> np.ndarray:
    """Indices of the robots the human takes, at most the robots present."""
    present = (state != REMOVED).nonzero()[0]  # np.flatnonzero of the 1-D states, without its wrapper
    if policy == "ids":
        wanted = np.asarray(ids or [], dtype=np.int64)
        return wanted[state[wanted] != REMOVED]
    count = min(count, present.size)
    if count <= 0:  # nobody taken: no draw either, so that every policy leaves the run as it was
        return np.zeros(0, dtype=np.int64)
    if policy == "random":  # the draws of rng.choice(present, ...): they depend on the sizes alone
        picked = rng.choice(present.size, size=count, replace=False)
        picked.sort()
        return present[picked]
    here = state[present]
    foraging = (here == FORAGE) | (here == RETURN)
    idle = here == IDLE
    if policy == "idle_first":
        groups = [present[idle], present[~idle]]
    else:
        groups = [present[foraging], present[~foraging & ~idle], present[idle]]
    order = np.concatenate([rng.permutation(group) for group in groups])
    return order[:count]
