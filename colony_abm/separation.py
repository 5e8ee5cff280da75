"""The safety step: pairwise-separation projection and projection into the arena.

This stands in for the paper's control-barrier-function QP. After the
kinematic step, every pair of robots closer than 2 r is pushed apart along
the line between their centres (each by half the overlap, or the movable
one by all of it when the other is a static obstacle), then every robot
outside the disc of radius R - r is put back on its edge. Sweeps repeat
until the largest overlap is at most ``tolerance`` or ``max_iterations``
sweeps have run. Pairs are pushed to 2 r plus half the tolerance, so a
sweep that resolves a pair leaves a little slack and the iteration settles.

Roles: ``ABSENT`` robots take no part, ``MOVABLE`` robots are pushed,
``OBSTACLE`` robots block but never move.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm import spatial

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
def _resolve(z, role, i, j, contact, slack, moved):
    """Push pair (i, j) apart if it overlaps; return the overlap (<= 0: untouched).

    ``moved`` accumulates how far each robot has been pushed (for the grid's check).
    """
    delta = z[i] - z[j]
    d = abs(delta)
    overlap = contact - d
    if overlap <= 0.0:
        return overlap
    u = _unit(i, j, delta, d)
    push = overlap + slack
    if role[j] == OBSTACLE:
        z[i] += u * push
        moved[i] += push
    elif role[i] == OBSTACLE:
        z[j] -= u * push
        moved[j] += push
    else:
        z[i] += u * (0.5 * push)
        z[j] -= u * (0.5 * push)
        moved[i] += 0.5 * push
        moved[j] += 0.5 * push
    return overlap


@njit(cache=True)
def _sweep_pairs(z, role, radius, slack, moved):
    """One Gauss-Seidel sweep over all pairs i < j, i then j ascending; return the largest overlap."""
    worst = 0.0
    contact = 2.0 * radius
    n = z.size
    for i in range(n):
        if role[i] == ABSENT:
            continue
        for j in range(i + 1, n):
            if role[j] == ABSENT or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                continue
            worst = max(worst, _resolve(z, role, i, j, contact, slack, moved))
    return worst


@njit(cache=True)
def _sweep_grid(z, role, radius, slack, margin, moved, saved, candidates):
    """The same sweep, visiting only pairs that start within 2 r + 2 ``margin``; -1 if unsafe.

    A pair left out starts farther apart than 2 r + 2 margin; while no robot
    has been pushed more than ``margin`` in total, it cannot have come within
    2 r by its turn, so the brute-force sweep would have left it alone too and
    the two sweeps are the same operations in the same order. If some robot
    was pushed farther, ``z`` is restored and -1 returned: the caller retries
    with a wider margin.
    """
    n = z.size
    contact = 2.0 * radius
    grid = spatial.build(z, role != ABSENT, contact + 2.0 * margin)
    for i in range(n):
        saved[i] = z[i]
        moved[i] = 0.0
    worst = 0.0
    for i in range(n):
        if role[i] == ABSENT:
            continue
        count = spatial.neighbours(grid, saved[i], i, candidates)
        for k in range(count):
            j = candidates[k]
            if role[i] == OBSTACLE and role[j] == OBSTACLE:
                continue
            worst = max(worst, _resolve(z, role, i, j, contact, slack, moved))
    for i in range(n):
        if moved[i] >= margin:
            z[:] = saved
            return -1.0
    return worst


@njit(cache=True)
def _sweep(z, role, radius, slack, limit, indexed, moved, saved, candidates):
    """One sweep, through the grid when ``indexed`` (widening its margin as needed)."""
    if indexed:
        margin = radius
        while 2.0 * (radius + margin) < 4.0 * limit:  # beyond: every pair is a neighbour
            worst = _sweep_grid(z, role, radius, slack, margin, moved, saved, candidates)
            if worst >= 0.0:
                return worst
            margin *= 4.0
    return _sweep_pairs(z, role, radius, slack, moved)


@njit(cache=True)
def into_arena(z, role, limit):
    """Put every movable robot farther than ``limit`` from the centre back on that circle."""
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = abs(z[i])
            if r > limit:
                z[i] *= limit / r


@njit(cache=True)
def project(z, role, radius, limit, tolerance, max_iterations, indexed=True):
    """Separate overlapping robots and keep them in the arena; return the sweeps used.

    ``indexed`` finds pairs through the spatial grid, else by scanning all
    pairs: the two give identical positions, bit for bit.
    """
    n = z.size
    moved = np.zeros(n)
    saved = np.empty(n, dtype=np.complex128)
    candidates = np.empty(n, dtype=np.int64)
    into_arena(z, role, limit)
    for sweep in range(max_iterations):
        worst = _sweep(z, role, radius, 0.5 * tolerance, limit, indexed, moved, saved, candidates)
        into_arena(z, role, limit)
        if worst <= tolerance:
            return sweep + 1
    return max_iterations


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


@njit(cache=True)
def max_overlap_indexed(z, role, radius):
    """:func:`max_overlap` through the spatial grid: the same value in O(N) for sparse swarms."""
    worst = 0.0
    contact = 2.0 * radius
    grid = spatial.build(z, role != ABSENT, contact)
    candidates = np.empty(z.size, dtype=np.int64)
    for i in range(z.size):
        if role[i] == ABSENT:
            continue
        for k in range(spatial.neighbours(grid, z[i], i, candidates)):
            j = candidates[k]
            if role[i] == OBSTACLE and role[j] == OBSTACLE:
                continue
            worst = max(worst, contact - abs(z[i] - z[j]))
    return worst


def roles(state: np.ndarray, removed: int, obstacles: bool) -> np.ndarray:
    """The role of each robot: removed ones are absent, or static obstacles if ``obstacles``."""
    out = np.full(state.size, MOVABLE, dtype=np.int8)
    out[state == removed] = OBSTACLE if obstacles else ABSENT
    return out
