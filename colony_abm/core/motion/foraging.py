"""Where each active robot wants to go this step (docs/model.md, Robots).

Forage, in order:

1. a source within the sensing horizon h: head for the nearest, forget the memory;
2. else a remembered point: head for it;
3. else a fresh random-walk point, h away in a uniformly random direction,
   moved radially into the annulus between the nest and the arena edge;
4. the nearest source within r + v_i dt: move toward it and pick it up;
5. the remembered point within v_i dt: move onto it and clear the memory.

Return: head straight for the colony centre. Survey: head for the remembered
point (the target cell's centre, set by :mod:`colony_abm.core.tasks.allocation`). Idle
robots want to stay put.
Every wanted displacement is at most v_i dt long (v_i: robot i's own maximum speed). Randomness comes in as
pre-drawn uniforms, one per robot per step, so the kernel is a pure function
of its arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm.core.motion import spatial
from colony_abm.core.world.switching import State
from colony_abm.mechanisms import hypot

FORAGE = int(State.FORAGE)
RETURN = int(State.RETURN)
SURVEY = int(State.SURVEY)

NOTHING = 0
PICKUP = 1
ARRIVE = 2


@njit(cache=True)
def clamp_radius(p: complex, inner: float, outer: float) -> complex:
    """Move ``p`` along its ray from the origin into the annulus inner..outer."""
    r = abs(p)
    if r < 1e-12:
        return complex(inner, 0.0)
    if r < inner:
        return p * (inner / r)
    if r > outer:
        return p * (outer / r)
    return p


@njit(cache=True, inline="always")
def _within(delta: complex, reach: float) -> bool:
    """abs(delta) <= reach, the hypotenuse taken only when the squared length cannot tell.

    The squared length is within 3e-16 of |delta|^2 and the C library's ``hypot`` within an
    ulp of |delta|, so a margin of 1e-12 either side decides for both (when no square under-
    or overflows: ``reach`` between 1e-100 and 1e100, else the hypotenuse).
    """
    if 1e-100 < reach < 1e100:
        d2 = delta.real * delta.real + delta.imag * delta.imag
        r2 = reach * reach
        if d2 < r2 * (1.0 - 1e-12):
            return True
        if d2 > r2 * (1.0 + 1e-12):
            return False
    return hypot.absolute(delta) <= reach


@njit(cache=True, inline="always")
def _toward(delta: complex, reach: float) -> complex:
    """The displacement along ``delta``, capped at length ``reach``."""
    if _within(delta, reach):
        return delta
    return delta * (reach / hypot.absolute(delta))


@njit(cache=True)
def _nearest(p: complex, sources: np.ndarray) -> tuple[int, float]:
    """The first source of least distance abs(sources[j] - p) and that distance ((-1, inf) if none is finite)."""
    j = _nearest_index(p, sources)
    return j, abs(sources[j] - p) if j >= 0 else np.inf


@njit(cache=True, inline="always")
def _nearest_index(p: complex, sources: np.ndarray) -> int:
    """The first source of least distance abs(sources[j] - p) (-1 if none is finite).

    The hypotenuse is taken only when several sources' squared distances lie within 1e-12 of the
    least (by :func:`_within`'s margins the others are surely farther: never the first nearest).
    """
    least = np.inf
    index = -1
    tied = False
    for j in range(sources.size):
        dp = sources[j] - p
        d2 = dp.real * dp.real + dp.imag * dp.imag
        if d2 < least:
            tied = d2 * (1.0 + 1e-12) >= least  # the one before it is within the band
            least = d2
            index = j
        elif not d2 > least * (1.0 + 1e-12):  # within the band, or NaN
            tied = True
    if not tied and 1e-200 < least < 1e200:
        return index
    band = least * (1.0 + 1e-12) if 1e-200 < least < 1e200 else np.inf
    best = np.inf
    index = -1
    for j in range(sources.size):
        dp = sources[j] - p
        if not dp.real * dp.real + dp.imag * dp.imag > band:
            d = abs(dp)
            if d < best:
                best = d
                index = j
    return index


@njit(cache=True)
def _source_grid(sources, cell):
    """The spatial grid of the sources that are in place (a source away is at infinity)."""
    present = np.empty(sources.size, dtype=np.bool_)
    for j in range(sources.size):
        present[j] = math.isfinite(sources[j].real)
    return spatial.build(sources, present, cell)


@njit(cache=True, inline="always")
def plan(z, state, memory, has_memory, sources, walk_u, horizon, speed, dt, radius,
         nest_radius, edge_radius, polar_heading, indexed, want, event, event_source):
    """Fill ``want`` (wanted displacements) and ``event`` (PICKUP with its source).

    Robot i moves at most ``speed[i] * dt`` and picks up within
    ``radius + speed[i] * dt``. ``memory`` and ``has_memory`` are updated in
    place: rules 1, 3 and 5. ``indexed`` finds the nearest source through a
    grid of cell side max(h, largest pick-up reach): only sources that near
    matter to any rule, and ties go to the lowest index either way, so both
    paths plan the same step. ``polar_heading`` reproduces the published slip:
    a fresh walk point is headed for along its polar angle seen from the origin.
    """
    sensed = horizon
    for i in range(z.size):
        sensed = max(sensed, radius + speed[i] * dt)
    if indexed:
        _plan_all(_source_grid(sources, sensed), sensed, z, state, memory, has_memory, sources, walk_u,
                  horizon, speed, dt, radius, nest_radius, edge_radius, polar_heading, want, event, event_source)
    else:  # no grid to build: the paper's 6 sources are scanned
        _plan_all(None, sensed, z, state, memory, has_memory, sources, walk_u, horizon, speed, dt, radius,
                  nest_radius, edge_radius, polar_heading, want, event, event_source)


@njit(cache=True)
def _plan_all(grid, sensed, z, state, memory, has_memory, sources, walk_u, horizon, speed, dt, radius,
              nest_radius, edge_radius, polar_heading, want, event, event_source):
    """:func:`plan`'s loop; ``grid`` is the sources' grid, or None to scan every source.

    Numba compiles one version for each (the ``is None`` branch is resolved at compile time).
    """
    for i in range(z.size):
        want[i] = 0.0
        event[i] = NOTHING
        s = state[i]
        reach = speed[i] * dt
        if s == RETURN:
            want[i] = _toward(-z[i], reach)
        elif s == SURVEY:
            if has_memory[i]:
                want[i] = _toward(memory[i] - z[i], reach)
        elif s == FORAGE:
            if grid is None:  # the nearest's distance tested through its squared length (_within)
                j = _nearest_index(z[i], sources)
                offset = sources[j] - z[i] if j >= 0 else complex(np.inf, np.inf)
                near = _within(offset, horizon)
                picks = _within(offset, radius + reach)
            else:
                j, dist = spatial.nearest(grid, sources, z[i], sensed)
                near, picks = dist <= horizon, dist <= radius + reach
            fresh = False
            if near:
                target = sources[j]
                has_memory[i] = False
            elif has_memory[i]:
                target = memory[i]
            else:
                angle = 2.0 * math.pi * walk_u[i]
                step = complex(horizon * math.cos(angle), horizon * math.sin(angle))
                target = clamp_radius(z[i] + step, nest_radius, edge_radius)
                memory[i] = target
                has_memory[i] = True
                fresh = True
            delta = target - z[i]
            if fresh and polar_heading:
                phase = math.atan2(target.imag, target.real)
                want[i] = complex(reach * math.cos(phase), reach * math.sin(phase))
            else:
                want[i] = _toward(delta, reach)
            if picks:
                event[i] = PICKUP
                event_source[i] = j
            elif not near and _within(delta, reach):
                has_memory[i] = False


@njit(cache=True, inline="always")
def arrivals(z, state, nest_radius, event):
    """Mark ARRIVE for returning robots whose centre is inside the nest."""
    for i in range(z.size):
        if state[i] == RETURN and event[i] == NOTHING and inside(z[i], nest_radius):
            event[i] = ARRIVE


@njit(cache=True, inline="always")
def inside(p: complex, nest_radius: float) -> bool:
    """Whether a robot at ``p`` is in the nest (abs(p) <= ``nest_radius``): where a returning robot arrives."""
    return _within(p, nest_radius)
