"""Where the robots start: evenly spaced rings inside the nest.

The published simulation puts all N robots on one circle of radius
(nest radius - 2 r), robot i at angle 2 pi i / N, i = 1..N. That circle holds
robots at most a pitch of 4 r apart (one body width of free space between
neighbours); when N robots do not fit on it, more concentric circles follow
inward, 4 r apart, each filled to capacity before the next, the last one with
the robots left over, evenly spaced. So N robots never start overlapping,
and a colony that fits on one circle starts exactly as the paper's did.
"""

from __future__ import annotations

import numpy as np

from colony_abm.config.geometry import rings


def start_positions(n: int, nest_radius: float, robot_radius: float) -> np.ndarray:
    """Complex start positions of ``n`` robots (ValueError if they do not fit)."""
    out = np.empty(n, dtype=np.complex128)
    placed = 0
    for rho, cap in rings(nest_radius, robot_radius):
        if placed == n:
            break
        k = min(cap, n - placed)
        out[placed:placed + k] = rho * np.exp(2j * np.pi * np.arange(1, k + 1) / k)
        placed += k
    if placed < n:
        raise ValueError(f"{n} robots do not fit in the nest (at most {placed})")
    return out
