"""The safety step: pairwise-separation projection and projection into the arena.

This stands in for the paper's control-barrier-function QP. After the
kinematic step, every pair of robots closer than 2 r is pushed apart along
the line between their centres (each by half the overlap, or the movable
one by all of it when the other is a static obstacle), then every robot
outside the disc of radius R - r is put back on its edge. Sweeps repeat
until a sweep finds no overlap above half the ``tolerance`` (it then moves
nobody, so the state it measured is the final one) or ``max_iterations``
sweeps have run. Pairs are pushed to 2 r plus half the tolerance, so a
sweep that resolves a pair leaves a little slack and the iteration settles.

Roles: ``ABSENT`` robots take no part, ``MOVABLE`` robots are pushed,
``OBSTACLE`` robots block but never move.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

ABSENT = 0
MOVABLE = 1
OBSTACLE = 2


@njit(cache=True)
def _unit(i: int, j: int, delta: complex, d: float) -> complex:
    """The unit vector from j to i; coincident centres get a fixed direction per pair."""
    if d > 1e-12:
        return delta / d
    angle = 2.399963229728653 * (i * 7919 + j)  # golden angle: distinct, reproducible
    return complex(math.cos(angle), math.sin(angle))


@njit(cache=True)
def _sweep_pairs(z, role, radius, slack):
    """One Gauss-Seidel sweep: push apart every pair overlapping by more than ``slack``.

    Returns the largest overlap met (before pushing).
    """
    worst = 0.0
    contact = 2.0 * radius
    n = z.size
    for i in range(n):
        if role[i] == ABSENT:
            continue
        for j in range(i + 1, n):
            if role[j] == ABSENT or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                continue
            delta = z[i] - z[j]
            d = abs(delta)
            overlap = contact - d
            if overlap <= slack:
                worst = max(worst, overlap)
                continue
            worst = max(worst, overlap)
            u = _unit(i, j, delta, d)
            push = overlap + slack
            if role[j] == OBSTACLE:
                z[i] += u * push
            elif role[i] == OBSTACLE:
                z[j] -= u * push
            else:
                z[i] += u * (0.5 * push)
                z[j] -= u * (0.5 * push)
    return worst


@njit(cache=True)
def into_arena(z, role, limit):
    """Put every movable robot farther than ``limit`` from the centre back on that circle."""
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = abs(z[i])
            if r > limit:
                z[i] *= limit / r


@njit(cache=True)
def project(z, role, radius, limit, tolerance, max_iterations):
    """Separate overlapping robots and keep them in the arena.

    Returns the sweeps used, or ``max_iterations + 1`` if overlaps above the
    tolerance remain after the last one.
    """
    into_arena(z, role, limit)
    slack = 0.5 * tolerance
    for sweep in range(max_iterations):
        worst = _sweep_pairs(z, role, radius, slack)
        if worst <= slack:
            return sweep + 1  # nobody moved in this sweep: every overlap is <= tolerance / 2
        into_arena(z, role, limit)
    return max_iterations + 1


@njit(cache=True)
def max_overlap(z, role, radius):
    """The largest overlap 2 r - d over pairs that take part (0 when none overlap)."""
    worst = 0.0
    n = z.size
    for i in range(n):
        if role[i] == ABSENT:
            continue
        for j in range(i + 1, n):
            if role[j] == ABSENT or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                continue
            worst = max(worst, 2.0 * radius - abs(z[i] - z[j]))
    return worst


def roles(state: np.ndarray, removed: int, obstacles: bool) -> np.ndarray:
    """The role of each robot: removed ones are absent, or static obstacles if ``obstacles``."""
    out = np.full(state.size, MOVABLE, dtype=np.int8)
    out[state == removed] = OBSTACLE if obstacles else ABSENT
    return out
