"""One kinematic step: plan, move through the safety step, charge the motion, detect arrivals.

The safety step is the scenario's ``safety.filter``: ``cbf``, the published
simulation's velocity filter (:mod:`colony_abm.core.motion.barrier`), or ``overlap``, a
free move followed by the overlap projection (:mod:`colony_abm.core.motion.separation`).
Every metre a robot moves in a step, whether by its own motion or by being
pushed aside in the safety step, is added to its energy deficit (at
``cost_per_metre``) and to its odometer. A returning robot arrives where it
stands after the move (``timing.delivery = "on_entry"``) or where it stood at
the step's start (``"next_step"``: the published simulation delivers one step
after the robot enters the nest, the robot making that step's move home first).

The whole step is one compiled call (:func:`step`): for the paper's 12 robots
the cost of a call is dominated by dispatch, so the kernel takes few
arguments: the swarm's blocks (see :class:`colony_abm.core.robots.Swarm`) and its constants,
packed in one array built by :func:`constants`. With the CBF filter and every robot scanned
(the paper's path) the kernel takes :func:`scanned_step`, the same step with the filter fused
into it (:func:`colony_abm.core.motion.barrier.scan`); :func:`scanned` says when.

This is the compiled form of the robots' own steps: the same rules for one robot
in plain Python, the model to read, are :meth:`colony_abm.core.robots.Robot.step`
(``engine.kind = "agents"``), equal to it bit for bit (tests/test_agents_engine.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from colony_abm.core.motion import barrier, foraging
from colony_abm.core.motion.separation import MOVABLE, project, project_restless
from colony_abm.mechanisms import hypot

# indices into the constants array
(HORIZON, DT, NEST, EDGE, COST, RADIUS, TOLERANCE, MAX_SWEEPS, POLAR, INDEXED, CBF, GAIN, LEAD, AIM,
 SEQUENTIAL, LATE) = range(16)


def constants(scenario, dt: float) -> np.ndarray:
    """The step's constants, in the order of the index names above."""
    r, safety = scenario.robots, scenario.safety
    hypot.settle()  # the kernel's abs(z) takes the compiled hypot where it is this C library's
    return np.array([
        r.sensing_horizon, dt, scenario.arena.nest_radius,
        scenario.arena.radius - r.radius, r.cost_per_metre, r.radius,
        safety.tolerance, safety.max_iterations,
        1.0 if scenario.slips.polar_heading else 0.0,
        1.0 if indexed(scenario) else 0.0,
        1.0 if safety.filter == "cbf" else 0.0, safety.gain, safety.speed_term * r.max_speed, safety.aim,
        1.0 if safety.order == "index" else 0.0,
        1.0 if scenario.timing.delivery == "next_step" else 0.0,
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
def advance(z, before, want, role, deficit, odometer, restless, speed, c, normals, rhs):
    """Move every robot through the safety step and charge the distance.

    Returns how many robots the safety step left unresolved (overlap: 1 if
    the projection ran out of sweeps; cbf: the robots whose problem was
    infeasible). ``restless`` carries the safety step's knowledge of who
    moved from one step to the next (either filter's: a run uses one);
    ``normals``, ``rhs`` are the CBF's scratch (:func:`barrier.apply_with`).
    """
    indexed = c[INDEXED] > 0.0
    for i in range(z.size):
        before[i] = z[i]
    if c[CBF] > 0.0:
        unresolved = barrier.apply_with(z, before, want, role, speed, c[DT], c[RADIUS], c[EDGE], c[GAIN], c[LEAD],
                                        c[AIM], c[SEQUENTIAL] > 0.0, indexed, restless, normals, rhs)
    else:
        unresolved = 1 if _overlap(z, want, role, restless, c, indexed) > int(c[MAX_SWEEPS]) else 0
    for i in range(z.size):
        if role[i] == MOVABLE:
            moved = 0.0 if z[i] == before[i] else hypot.absolute(z[i] - before[i])  # abs(0j) without the hypotenuse
            deficit[i] += c[COST] * moved
            odometer[i] += moved
    return unresolved


@njit(cache=True)
def _overlap(z, want, role, restless, c, indexed):
    """Apply ``want``, then the overlap projection; return the sweeps used."""
    for i in range(z.size):
        if role[i] == MOVABLE and want[i] != 0.0:
            z[i] += want[i]
            restless[i] = True
    if indexed:
        return project_restless(z, role, c[RADIUS], c[EDGE], c[TOLERANCE], int(c[MAX_SWEEPS]), restless)
    return project(z, role, c[RADIUS], c[EDGE], c[TOLERANCE], int(c[MAX_SWEEPS]), False)


@njit(cache=True)
def scanned(c):
    """Whether :func:`scanned_step` is this run's step: the CBF filter, every robot scanned (no grid)."""
    return c[CBF] > 0.0 and not c[INDEXED] > 0.0


@njit(cache=True, inline="always")
def scanned_step(points, reals, codes, flags, event_source, sources, c, normals, rhs):
    """:func:`step` when :func:`scanned`: the same operations in the same order, the filter fused into it.

    For the paper's 12 robots the general step's chain of calls (advance, barrier.apply_with, _apply,
    _sweep, then per robot _velocity, _gather) costs about as much as its arithmetic; here the plan is
    one call, the filter (:func:`colony_abm.core.motion.barrier.scan`) and this step compiled into the
    kernel's loop (``inline="always"``: a step then passes no arrays at all but the planner's and the
    solver's). Bit for bit :func:`step`'s (tests/test_barrier.py).
    """
    z, memory, want, before = points[0], points[1], points[2], points[3]
    deficit, odometer, speed, walk_u = reals[0], reals[1], reals[2], reals[4]
    state, role, event = codes[0], codes[1], codes[2]
    has_memory, restless = flags[0], flags[1]
    foraging.plan(z, state, memory, has_memory, sources, walk_u, c[HORIZON], speed, c[DT],
                  c[RADIUS], c[NEST], c[EDGE], c[POLAR] > 0.0, False, want, event, event_source)
    for i in range(z.size):
        before[i] = z[i]
    unresolved = barrier.scan(z, before, want, role, speed, c[DT], c[RADIUS], c[EDGE], c[GAIN], c[LEAD], c[AIM],
                              c[SEQUENTIAL] > 0.0, restless, normals, rhs)
    home = before if c[LATE] > 0.0 else z
    total = 0.0
    raised = 0
    for i in range(z.size):  # robot by robot: advance's charge, arrivals' test, then step's totals
        if role[i] == MOVABLE:
            moved = 0.0 if z[i] == before[i] else hypot.absolute(z[i] - before[i])
            deficit[i] += c[COST] * moved
            odometer[i] += moved
        if state[i] == foraging.RETURN and event[i] == foraging.NOTHING and foraging.inside(home[i], c[NEST]):
            event[i] = foraging.ARRIVE
        total += deficit[i]
        if event[i] != foraging.NOTHING:
            raised += 1
    return unresolved, total, raised


@njit(cache=True)
def step(points, reals, codes, flags, event_source, sources, c, normals, rhs):
    """One whole kinematic step on the swarm's blocks; return (robots unresolved, total deficit, events raised).

    The blocks are :class:`colony_abm.core.robots.Swarm`'s, row by row:
    ``points`` = (z, memory, wanted displacement, position before), ``reals``
    = (deficit, odometer, maximum speed, decision draws, walk draws),
    ``codes`` = (state, role, event), ``flags`` = (has memory, restless). The
    step fills ``event`` with foraging.PICKUP / foraging.ARRIVE codes
    (``event_source`` for pick-ups); ``restless`` is the separation's memory
    of who moved (all True before the first step). ``normals``, ``rhs``: the
    CBF's scratch, room for n + 1 constraints (:func:`barrier.apply_with`).
    """
    z, memory, want, before = points[0], points[1], points[2], points[3]
    deficit, odometer, speed, walk_u = reals[0], reals[1], reals[2], reals[4]
    state, role, event = codes[0], codes[1], codes[2]
    has_memory, restless = flags[0], flags[1]
    indexed = c[INDEXED] > 0.0
    foraging.plan(z, state, memory, has_memory, sources, walk_u, c[HORIZON], speed, c[DT],
                  c[RADIUS], c[NEST], c[EDGE], c[POLAR] > 0.0, indexed, want, event, event_source)
    unresolved = advance(z, before, want, role, deficit, odometer, restless, speed, c, normals, rhs)
    foraging.arrivals(before if c[LATE] > 0.0 else z, state, c[NEST], event)
    total = 0.0
    raised = 0
    for i in range(z.size):
        total += deficit[i]
        if event[i] != foraging.NOTHING:
            raised += 1
    return unresolved, total, raised
