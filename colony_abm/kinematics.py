"""One kinematic step: plan, move, project, charge the motion, detect arrivals.

Every metre a robot moves in a step, whether by its own motion or by being
pushed aside in the safety step, is added to its energy deficit (at
``cost_per_metre``) and to its odometer.

The whole step is one compiled call (:func:`step`): for the paper's 12 robots
the cost of a call is dominated by dispatch, so the kernel takes few
arguments: the swarm's blocks (see :class:`colony_abm.robots.Swarm`) and its constants,
packed in one array built by :func:`constants`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from colony_abm import foraging
from colony_abm.separation import MOVABLE, project, project_restless

# indices into the constants array
HORIZON, DT, NEST, EDGE, COST, RADIUS, TOLERANCE, MAX_SWEEPS, POLAR, INDEXED = range(10)


def constants(scenario, dt: float) -> np.ndarray:
    """The step's constants, in the order of the index names above."""
    r = scenario.robots
    return np.array([
        r.sensing_horizon, dt, scenario.arena.nest_radius,
        scenario.arena.radius - r.radius, r.cost_per_metre, r.radius,
        scenario.safety.tolerance, scenario.safety.max_iterations,
        1.0 if scenario.slips.polar_heading else 0.0,
        1.0 if indexed(scenario) else 0.0,
    ])


def indexed(scenario) -> bool:
    """Whether the step finds neighbours and sources through the grid.

    ``auto`` scans all pairs when robots x (robots + sources) <= 1,000 (the
    paper's 12 robots and 6 sources): there a scan costs less than building
    grids, and both give the same run.
    """
    index = scenario.safety.index
    if index == "auto":
        n = scenario.robots.count
        return n * (n + scenario.sources.count) > 1000
    return index == "grid"


@njit(cache=True)
def advance(z, before, want, role, deficit, odometer, restless, cost_per_metre, radius, limit,
            tolerance, max_iterations, indexed):
    """Apply ``want``, run the safety projection, charge the distance; return sweeps used.

    ``restless`` carries the grid projection's knowledge of who moved from one step to the next.
    """
    for i in range(z.size):
        before[i] = z[i]
        if role[i] == MOVABLE and want[i] != 0.0:
            z[i] += want[i]
            restless[i] = True
    if indexed:
        sweeps = project_restless(z, role, radius, limit, tolerance, max_iterations, restless)
    else:
        sweeps = project(z, role, radius, limit, tolerance, max_iterations, False)
    for i in range(z.size):
        if role[i] == MOVABLE:
            moved = abs(z[i] - before[i])
            deficit[i] += cost_per_metre * moved
            odometer[i] += moved
    return sweeps


@njit(cache=True)
def step(points, reals, codes, flags, event_source, sources, c):
    """One whole kinematic step on the swarm's blocks; return (sweeps used, total deficit, events raised).

    The blocks are :class:`colony_abm.robots.Swarm`'s, row by row:
    ``points`` = (z, memory, wanted displacement, position before), ``reals``
    = (deficit, odometer, maximum speed, decision draws, walk draws),
    ``codes`` = (state, role, event), ``flags`` = (has memory, restless). The
    step fills ``event`` with foraging.PICKUP / foraging.ARRIVE codes
    (``event_source`` for pick-ups); ``restless`` is the separation's memory
    of who moved (all True before the first step).
    """
    z, memory, want, before = points[0], points[1], points[2], points[3]
    deficit, odometer, speed, walk_u = reals[0], reals[1], reals[2], reals[4]
    state, role, event = codes[0], codes[1], codes[2]
    has_memory, restless = flags[0], flags[1]
    indexed = c[INDEXED] > 0.0
    foraging.plan(z, state, memory, has_memory, sources, walk_u, c[HORIZON], speed, c[DT],
                  c[RADIUS], c[NEST], c[EDGE], c[POLAR] > 0.0, indexed, want, event, event_source)
    sweeps = advance(z, before, want, role, deficit, odometer, restless, c[COST], c[RADIUS], c[EDGE],
                     c[TOLERANCE], int(c[MAX_SWEEPS]), indexed)
    foraging.arrivals(z, state, c[NEST], event)
    total = 0.0
    raised = 0
    for i in range(z.size):
        total += deficit[i]
        if event[i] != foraging.NOTHING:
            raised += 1
    return sweeps, total, raised
