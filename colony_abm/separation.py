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
MARGIN = 3.0  # the first listing's margin, in robot radii (a first sweep rarely moves anyone farther)


@njit(cache=True)
def _unit(i: int, j: int, delta: complex, d: float) -> complex:
    """The unit vector from j to i; coincident centres get a fixed direction per pair."""
    if d > 1e-12:
        return delta / d
    angle = 2.399963229728653 * (i * 7919 + j)  # golden angle: distinct, reproducible
    return complex(math.cos(angle), math.sin(angle))


@njit(cache=True)
def _resolve(z, role, i, j, contact, slack, moved):
    """Push pair (i, j) apart if it overlaps; return the overlap (<= 0: untouched, not always exact).

    ``moved`` accumulates how far each robot has been pushed (for the grid's check).
    """
    delta = z[i] - z[j]
    if delta.real * delta.real + delta.imag * delta.imag > contact * contact * (1.0 + 1e-9):
        return -1.0  # surely apart: skip the square root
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
def into_arena(z, role, limit):
    """Put every movable robot farther than ``limit`` from the centre back on that circle."""
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = abs(z[i])
            if r > limit:
                z[i] *= limit / r


@njit(cache=True)
def _into_arena_tracked(z, role, limit, moved, dirty):
    """:func:`into_arena`, adding each robot's displacement to ``moved`` and marking it dirty."""
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = abs(z[i])
            if r > limit:
                before = z[i]
                z[i] *= limit / r
                moved[i] += abs(z[i] - before)
                dirty[i] = True


@njit(cache=True)
def project(z, role, radius, limit, tolerance, max_iterations, indexed=True):
    """Separate overlapping robots and keep them in the arena; return the sweeps used.

    ``indexed`` finds pairs through the spatial grid (:func:`_project_indexed`),
    else by scanning all pairs: the two give identical positions, bit for bit.
    """
    into_arena(z, role, limit)
    if indexed:
        return _project_indexed(z, role, radius, limit, tolerance, max_iterations)
    moved = np.zeros(z.size)
    for sweep in range(max_iterations):
        worst = _sweep_pairs(z, role, radius, 0.5 * tolerance, moved)
        into_arena(z, role, limit)
        if worst <= tolerance:
            return sweep + 1
    return max_iterations


@njit(cache=True)
def _project_indexed(z, role, radius, limit, tolerance, max_iterations):
    """The brute-force sweeps, visiting only the pairs that can overlap.

    Two rules leave a pair out, and each leaves out only pairs that the
    brute-force sweep would find apart (so would not touch):

    - near pairs: the pairs within 2 r + 2 margin of each other are listed
      (through the spatial grid) from where the robots stand at a sweep's
      start. A pair not listed started farther apart, so it is still more
      than 2 r apart while its two robots have moved less than 2 margin
      between them since the listing; :func:`_listing_holds` checks that
      after each sweep. If it does not hold, the sweep is undone and redone
      on a fresh listing from where it started (with a margin twice as wide
      if the listing was already fresh);
    - quiet pairs: a pair neither of whose robots moved since its visit in the
      previous sweep was apart then (or it would have been pushed), so it is
      apart now. A robot is dirty once it moves; a sweep visits only the
      listed pairs with a dirty robot, in the brute-force sweep's order.
    """
    n = z.size
    contact = 2.0 * radius
    present = role != ABSENT
    moved = np.zeros(n)
    dirty = present.copy()
    flags = np.zeros((2, n), dtype=np.bool_)  # touched, moved in this sweep
    saved = z.copy()
    saved_dirty = dirty.copy()
    buffer = np.empty(n, dtype=np.int64)
    margin = MARGIN * radius
    origin = z.copy()
    grid, near = _near_pairs(z, present, contact + 2.0 * margin)
    fresh = True
    sweep = 0
    while sweep < max_iterations:
        saved[:] = z
        saved_dirty[:] = dirty
        worst = _sweep_near(z, role, contact, 0.5 * tolerance, near, moved, dirty, flags)
        if not _listing_holds(origin, grid, moved, contact, margin, buffer):
            z[:] = saved
            moved[:] = 0.0
            dirty[:] = saved_dirty
            if fresh:
                margin *= 2.0
            origin[:] = z
            grid, near = _near_pairs(z, present, contact + 2.0 * margin)
            fresh = True
            continue
        fresh = False
        _into_arena_tracked(z, role, limit, moved, dirty)
        sweep += 1
        if worst <= tolerance:
            return sweep
    return max_iterations


@njit(cache=True)
def _listing_holds(origin, grid, moved, contact, margin, buffer):
    """Whether no pair left out of the listing can have come within ``contact``.

    A pair left out started more than contact + 2 margin apart (at ``origin``);
    it may have closed in by the distance its two robots moved. Only a robot
    that moved at least ``margin`` can be part of such a pair: each of those is
    checked against every robot within reach, pair by pair.
    """
    reach = contact + 2.0 * margin
    farthest = moved.max()
    if farthest < 0.999 * margin:
        return True
    inv = grid[4]
    for x in range(origin.size):
        if moved[x] < 0.999 * margin:
            continue
        k = math.ceil((contact + moved[x] + farthest) * inv)
        if 2 * k + 1 > 64:  # too far to check locally: take a wider margin
            return False
        count = spatial.block(grid, grid[2][x], grid[3][x], k, -1, buffer)
        for m in range(count):
            y = buffer[m]
            d = abs(origin[x] - origin[y])
            if y != x and d > reach and d <= 1.001 * (contact + moved[x] + moved[y]):
                return False
    return True


@njit(cache=True)
def _near_pairs(z, present, reach):
    """The grid of cell ``reach``, and each robot's neighbours within ``reach``, ascending.

    The neighbours are (start, forward, items): robot i's are
    ``items[start[i]:start[i + 1]]``, and those after it (j > i) begin at
    ``forward[i]``. Each pair is found once, from the lower of its two cells
    in a half stencil, and filed under both robots.
    """
    n = z.size
    grid = spatial.build(z, present, reach)
    table, order, cx, cy, _ = grid
    listed = reach * reach * (1.0 + 1e-9)  # a pair not listed is surely farther than reach
    mask = table.size - 2
    first = np.empty(max(16, 4 * n), dtype=np.int64)
    second = np.empty(first.size, dtype=np.int64)
    pairs = 0
    for i in range(n):
        if not present[i]:
            continue
        for dx, dy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
            qx, qy = cx[i] + dx, cy[i] + dy
            b = spatial.bucket(qx, qy, mask)
            for m in range(table[b], table[b + 1]):
                j = order[m]
                if cx[j] != qx or cy[j] != qy or (dx == 0 and dy == 0 and j <= i):
                    continue
                delta = z[i] - z[j]
                if delta.real * delta.real + delta.imag * delta.imag <= listed:
                    if pairs == first.size:
                        first = _grown(first, pairs)
                        second = _grown(second, pairs)
                    first[pairs] = i
                    second[pairs] = j
                    pairs += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for p in range(pairs):
        start[first[p] + 1] += 1
        start[second[p] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:n].copy()
    items = np.empty(2 * pairs, dtype=np.int64)
    for p in range(pairs):
        i, j = first[p], second[p]
        items[fill[i]] = j
        fill[i] += 1
        items[fill[j]] = i
        fill[j] += 1
    forward = np.empty(n, dtype=np.int64)
    for i in range(n):
        row = items[start[i]:start[i + 1]]
        spatial.insertion_sort(row, row.size)
        forward[i] = start[i]
        while forward[i] < start[i + 1] and items[forward[i]] < i:
            forward[i] += 1
    return grid, (start, forward, items)


@njit(cache=True)
def _grown(a, used):
    out = np.empty(2 * a.size, dtype=a.dtype)
    out[:used] = a[:used]
    return out


@njit(cache=True)
def _sweep_near(z, role, contact, slack, near, moved, dirty, flags):
    """One sweep over the listed pairs (i < j, ascending) that have a dirty robot.

    On return ``dirty`` marks the robots this sweep moved: the next sweep's dirty set.
    """
    start, forward, items = near
    touched, now = flags[0], flags[1]
    touched[:] = False
    now[:] = False
    for x in range(z.size):
        if dirty[x]:
            for k in range(start[x], start[x + 1]):
                touched[items[k]] = True
    worst = 0.0
    for i in range(z.size):
        if not (dirty[i] or touched[i]):
            continue
        for k in range(forward[i], start[i + 1]):
            j = items[k]
            if not (dirty[i] or dirty[j]) or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                continue
            overlap = _resolve(z, role, i, j, contact, slack, moved)
            if overlap > 0.0:
                worst = max(worst, overlap)
                _pushed(i, role, near, dirty, flags)
                _pushed(j, role, near, dirty, flags)
    dirty[:] = now
    return worst


@njit(cache=True)
def _pushed(x, role, near, dirty, flags):
    """Robot x was pushed (if movable): it is dirty, and its neighbours' pairs with it count."""
    if role[x] != MOVABLE:
        return
    flags[1][x] = True
    if not dirty[x]:
        dirty[x] = True
        start, _, items = near
        for k in range(start[x], start[x + 1]):
            flags[0][items[k]] = True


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
