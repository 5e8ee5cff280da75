"""The steps between events, in one compiled call.

Most steps of a run change nothing that Python must see: no robot is drafted,
picks up or arrives, the colony does not fail, nothing is scheduled. For
those :func:`run` does all of a step in compiled code, in the order the
SimPy phases give (:mod:`colony_abm.core.clock.processes`): the step's uniform
draws from the model's own generator (:mod:`colony_abm.core.world.draws`), the
signal broadcast at its start, the idle robots' decisions (a compiled rule,
:mod:`colony_abm.mechanisms.compiled`), the kinematic step
(:func:`colony_abm.core.motion.kinematics.step`), the trickle loss, and the step's
timeseries row. It returns at the first step in which something happens,
at the point where it happens:

- ``DECIDE``: at step s, its uniforms drawn, Python must decide (a mechanism
  without a compiled rule, a centralised epoch that may send robots: the kernel
  passes one that surely sends nobody, :func:`central_params`) or draft before the move;
- ``TICKED``: step s's move is done and Python has work: drafts it decided,
  made after the move, pick-ups or arrivals, the failure, a snapshot, or an
  event that SimPy has scheduled at this very instant;
- ``TRICKLED``: step s's trickle loss made the colony fail;
- ``DONE``: every step before s is complete; step s is the next SimPy event's
  (or the horizon).

Steps before ``t_next`` (the time of the next event SimPy has scheduled)
are the kernel's; it never starts a step at or after it, so SimPy still
orders everything that happens at an instant. Each value is computed with
the same operations as the Python phases, so a run is the same, bit for
bit, however its steps are taken.

The kernel's own drafts (its compiled rule's, or with several tasks the authority's plan of an
epoch, :func:`colony_abm.core.tasks.allocation.send`; made after the move: ``timing.draft_moves =
"next_step"``, the broadcast signal), the pick-ups of a colony whose sources stay in place
(``sources.replacement = "same_place"``, no delay; one task, broadcast) and, under a compiled
rule, the robots' own thresholds or the authority, the deliveries (a robot's re-decision is that
rule's or its threshold's; the authority's robots idle) are no reason to return: it makes
them itself, in the order Python would (the step's drafts, its pick-ups in index order, then
its deliveries in index order, as SimPy's TICK and DELIVERY order them), drawing from the run's
generator where Python would (a pick-up's remembered place:
:func:`colony_abm.core.world.draws.normal`; a re-decision: a uniform), writing each event as the
event log's row (:data:`EVENT_COLUMNS`), and :meth:`Kernel.run` hands those rows to the event log
as one block and puts the counts on the next return, as
:meth:`colony_abm.core.model.ColonyModel.switch` and ``deliver`` would have at that step.
Python keeps a step whose events it must order: drafts it holds for after the move (then that
step's pick-ups and deliveries are Python's too), a delivery that would make the colony fail,
or a step whose switches would not fit the kernel's log.

What the kernel reads and writes is one structure, :class:`KernelState`
(a Numba structref of the run's arrays, :data:`FIELDS`), bound once per run by
:class:`Kernel` from the model's public attributes; a call takes it and
where to start, five arguments in all.
"""

from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from numba.core import types
from numba.experimental import structref

from colony_abm.core.information import beliefs
from colony_abm.core.motion import foraging, kinematics
from colony_abm.core.tasks import allocation as tasks
from colony_abm.core.world import draws
from colony_abm.core.world.switching import State
from colony_abm.mechanisms import compiled, hypot
from colony_abm.mechanisms.centralised import CentralisedMILP
from colony_abm.runtime.lending import held, lent

if TYPE_CHECKING:
    from colony_abm.core.model import ColonyModel

IDLE, FORAGE, RETURN, SURVEY = int(State.IDLE), int(State.FORAGE), int(State.RETURN), int(State.SURVEY)
# the events the kernel makes itself, as the event log's rows (colony_abm.core.recording.EventLog.extend: t,
# robot, kind, from state, to state, amount; -1 for no state): their kinds, as codes of recording.EVENT_KINDS
# (tests/test_advance.py checks they agree); SURVEY_START: a robot the authority sent to survey
EVENT_COLUMNS = 6
DRAFT, PICKUP, DELIVER_IDLE, DELIVER_FORAGE, DELIVERY, SURVEY_START = 0, 1, 2, 3, 4, 8

# where a call starts: a step's beginning, its move (Python has decided), or its trickle (its tick is done)
START, MOVE, TRICKLE = 0, 1, 2
# why a call returns (see the module docstring)
DONE, DECIDE, TICKED, TRICKLED = 0, 1, 2, 3
# who decides: the compiled rule, Python at every step, Python when some robot is idle, the authority at
# epochs, each idle robot by its own threshold (compiled), the compiled rule on each robot's own belief,
# or several tasks' compiled start of step (the survey's step and the multi-task rule, the robots' thresholds or
# the authority's epochs, core/tasks/allocation.py: params is then the survey's state array)
RULE, ASK_ALWAYS, ASK_IF_IDLE, CENTRAL, THRESHOLDS, BELIEF_RULE, TASKS = 0, 1, 2, 3, 4, 5, 6
# whose deliveries the kernel makes (a picking kernel): a delivering robot re-decides by the compiled rule or its
# own threshold, or idles (the authority's robots)
DELIVERING = (RULE, CENTRAL, THRESHOLDS)

# the state a call reads and writes (Python's attributes, copied in and out)
LEVEL, DEFICITS, LAST_P, SIGNAL_N, SIGNAL_THETA, UNRESOLVED, NEXT_EPOCH, N_IDLE, N_FORAGE, N_RETURN, ROWS = range(11)
PENDING = 11  # written by a TICKED return: whether robots were drafted in its step (the kernel's, or held)
SWITCHES = 12  # the events the kernel made itself since the call began (rows of ``switches``), for Python to log
PASSED = 13  # the authority's epochs the kernel passed since the call began (each sent nobody)
SLOTS = 14
# the run's settings (PICKS, DELIVERS: whether the kernel picks up, delivers itself; NOISE: sources.memory_noise;
# SOURCE: a source's energy; RESTS: a robot idles after a delivery; DOUBLE: slips.double_count)
(CAPACITY, RATE, DT, MODE, CODE, AT_START, LATER, EVERY, STEPS, PICKS, NOISE, DELIVERS, SOURCE, RESTS,
 DOUBLE) = range(15)

# the kernel's state, field by field (see KernelState)
FIELDS = ("points", "reals", "codes", "flags", "event_source", "sources", "constants", "bits", "scalars",
          "settings", "params", "drafted", "marks", "energy", "table", "extra", "belief_settings", "beliefs",
          "history", "given", "scratch", "lost", "switches")


@structref.register
class KernelStateType(types.StructRef):
    """The Numba type of :class:`KernelState`: its fields typed as the arrays bound to them."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


class KernelState(structref.StructRefProxy):
    """Everything :func:`run` reads and writes, bound once per run (:func:`bind`), as references to the arrays.

    The swarm's blocks (``points``, ``reals``, ``codes``, ``flags``, ``event_source``:
    :class:`colony_abm.core.robots.Swarm`), the sources' positions, the kinematic
    ``constants`` (:func:`colony_abm.core.motion.kinematics.constants`), the generator's
    ``bits`` (:func:`colony_abm.core.world.draws.source`), the ``scalars`` copied in and
    out around a call (LEVEL ... PENDING), the run's ``settings`` (CAPACITY ... STEPS), the
    decision's ``params``, the robots the rule ``drafted``, the steps whose row Python
    writes (``marks``), the system ``energy`` after every step, the recorder's ``table``
    and ``extra`` columns, the beliefs' arrays (``belief_settings``, ``beliefs``,
    ``history``, ``given``, ``scratch``, ``lost``: :mod:`colony_abm.core.information.beliefs`),
    and the events the kernel made itself (``switches``: the event log's rows, :data:`EVENT_COLUMNS`
    wide; ``scalars[SWITCHES]`` of them).
    """


structref.define_constructor(KernelState, KernelStateType, list(FIELDS))
structref.define_boxing(KernelStateType, KernelState)


@njit(cache=True)
def bind(points, reals, codes, flags, event_source, sources, constants, bits, scalars, settings, params, drafted,
         marks, energy, table, extra, belief_settings, beliefs, history, given, scratch, lost, switches):
    """The arrays as one :class:`KernelState` (in :data:`FIELDS` order); compiled and cached, as the kernel is."""
    return KernelState(points, reals, codes, flags, event_source, sources, constants, bits, scalars, settings,
                       params, drafted, marks, energy, table, extra, belief_settings, beliefs, history, given,
                       scratch, lost, switches)


@njit(cache=True)
def run(k, phase, hold, t_next, st):
    """:func:`_run` with the safety filter's scratch made once per call (room for n + 1 constraints), lent."""
    n = st.drafted.size
    normals, rhs = np.empty(n + 1, dtype=np.complex128), np.empty(n + 1)
    out = _run(k, phase, hold, t_next, st, lent(normals), lent(rhs))
    held(normals, rhs)  # their owners alive until _run has returned
    return out


@njit(cache=True)
def _run(k, phase, hold, t_next, st, normals, rhs):
    """Run from step ``k`` (at ``phase``) on the kernel's state ``st`` until something happens; return (step, why).

    ``phase`` START begins step k, MOVE begins at its move (Python decided:
    ``hold`` if it drafts after the move), TRICKLE at its trickle loss (its
    tick done, Python's part of it too). ``st.marks[s]``
    asks for step s's row to be written by Python (a snapshot is due).
    ``st.energy`` is the system energy after every step, ``st.table`` the
    recorder's rows (``st.scalars[ROWS]`` of them written). Unless the run is
    ``broadcast``, each step starts by updating the robots' beliefs
    (:func:`colony_abm.core.information.beliefs.update`: ``belief_settings`` its settings and
    statistics, ``beliefs`` the beliefs, ``history`` the messages in flight,
    ``given`` a given graph, ``scratch`` room for the step's graph, ``lost`` the lost messages) and writes its
    statistics into ``extra``, the recorder's belief columns. ``normals``, ``rhs``: the safety filter's
    scratch (:func:`colony_abm.core.motion.barrier.apply_with`).
    """
    # every array lent (colony_abm.runtime.lending): st owns them for the whole call
    points, reals, codes, flags = lent(st.points), lent(st.reals), lent(st.codes), lent(st.flags)
    event_source, sources, c, bits = lent(st.event_source), lent(st.sources), lent(st.constants), lent(st.bits)
    state, settings, params, drafted = lent(st.scalars), lent(st.settings), lent(st.params), lent(st.drafted)
    marks, energy, table, extra = lent(st.marks), lent(st.energy), lent(st.table), lent(st.extra)
    bset, brows, history, given = lent(st.belief_settings), lent(st.beliefs), lent(st.history), lent(st.given)
    scratch, lost, switches = lent(st.scratch), lent(st.lost), lent(st.switches)
    n = drafted.size
    capacity, rate, dt = settings[CAPACITY], settings[RATE], settings[DT]
    mode, code, later = int(settings[MODE]), int(settings[CODE]), settings[LATER] > 0.0
    steps, every = int(settings[STEPS]), int(settings[EVERY])
    per_robot = mode == ASK_IF_IDLE or mode == THRESHOLDS  # robots decide one by one: none idle, no decision
    level, deficits = state[LEVEL], state[DEFICITS]
    idle, forage, back = int(state[N_IDLE]), int(state[N_FORAGE]), int(state[N_RETURN])
    status, decision_u = codes[0], reals[3]
    informed = bset[beliefs.MODEL] != beliefs.BROADCAST
    scanned = kinematics.scanned(c)
    choice = np.empty(3)  # TASKS: a row of probabilities (idle, forage, survey)
    s = k
    while True:
        t = s * dt
        pending = hold
        if phase == START:
            if s > k and (t >= t_next or not beliefs.room_for(bset, n)):
                return s, DONE
            for r in range(3, 5):  # the decision draws, then the walk draws: Generator.random's order
                for i in range(n):
                    reals[r, i] = draws.uniform(bits)
            active = forage + back
            if settings[AT_START] > 0.0:
                state[SIGNAL_N] = active
                state[SIGNAL_THETA] = 1.0 - (level - deficits) / capacity
            if informed:
                beliefs.update(s, t, points[0], status, active, 1.0 - (level - deficits) / capacity, idle + active,
                               bset, brows, history, given, scratch, lost, bits)
            if mode == RULE:
                chance = compiled.probability(code, params, active, 1.0 - (level - deficits) / capacity,
                                              idle + active)
                state[LAST_P] = chance
                if chance > 0.0 and idle:
                    for i in range(n):
                        if status[i] == IDLE and decision_u[i] < chance:
                            drafted[i] = True
                            pending = True
                if pending and not later:
                    return s, DECIDE
            elif mode == BELIEF_RULE:
                known_n, known_theta = brows[beliefs.N], brows[beliefs.THETA]
                last_n, last_theta, chance = math.nan, math.nan, 0.0
                for i in range(n):
                    if status[i] == IDLE:
                        if known_n[i] != last_n or known_theta[i] != last_theta:  # else the last robot's chance
                            last_n, last_theta = known_n[i], known_theta[i]
                            chance = compiled.probability(code, params, last_n, last_theta, idle + active)
                        brows[beliefs.SCRATCH, i] = chance
                        if decision_u[i] < chance:
                            drafted[i] = True
                            pending = True
                if idle:
                    state[LAST_P] = beliefs.mean_exact(brows[beliefs.SCRATCH], status == IDLE)
                else:  # no one decides: the chance of a robot holding the mean belief
                    present = status != beliefs.REMOVED
                    state[LAST_P] = compiled.probability(code, params, beliefs.mean_exact(known_n, present),
                                                         beliefs.mean_exact(known_theta, present), idle + active)
                if pending and not later:
                    return s, DECIDE
            elif mode == THRESHOLDS and idle:
                signal = 1.0 - (1.0 - (level - deficits) / capacity)  # 1 - theta, as the mechanism computes it
                responding = 0
                for i in range(n):
                    if status[i] == IDLE:
                        if informed:
                            signal = 1.0 - brows[beliefs.THETA, i]
                        chance = 1.0 if signal < params[i] else 0.0
                        responding += int(chance)
                        if decision_u[i] < chance:
                            drafted[i] = True
                            pending = True
                state[LAST_P] = responding / idle
                if pending and not later:
                    return s, DECIDE
            elif mode == TASKS:
                # the authority's epoch planned here when its drafts can be made after the move, logged in full
                plans = later and not informed and switches.shape[0] - int(state[SWITCHES]) >= 3 * n
                chance = tasks.quiet_start(params, s, dt, points[0], status, points[1], flags[0], decision_u, idle,
                                           active, 1.0 - (level - deficits) / capacity, choice, sources, drafted,
                                           plans)
                if chance == -1.0:
                    return s, DECIDE
                state[LAST_P] = chance
                if chance > 0.0 and plans and tasks.is_central(params):
                    pending = True  # the robots it sends, marked in drafted
            elif (mode == CENTRAL and t + 1e-9 < state[NEXT_EPOCH]) or (idle == 0 and per_robot):
                state[LAST_P] = math.nan  # no epoch, or no one to decide
            elif mode == CENTRAL and params.size and _sends_nobody(params, 1.0 - (level - deficits) / capacity,
                                                                   idle, active):
                state[NEXT_EPOCH] = t + params[0]  # the epoch passed as ColonyModel._assign passes it
                state[PASSED] += 1.0
                state[LAST_P] = 0.0 if idle else math.nan
            else:
                return s, DECIDE
        if phase != TRICKLE:
            if scanned:  # the CBF over every robot: the step with its filter fused (the paper's path)
                unresolved, deficits, raised = kinematics.scanned_step(points, reals, codes, flags, event_source,
                                                                       sources, c, normals, rhs)
            else:
                unresolved, deficits, raised = kinematics.step(points, reals, codes, flags, event_source, sources, c,
                                                              normals, rhs)
            if unresolved:
                state[UNRESOLVED] += 1
            state[DEFICITS] = deficits
            logged = int(state[SWITCHES])
            # every event of the step fits (a draft or a pick-up one row, a delivery two), or none is made
            room = switches.shape[0] - logged >= idle + 2 * raised
            if pending and not hold and not informed and room:
                # the kernel's own drafts, switched after the move as Python's draft() would; Python logs them
                for i in range(n):
                    if drafted[i]:
                        drafted[i] = False
                        if mode == TASKS and tasks.send(params, i, status, points[1], flags[0]):
                            _row(switches, logged, t, i, SURVEY_START, IDLE, SURVEY, math.nan)  # sent to survey
                        else:
                            status[i] = FORAGE
                            forage += 1
                            _row(switches, logged, t, i, DRAFT, IDLE, FORAGE, math.nan)
                        logged += 1
                        idle -= 1
                pending = False
            if raised and settings[PICKS] > 0.0 and not pending and room:
                # (drafts Python holds for after the move come first: then Python picks up and delivers too)
                picked = _pick_ups(t, points, reals, codes, flags, event_source, sources, c, bits, settings[NOISE],
                                   switches, logged)
                logged, forage, back, raised = logged + picked, forage - picked, back + picked, raised - picked
                if raised and settings[DELIVERS] > 0.0 and level - deficits > 0.0:
                    level, deficits, delivered, kept = _deliveries(s, points, reals, codes, flags, c, bits, settings,
                                                                   params, state, level, deficits, idle, forage,
                                                                   back, switches, logged)
                    logged, raised = logged + 2 * delivered, raised - delivered
                    idle, forage, back = idle + delivered - kept, forage + kept, back - delivered
                    state[LEVEL], state[DEFICITS] = level, deficits
            state[SWITCHES], state[N_IDLE], state[N_FORAGE], state[N_RETURN] = logged, idle, forage, back
            if pending or raised or level - deficits <= 0.0 or marks[s] or t >= t_next:
                state[PENDING] = 1.0 if pending else 0.0
                return s, TICKED
        phase, hold = START, False
        level -= rate * dt
        state[LEVEL] = level
        if level - deficits <= 0.0:
            return s, TRICKLED
        energy[s] = level - deficits
        if s % every == 0 or s == steps - 1:
            row = int(state[ROWS])
            table[row, 0], table[row, 1], table[row, 2] = t, level, deficits
            table[row, 3], table[row, 4], table[row, 5], table[row, 6] = idle, forage, back, state[LAST_P]
            for j in range(extra.shape[1]):
                extra[row, j] = bset[beliefs.ERR_N + j]
            state[ROWS] = row + 1
        s += 1
        if s >= steps:
            return s, DONE


@njit(cache=True)
def _sends_nobody(params, theta, idle, active):
    """CentralisedMILP.sends_nobody (``params``: epoch, c, kappa, lambda): its target's operations, in its order."""
    present = float(idle + active)
    gap = params[1] - params[2] - theta
    ratio = gap / params[3] if params[3] > 0 else 0.0
    if gap <= 0 or ratio <= 0:
        target = present
    else:
        target = min(present, max(0.0, float(math.ceil(-math.log(ratio) - 1.0 - 1e-9))))
    return min(target - active, float(idle)) <= 0.0


def central_params(mechanism: object) -> np.ndarray:
    """The authority's [epoch, c, kappa, lambda] when the kernel may pass its epochs that send nobody, else none."""
    if type(mechanism) is not CentralisedMILP:  # another program's sends_nobody: Python asks it
        return np.zeros(0)
    return np.array([mechanism.epoch, mechanism.cost, mechanism.kappa, mechanism.lam], dtype=np.float64)


@njit(cache=True)
def _row(rows, at, t, robot, kind, src, dst, amount):
    """Write the event log's row ``at`` of ``rows``: (t, robot, kind, from state, to state, amount)."""
    rows[at, 0], rows[at, 1], rows[at, 2] = t, robot, kind
    rows[at, 3], rows[at, 4], rows[at, 5] = src, dst, amount


@njit(cache=True)
def _pick_ups(t, points, reals, codes, flags, event_source, sources, c, bits, noise, switches, logged):
    """Every pick-up of the step at time t, in index order, as ColonyModel's pick-up makes it; return how many.

    The robot returns, remembering its source's place with the memory noise (two standard normals from the
    run's generator, as ``rng.standard_normal(2)`` draws them), brought back within the arena's edge; its
    switch is written into ``switches`` (from row ``logged``, as the event log's row) for Python to log. The
    source stays (same place, no delay: the only case the kernel picks up for).
    """
    status, event, memory, has_memory = codes[0], codes[2], points[1], flags[0]
    edge = c[kinematics.EDGE]
    picked = 0
    for i in range(status.size):
        if event[i] != foraging.PICKUP:
            continue
        src = sources[event_source[i]]
        scale = noise * hypot.absolute(src)
        a = draws.normal(bits)
        b = draws.normal(bits)
        remembered = src + complex(a * scale, b * scale)
        far = hypot.absolute(remembered)
        if far > edge:
            remembered *= edge / far
        memory[i] = remembered
        has_memory[i] = True
        status[i] = RETURN
        event[i] = foraging.NOTHING
        _row(switches, logged + picked, t, i, PICKUP, FORAGE, RETURN, math.nan)
        picked += 1
    return picked


@njit(cache=True)
def _deliveries(s, points, reals, codes, flags, c, bits, settings, params, state, level, deficits, idle, forage, back,
                switches, logged):
    """Every delivery of step s, in index order, as ColonyModel.deliver makes it; return (J, deficits, made, kept).

    None is made when one would make the colony fail (Python then delivers, and fails, at the right one).
    Each brings a source's energy less its deficit (``timing.delivery = "next_step"``: less the move
    of this step, charged to its next trip), capped at the capacity; the robot then decides alone
    whether to forage again (the compiled rule, or its own threshold, on the signal of the step's start,
    or on n and theta now, not counting itself; one uniform from the run's generator), or idles and
    forgets its source.
    """
    status, event, has_memory = codes[0], codes[2], flags[0]
    z, before, deficit = points[0], points[3], reals[0]
    capacity, late, per_metre = settings[CAPACITY], c[kinematics.LATE] > 0.0, c[kinematics.COST]
    j, d = level, deficits
    for i in range(status.size):  # the energy alone first: does any delivery leave the colony at or below 0?
        if event[i] == foraging.ARRIVE:
            spent = deficit[i] - (per_metre * hypot.absolute(z[i] - before[i]) if late else 0.0)
            j, d = min(capacity, j + (settings[SOURCE] - spent)), d - spent
            if j - d <= 0.0:
                return level, deficits, 0, 0
    made, kept, t = 0, 0, s * settings[DT]
    for i in range(status.size):
        if event[i] != foraging.ARRIVE:
            continue
        fresh = per_metre * hypot.absolute(z[i] - before[i]) if late else 0.0
        spent = deficit[i] - fresh
        brought = settings[SOURCE] - spent
        level = min(capacity, level + brought)
        deficits -= spent
        deficit[i] = fresh
        stays = False
        if settings[RESTS] == 0.0:
            if settings[AT_START] > 0.0:
                n, theta = state[SIGNAL_N], state[SIGNAL_THETA]
            else:
                n, theta = float(forage + back), 1.0 - (level - deficits) / capacity
            others = n - 1.0 + (1.0 if settings[DOUBLE] > 0.0 else 0.0)
            if settings[MODE] == THRESHOLDS:  # ResponseThreshold.probabilities: 1 - theta below its threshold
                chance = 1.0 if 1.0 - theta < params[i] else 0.0
            else:
                chance = compiled.probability(int(settings[CODE]), params, others, theta, idle + forage + back)
            stays = draws.uniform(bits) < chance
        row = logged + 2 * made  # two rows: the delivery, then the switch from it
        _row(switches, row, t, i, DELIVERY, -1, -1, brought)
        if stays:
            _row(switches, row + 1, t, i, DELIVER_FORAGE, RETURN, FORAGE, math.nan)
            status[i] = FORAGE
            forage += 1
            kept += 1
        else:
            _row(switches, row + 1, t, i, DELIVER_IDLE, RETURN, IDLE, math.nan)
            status[i] = IDLE
            has_memory[i] = False
            idle += 1
        back -= 1
        event[i] = foraging.NOTHING
        made += 1
    return level, deficits, made, kept


_PUT = struct.Struct(f"{SLOTS}d").pack_into  # the scalars, packed into a buffer


class Kernel:
    """A model's arrays bound once for :func:`run` (one :class:`KernelState`); copies the model's scalars in and out.

    It reads only the model's public attributes (tests/test_advance.py checks that nothing in
    ``core/clock`` reads a private one).
    """

    def __init__(self, model: ColonyModel) -> None:
        self.model = model
        sw = model.swarm
        code, params = compiled.rule_of(model.mechanism)
        if model.tasks is not None:  # several tasks: compiled when the rule is, else Python at every step
            mode = TASKS if model.tasks.kernel_rule is not None and model.tasks.compiled_steps else ASK_ALWAYS
            if mode == TASKS:
                params = model.tasks.field.buf
                model.tasks.kernel_starts = True
        elif model.centralised:
            mode, params = CENTRAL, central_params(model.mechanism)
        elif model.uniform:
            mode = RULE if code != compiled.NONE else ASK_ALWAYS
        elif compiled.thresholds_of(model.mechanism) and not model.noisy:
            mode, params = THRESHOLDS, np.asarray(model.attributes["threshold"], dtype=np.float64)
        else:
            mode = ASK_IF_IDLE
        held = model.beliefs
        if held is not None and mode == RULE:
            mode = BELIEF_RULE
        bits = draws.source(model.rng)
        kept = model.scenario.sources  # a source that stays where it was: nothing of SimPy's to schedule
        # several tasks: only under the authority, whose robots idle after a delivery (no task's rule re-decides)
        central_tasks = mode == TASKS and tasks.is_central(params)
        picks = ((model.tasks is None or central_tasks) and held is None and kept.replacement == "same_place"
                 and kept.replacement_delay == 0.0 and draws.has_normal(bits))
        delivers = picks and (mode in DELIVERING or central_tasks)
        rests = model.scenario.robots.after_delivery == "idle" or model.centralised  # ColonyModel._keeps_foraging
        settings = np.array([  # in index order: CAPACITY, RATE, DT, MODE, CODE, AT_START, LATER, EVERY, STEPS,
            model.colony.capacity, model.colony.trickle_rate, model.dt, mode, code,  # PICKS, NOISE, DELIVERS,
            1.0 if model.signal_at_start else 0.0, 1.0 if model.draft_later else 0.0,  # SOURCE, RESTS, DOUBLE
            model.recorder.every, model.n_steps, 1.0 if picks else 0.0, kept.memory_noise,
            1.0 if delivers else 0.0, kept.energy, 1.0 if rests else 0.0,
            1.0 if model.scenario.slips.double_count else 0.0], dtype=np.float64)
        self.mode = mode
        self.decides = mode in (RULE, THRESHOLDS)  # the kernel's drafts, or Python's
        self.drafted_any = False  # after a TICKED return: whether its step drafted (else drafts() is empty)
        scalars = np.zeros(SLOTS)
        self.scalars = scalars
        self._put = _PUT  # the scalars in: a third of NumPy's slice assignment
        self._buffer = scalars.data
        self.drafted = np.zeros(sw.z.size, dtype=np.bool_)
        # the kernel's events, as the log's rows; when full, the kernel returns and Python switches
        self.switches = np.zeros((32 * sw.z.size + 64, EVENT_COLUMNS))
        marks = np.zeros(model.n_steps, dtype=np.bool_)
        marks[[k for k in model.snapshot_steps if k < model.n_steps]] = True
        if held is None:  # broadcast: the belief arrays are never read
            informed = (np.zeros(beliefs.SETTINGS), np.zeros((beliefs.ROWS, 0)), np.zeros((1, 2)),
                        np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros((0, 2), dtype=np.int64))
        else:
            informed = (held.settings, held.rows, held.history, held.given, held.scratch, held.lost)
        self.state = bind(sw.points, sw.reals, sw.codes, sw.flags, sw.event_source, model.sources.z,
                          model.kinematic_constants, bits, scalars, settings, params,
                          self.drafted, marks, model.energy_trace, model.recorder.table, model.recorder.extra,
                          *informed, self.switches)

    def run(self, k: int, phase: int, hold: bool, t_next: float) -> tuple[int, int]:
        """:func:`run` from step k, the model's scalars copied in before and out after."""
        m = self.model
        counts, signal = m.counts, m.signal
        self._put(self._buffer, 0, m.colony.level, m.deficit_total, m.last_p, signal[0], signal[1],
                  m.unresolved_steps, m.next_epoch, counts[0], counts[1], counts[2], m.recorder.rows, 0.0, 0.0, 0.0)
        s, why = run(k, phase, hold, t_next, self.state)
        level, m.deficit_total, m.last_p, n, theta, unresolved, epoch, idle, forage, back, rows, pending, logged, \
            passed = self.scalars.tolist()
        if passed:  # the authority's epochs it passed: the next one, and 0 s of solving for each
            m.next_epoch = epoch
            m.solve_seconds.extend([0.0] * int(passed))
        if logged:  # the kernel switched robots itself: its rows into the log, and the counts, as ColonyModel.switch
            counts[IDLE], counts[FORAGE], counts[RETURN] = int(idle), int(forage), int(back)
            block = self.switches[: int(logged)].copy()
            m.log.extend(block)
            if m.tasks is not None:  # only the authority of several tasks sends robots to survey
                for t in block[block[:, 2] == SURVEY_START, 0].tolist():  # as TaskColony.start's switch: the count
                    counts[SURVEY] += 1                                  # and the surveyors' trace
                    m.tasks.counted(round(t / m.dt))
        self.drafted_any = pending > 0.0
        m.colony.level = level
        m.signal = (int(n), theta)
        m.unresolved_steps = int(unresolved)
        m.recorder.rows = int(rows)
        if m.beliefs is not None:
            m.beliefs.flush(m.log, m.dt)
        return s, why

    def drafts(self) -> list[tuple[int, complex | None]]:
        """The robots the compiled rule drafted at the step it stopped in (and forget them)."""
        chosen = np.flatnonzero(self.drafted)
        self.drafted[:] = False
        return [(int(i), None) for i in chosen]
