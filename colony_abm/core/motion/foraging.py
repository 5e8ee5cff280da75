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


@njit(cache=True)
def _toward(delta: complex, reach: float) -> complex:
    """The displacement along ``delta``, capped at length ``reach``."""
    d = abs(delta)
    if d <= reach:
        return delta
    return delta * (reach / d)


@njit(cache=True)
def _nearest(p: complex, sources: np.ndarray) -> tuple[int, float]:
    best = np.inf
    index = -1
    for j in range(sources.size):
        d = abs(sources[j] - p)
        if d < best:
            best = d
            index = j
    return index, best


@njit(cache=True)
def _source_grid(sources, cell):
    """The spatial grid of the sources that are in place (a source away is at infinity)."""
    present = np.empty(sources.size, dtype=np.bool_)
    for j in range(sources.size):
        present[j] = math.isfinite(sources[j].real)
    return spatial.build(sources, present, cell)


@njit(cache=True)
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
            if grid is None:
                j, dist = _nearest(z[i], sources)
            else:
                j, dist = spatial.nearest(grid, sources, z[i], sensed)
            fresh = False
            if dist <= horizon:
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
            if dist <= radius + reach:
                event[i] = PICKUP
                event_source[i] = j
            elif dist > horizon and abs(delta) <= reach:
                has_memory[i] = False


@njit(cache=True)
def arrivals(z, state, nest_radius, event):
    """Mark ARRIVE for returning robots whose centre is inside the nest."""
    for i in range(z.size):
        if state[i] == RETURN and event[i] == NOTHING and abs(z[i]) <= nest_radius:
            event[i] = ARRIVE
