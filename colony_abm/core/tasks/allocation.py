"""A colony of several tasks: the survey beside the energy store, and the idle robots' multi-task decision.

The energy store is task ``forage`` (its robots are those in Forage or
Return, its signal the paper's theta); task ``survey`` is an area to keep
covered (:mod:`colony_abm.core.tasks.survey`, its robots those in Survey). At the
start of every step, before the decisions (docs/tasks.md, Simulating several tasks):

1. the survey's cells decay and those holding a surveyor are restored;
   the colony fails if the mean coverage is below the floor;
2. each surveyor in its target cell has patrolled one cell more; if it has
   patrolled ``patrol`` cells and every cell near it is covered to
   ``release``, it stops (Survey -> Idle, where it stands: the hysteresis);
   else it heads for the least-covered cell near it;
3. each idle robot draws idle or a task from its row of the multi-task
   mechanism's probabilities, with one uniform u: task k when
   p_1 + ... + p_{k-1} <= u < p_1 + ... + p_k, idle when u >= p_1 + ... + p_K
   (for one task: forage when u < p, the single-task rule).

A delivering robot re-decides whether it keeps foraging with its row's
forage entry (itself not counted). Surveyors move by the same kinematic step
and safety filter as every robot, heading for their target cell's centre at
full speed, and pay for the metres they move like every robot.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from colony_abm.core.tasks import survey as cells
from colony_abm.core.tasks.survey import SurveyField
from colony_abm.core.world import switching
from colony_abm.core.world.switching import State
from colony_abm.mechanisms import cabs
from colony_abm.mechanisms.multitask import compiled, compiled_central, compiled_positive
from colony_abm.mechanisms.multitask.centralised import TasksCentralised
from colony_abm.mechanisms.multitask.contract import (
    TaskColonyView,
    TaskDecision,
    check_rows,
    checked_task_assignment,
    checked_task_probabilities,
)
from colony_abm.mechanisms.multitask.response_threshold import TasksResponseThreshold

if TYPE_CHECKING:
    from colony_abm.core.model import ColonyModel

IDLE, FORAGE, RETURN, SURVEY = int(State.IDLE), int(State.FORAGE), int(State.RETURN), int(State.SURVEY)
# the authority's block of the kernel's rule (kernel_rule, CENTRAL): its epoch, the next epoch, the epochs the kernel
# has logged since Python last read them, NumPy's form of |z| (-1: the kernel never plans), where the log and the
# plan (each robot's task, -1 for none, and its target's real and imaginary parts) start, then c_k, kappa_k, lambda_k
EPOCH, NEXT, LOGGED, FORM, LOG, PLAN, PARAMS = range(1, 8)


class TaskColony:
    """The tasks of one run beyond the energy store: the survey field, the surveyors, the per-task traces."""

    def __init__(self, model: ColonyModel) -> None:
        s = model.scenario
        survey = s.tasks.survey
        self.model = model
        self.names = tuple(s.tasks.names)
        self.graph = switching.build_graph(self.names)
        self.edges = switching.allowed(self.graph)
        n = s.robots.count
        self.rule = compiled.rule_of(model.mechanism)  # the compiled row, or None (the mechanism's own)
        self.positive = compiled_positive.rule_of(model.mechanism)  # the same for positive feedback
        # what the kernel's start of step decides by (None: Python decides every step)
        self.kernel_rule = kernel_rule(model.mechanism, model.attributes.get("threshold"), model.uniform,
                                       model.noisy, model.n_steps, n)
        self.field = SurveyField(survey.cell, s.arena.radius - s.robots.radius, s.arena.nest_radius,
                                 survey.decay, survey.initial, survey.floor, survey.search_radius,
                                 survey.patrol, survey.release, n, model.n_steps, self.kernel_rule)
        # whether the kernel may run the steps' starts when the rule is compiled (False: Python runs every
        # step's start and decision, with the same compiled functions: the same run, slower)
        self.compiled_steps = True
        self.kernel_starts = False  # set by the kernel when it runs every step's start (advance.TASKS)
        self.to_survey: set[int] = set()  # the robots of the current decision that drew the survey
        self.sites: dict[int, int] = {}  # the cell the authority sent a surveyor to
        self.survey_theta = self.field.trace  # the survey's theta at each step's start
        self.surveyors = np.zeros(model.n_steps, dtype=np.int64)  # robots in Survey at each step's end
        self._row = np.empty(len(self.names) + 1)
        # TasksResponseThreshold without observation noise: each robot's thresholds (robots, K), its rows compiled
        threshold = model.attributes.get("threshold")
        self.thresholds = (np.asarray(threshold, dtype=np.float64) if type(model.mechanism) is TasksResponseThreshold
                           and not model.noisy and threshold is not None else None)
        # the authority's epochs as the kernel keeps them (CENTRAL: epoch, next, the log, ...), else None
        central = self.kernel_rule is not None and self.kernel_rule[0] == compiled.CENTRAL
        self._epochs = self.field.buf[int(self.field.buf[cells.RULE]):] if central else None

    # ------------------------------------------------------------ the survey's step

    def begin_step(self, k: int) -> None:
        """Step k's start (:func:`.survey.start_of_step`, unless the kernel ran it), then its outcome.

        The outcome is Python's: the failure, and the surveyors marked to stop
        switch to Idle (in index order).
        """
        m = self.model
        sw = m.swarm
        if not self.kernel_starts:
            cells.start_of_step(self.field.buf, k, m.dt, sw.z, sw.state, sw.memory, sw.has_memory)
        if self.field.failed:
            m.fail("survey", self.field.mean)
            return
        for i in np.flatnonzero(self.field.stop).tolist():
            self.field.stop[i] = 0.0
            m.switch(i, State.IDLE, "survey_end")
            sw.has_memory[i] = False
            self.field.target[i] = -1.0

    def start(self, i: int) -> None:
        """Robot i starts surveying, toward the cell the authority gave or the least-covered cell near it."""
        m = self.model
        cell = self.sites.pop(i, -1)
        m.switch(i, State.SURVEY, "survey_start")
        self.field.patrolled[i] = 0.0
        z = complex(m.swarm.z[i])
        if cell < 0:
            cell = self.field.target_of(z, leave_out=self.field.cell_of(z))
        cells.head_for(self.field.buf, i, cell, m.swarm.memory, m.swarm.has_memory)

    def counted(self, step: int | None = None) -> None:
        """The robots in Survey changed at the current step (or ``step``): the trace follows from that step on."""
        m = self.model
        self.surveyors[m.step_at(m.env.now) if step is None else step:] = m.counts[SURVEY]

    # ------------------------------------------------------------ decisions

    def signals(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, theta) per task now: the robots on each task and each task's urgency."""
        m = self.model
        return (np.array([float(m.n_active), float(m.counts[SURVEY])]),
                np.array([m.theta(), self.field.theta]))

    def decide(self, u: np.ndarray) -> list[tuple[int, complex | None]]:
        """Step's decisions: the survey's step, then each idle robot's draw (or the authority's plan)."""
        m = self.model
        self.begin_step(m.step_at(m.env.now))
        self.to_survey = set()
        if m.failure_time is not None:
            return []
        if m.centralised:
            return self._assign()
        idle = np.flatnonzero(m.swarm.state == IDLE)
        if idle.size == 0:
            m.last_p = math.nan
            return []
        n, theta = self.signals()
        rows = self.rows(idle, n, theta)
        m.last_p = float(1.0 - rows[0, 0]) if m.uniform else float(1.0 - rows[:, 0].mean())
        choice = (u[idle][:, None] >= np.cumsum(rows[:, 1:], axis=1)).sum(axis=1)  # K: idle
        self.to_survey = {int(i) for i in idle[choice == 1]}
        return [(int(i), None) for i in idle[choice <= 1]]

    def rows(self, robots: np.ndarray, n: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """One checked row of probabilities (idle, then each task) per robot of ``robots``.

        A uniform rule gives one row (1, K + 1), the same for every robot: it broadcasts.
        """
        m = self.model
        mech: Any = m.mechanism
        if m.uniform and self.rule is not None:
            # The compiled row is the kernel's own, which its steps use unchecked: equal to the
            # mechanism's and summing to 1 (tests/test_tasks_model.py). One row, for every robot.
            compiled.probabilities(self.rule, n, theta, float(m.n_present), self._row)
            return self._row[None, :]
        if m.uniform and self.positive is not None:  # the same for positive feedback (within 1e-11 of quad's)
            compiled_positive.row(self.positive, n, theta, self._row)
            return self._row[None, :]
        if m.uniform:
            row = np.asarray(mech.probabilities(n, theta, m.n_present), dtype=np.float64)[None, :]
            return np.repeat(check_rows(mech, row.reshape(1, -1), robots[:1]), robots.size, axis=0)
        if self.thresholds is not None:  # TasksResponseThreshold.choices, compiled (tests/test_tasks_model.py)
            rows = np.empty((robots.size, theta.size + 1))
            threshold_rows(self.thresholds, robots, theta, rows)
            return rows
        k = robots.size
        ns, thetas = np.tile(n, (k, 1)), np.tile(theta, (k, 1))
        obs = m.scenario.observation
        if m.noisy:
            eps = m.rng.standard_normal((2, k, n.size))
            thetas += obs.theta_noise * eps[0]
            ns = np.maximum(ns + obs.n_noise * eps[1], 0.0)
        cost = np.tile(mech.default_costs(), (k, 1))
        cost[:, 0] = m.swarm.cost[robots]
        attrs = {name: values[robots] for name, values in m.attributes.items()}
        return checked_task_probabilities(mech, TaskDecision(robots, ns, thetas, m.n_present, cost, attrs))

    def keeps_foraging(self, i: int, n_others: float, theta: float) -> bool:
        """The post-delivery decision: keep foraging with the row's forage entry (itself not counted)."""
        m = self.model
        n, thetas = self.signals()
        n[0], thetas[0] = n_others, theta
        return bool(m.rng.random() < self.rows(np.array([i]), n, thetas)[0, 1])

    def _assign(self) -> list[tuple[int, complex | None]]:
        """A central authority's epoch: the robots it sends to each task, each with its site."""
        m = self.model
        m.last_p = math.nan
        self.passed_epochs()
        if m.env.now + 1e-9 < m.next_epoch:
            return []
        mech: Any = m.mechanism
        m.next_epoch = m.env.now + mech.epoch
        if self._epochs is not None:
            self._epochs[NEXT] = m.next_epoch
        idle = np.flatnonzero(m.swarm.state == IDLE)
        n, theta = self.signals()
        nobody = getattr(mech, "sends_nobody", None)  # most epochs: nothing to send, no view to build
        if nobody is not None and nobody(theta, n, m.n_present, int(idle.size)):
            m.solve_seconds.append(0.0)
            m.last_p = 0.0 if idle.size else math.nan
            return []
        sources = m.sources.z[np.isfinite(m.sources.z)]
        cost = np.tile(mech.default_costs(), (idle.size, 1))
        view = TaskColonyView(idle, m.swarm.z[idle], cost, (sources, self.field.centres), n, m.n_present, theta)
        plan = checked_task_assignment(mech, mech.assign(view), idle)
        m.solve_seconds.append(plan.solve_seconds)
        m.last_p = plan.robots.size / idle.size if idle.size else math.nan
        drafts: list[tuple[int, complex | None]] = []
        for i, task, target in zip(plan.robots.tolist(), plan.tasks.tolist(), plan.targets.tolist(), strict=True):
            if task == 1:
                self.to_survey.add(int(i))
                self.sites[int(i)] = self.field.cell_of(target)
                drafts.append((int(i), None))
            else:
                drafts.append((int(i), target))
        return drafts

    def passed_epochs(self) -> None:
        """The epochs the kernel took: the next epoch, and each one's seconds of solving, in order.

        0 for an epoch that sent nobody (no program solved), NaN for one whose program
        the kernel solved (not timed apart from the kernel's step).
        """
        block = self._epochs
        if block is None or block[LOGGED] == 0.0:
            return
        m = self.model
        m.next_epoch = float(block[NEXT])
        at = int(block[LOG])
        m.solve_seconds.extend(block[at:at + int(block[LOGGED])].tolist())
        block[LOGGED] = 0.0

    # ------------------------------------------------------------ the tables

    def columns(self, col: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The per-task columns of a timeseries whose single-task columns are ``col``.

        n_survey (robots in Survey), then per task theta_<task>, n_task_<task>
        (its robots: Forage and Return for forage) and n_star_<task> (the
        mechanism's ``equilibria``); n_present counts the surveyors; n_star is
        the forage task's.
        """
        m = self.model
        self.passed_epochs()
        steps = np.rint(col["t"] / m.dt).astype(np.int64)
        col["n_present"] = col["n_present"] + self.surveyors[steps]
        thetas = np.column_stack([col["theta"], self.survey_theta[steps]])
        if self.rule is not None:  # the mechanism's, compiled (tests/test_tasks_model.py)
            stars = np.empty_like(thetas)
            compiled.equilibria(self.rule, thetas, col["n_present"].astype(np.float64), stars)
        elif self.positive is not None:
            stars = np.empty_like(thetas)
            compiled_positive.equilibria(self.positive, thetas, col["n_present"].astype(np.float64), stars)
        else:
            stars = m.mechanism.equilibria(thetas, col["n_present"].astype(np.int64))
        counts = (col["n_active"], self.surveyors[steps].astype(np.float64))
        out = dict(col)
        out["n_survey"] = counts[1]
        for k, name in enumerate(self.names):
            out[f"theta_{name}"] = thetas[:, k]
            out[f"n_task_{name}"] = counts[k]
            out[f"n_star_{name}"] = stars[:, k]
        out["n_star"] = stars[:, 0]
        return out


def kernel_rule(mechanism: Any, thresholds: np.ndarray | None, uniform: bool, noisy: bool, steps: int = 1,
                robots: int = 0) -> np.ndarray | None:
    """[kind, parameters...] for the kernel's start of step (:func:`quiet_start`), None where Python decides.

    NEGATIVE or POSITIVE: the compiled row's parameters (a uniform colony); THRESHOLDS:
    each robot's thresholds (robots, K) row by row (noise-free observation:
    the choices are comparisons the kernel makes as NumPy does); CENTRAL:
    the authority's block (EPOCH ... PARAMS, room for ``steps`` epochs and
    ``robots`` plans): the kernel passes an epoch that surely sends nobody as
    :meth:`TaskColony._assign` would (TasksCentralised.sends_nobody, the same
    comparisons on the same counts), and plans one that sends robots as
    TasksCentralised.assign would (:mod:`colony_abm.mechanisms.multitask.compiled_central`,
    bit for bit) when NumPy's |z| has a compiled form here; Python takes the rest.
    """
    params = compiled.rule_of(mechanism)
    if params is not None and uniform:
        return np.concatenate([[compiled.NEGATIVE], params])
    params = compiled_positive.rule_of(mechanism)
    if params is not None and uniform:
        return np.concatenate([[compiled.POSITIVE], params])
    if type(mechanism) is TasksResponseThreshold and not noisy and thresholds is not None:
        return np.concatenate([[compiled.THRESHOLDS], np.asarray(thresholds, dtype=np.float64).ravel()])
    if type(mechanism) is TasksCentralised:
        tasks = [v for t in mechanism.tasks for v in (t.cost, t.kappa, t.lam)]
        log = PARAMS + len(tasks)
        block = np.zeros(log + steps + 3 * robots)
        block[[0, EPOCH, FORM, LOG, PLAN]] = [compiled.CENTRAL, mechanism.epoch, cabs.numpy_form(), log,
                                              log + steps]
        block[PARAMS:log] = tasks
        return block
    return None


@njit(cache=True)
def quiet_start(buf: np.ndarray, s: int, dt: float, z: np.ndarray, state: np.ndarray, memory: np.ndarray,
                has_memory: np.ndarray, u: np.ndarray, idle: int, active: int, theta_energy: float,
                out: np.ndarray, sources: np.ndarray, drafted: np.ndarray, plans: bool) -> float:
    """The kernel's start of step s (advance.TASKS): the survey's step, then the compiled decision.

    Returns the chance of working of an idle robot (the row's 1 - p_idle, its
    mean over the idle robots for thresholds; NaN with no idle robot; for the
    authority NaN between epochs, and at an epoch the robots sent over the
    idle robots, or NaN with no idle robot) when nothing happens that Python
    must see, else -1: the survey failed, a surveyor stops, some idle robot
    draws a task or is stimulated by one, or the authority's epoch may send
    robots and the kernel does not plan it (``plans`` False, or no compiled
    form of NumPy's |z|). Python then makes the same decision with the same
    row and draws. The authority's robots planned here are marked in
    ``drafted``, their tasks and targets in its block, for :func:`send` after the move.
    """
    if cells.start_of_step(buf, s, dt, z, state, memory, has_memory) != cells.QUIET:
        return -1.0
    rule = int(buf[cells.RULE])
    kind = buf[rule]
    theta = np.array([theta_energy, 1.0 - buf[cells.MEAN]])  # the tasks forage and survey, in that order
    if kind == compiled.CENTRAL:
        return _epoch(buf, rule, s * dt, z, state, idle, active, theta, sources, drafted, plans)
    if idle == 0:
        return math.nan
    if kind == compiled.THRESHOLDS:  # stimulated when T_ik - (1 - theta_k) > 0: then it surely starts a task
        for i in range(state.size):
            if state[i] == IDLE:
                for k in range(theta.size):
                    if buf[rule + 1 + i * theta.size + k] - (1.0 - theta[k]) > 0.0:
                        return -1.0
        return 0.0  # every idle robot's row is (1, 0, 0): 1 - its mean
    surveyors = 0
    for i in range(state.size):
        surveyors += 1 if state[i] == SURVEY else 0
    n = np.array([float(active), float(surveyors)])
    if kind == compiled.POSITIVE:
        compiled_positive.row(buf[rule + 1:rule + 9], n, theta, out)
    else:
        compiled.probabilities(buf[rule + 1:rule + 1 + 3 * n.size], n, theta, float(idle + active + surveyors), out)
    work = out[1] + out[2]
    for i in range(state.size):
        if state[i] == IDLE and u[i] < work:
            return -1.0
    return 1.0 - out[0]


@njit(cache=True)
def _epoch(buf: np.ndarray, rule: int, t: float, z: np.ndarray, state: np.ndarray, idle: int, active: int,
           theta: np.ndarray, sources: np.ndarray, drafted: np.ndarray, plans: bool) -> float:
    """The authority at time t (its block at ``buf[rule:]``): :meth:`TaskColony._assign`, or -1 for Python.

    NaN between epochs. At an epoch: no idle robot, or every task at its target
    ceil(m_k - 1e-9), and it sends nobody (0, NaN with no idle robot; 0 s logged);
    else, when the kernel ``plans`` and the counts m_k are closed_counts', it
    plans the epoch (:func:`_plan`; NaN s logged) and returns the robots sent over
    the idle robots; else -1 (nothing changed).
    """
    block = buf[rule:]
    if t + 1e-9 < block[NEXT]:
        return math.nan
    sent = 0
    if idle > 0:
        surveyors = 0
        for i in range(state.size):
            surveyors += 1 if state[i] == SURVEY else 0
        n = np.array([float(active), float(surveyors)])
        counts = np.empty(n.size)
        params = block[PARAMS:PARAMS + 3 * n.size]
        if not compiled.closed_counts(params, n, theta, float(idle + active + surveyors), counts):
            return -1.0
        wanted = False
        for k in range(n.size):
            if math.ceil(counts[k] - 1e-9) - n[k] > 0.0:
                wanted = True
        if wanted:
            if not plans or block[FORM] < 0.0:
                return -1.0
            sent = _plan(buf, block, counts, n, idle, z, state, params, sources, drafted)
    block[NEXT] = t + block[EPOCH]
    block[int(block[LOG] + block[LOGGED])] = math.nan if sent > 0 else 0.0
    block[LOGGED] += 1.0
    if idle == 0:
        return math.nan
    return sent / idle


@njit(cache=True)
def _plan(buf: np.ndarray, block: np.ndarray, counts: np.ndarray, n: np.ndarray, idle: int, z: np.ndarray,
          state: np.ndarray, params: np.ndarray, sources: np.ndarray, drafted: np.ndarray) -> int:
    """TasksCentralised.assign on this epoch's view (idle robots ascending; the sources present, then the cells).

    Each robot sent is marked in ``drafted`` with its task and target in the block's plan; returns how many.
    """
    k_count = n.size
    d = np.empty(k_count, dtype=np.int64)
    compiled_central.demands(counts, n, idle, d)
    present = 0
    for j in range(sources.size):
        present += 1 if np.isfinite(sources[j]) else 0
    cell_count = int(buf[cells.CELLS])
    sites = np.empty(present + cell_count, dtype=np.complex128)
    at = 0
    for j in range(sources.size):
        if np.isfinite(sources[j]):
            sites[at] = sources[j]
            at += 1
    cx, cy = int(buf[cells.CX]), int(buf[cells.CY])
    for j in range(cell_count):
        sites[present + j] = complex(buf[cx + j], buf[cy + j])
    starts = np.array([0, present, present + cell_count], dtype=np.int64)
    for k in range(k_count):
        if starts[k + 1] == starts[k]:
            d[k] = 0  # a task without sites gets nobody
    robots = np.empty(idle, dtype=np.int64)
    at = 0
    for i in range(state.size):
        if state[i] == IDLE:
            robots[at] = i
            at += 1
    positions = np.empty(idle, dtype=np.complex128)
    cost = np.empty((idle, k_count))
    for r in range(idle):
        positions[r] = z[robots[r]]
        for k in range(k_count):
            cost[r, k] = params[3 * k]  # the task's own cost c_k: TasksCentralised.default_costs
    rows, tasks, chosen = (np.empty(idle, dtype=np.int64), np.empty(idle, dtype=np.int64),
                           np.empty(idle, dtype=np.int64))
    sent = compiled_central.plan(positions, sites, starts, cost, d, int(block[FORM]), rows, tasks, chosen)
    plan, count = int(block[PLAN]), state.size
    for r in range(sent):
        i = robots[rows[r]]
        target = sites[starts[tasks[r]] + chosen[r]]
        drafted[i] = True
        block[plan + i], block[plan + count + i], block[plan + 2 * count + i] = tasks[r], target.real, target.imag
    return sent


@njit(cache=True)
def is_central(buf: np.ndarray) -> bool:
    """Whether the kernel's rule in the survey's state ``buf`` is the authority's."""
    return buf[int(buf[cells.RULE])] == compiled.CENTRAL


@njit(cache=True)
def send(buf: np.ndarray, i: int, state: np.ndarray, memory: np.ndarray, has_memory: np.ndarray) -> bool:
    """Robot i goes where the kernel's plan sends it (after the move, as ColonyModel.draft); True if it surveys.

    To forage: Forage, remembering its source; to survey: Survey, its patrol
    from 0, heading for its cell (TaskColony.start, the cell holding its target).
    """
    rule = int(buf[cells.RULE])
    block = buf[rule:]
    plan, count = int(block[PLAN]), state.size
    target = complex(block[plan + count + i], block[plan + 2 * count + i])
    if block[plan + i] == 1.0:
        state[i] = SURVEY
        buf[int(buf[cells.PATROLLED]) + i] = 0.0
        cells.head_for(buf, i, cells.cell_at(buf, target), memory, has_memory)
        return True
    state[i] = FORAGE
    memory[i] = target
    has_memory[i] = True
    return False


@njit(cache=True)
def threshold_rows(thresholds: np.ndarray, robots: np.ndarray, theta: np.ndarray, out: np.ndarray) -> None:
    """TasksResponseThreshold.choices for ``robots`` at theta (one per task), its operations: into ``out``.

    A task stimulates robot i when T_ik - (1 - theta_k) > 0; the most stimulating tasks share
    the row (1 / their count each), idle (1, 0, ...) when none stimulates.
    """
    for r in range(robots.size):
        i = robots[r]
        best, count = -np.inf, 0
        for k in range(theta.size):
            excess = thresholds[i, k] - (1.0 - theta[k])
            if excess > 0.0 and excess > best:
                best = excess
        for k in range(theta.size):
            excess = thresholds[i, k] - (1.0 - theta[k])
            winner = excess > 0.0 and excess == best
            out[r, k + 1] = 1.0 if winner else 0.0
            count += 1 if winner else 0
        for k in range(theta.size):
            out[r, k + 1] = out[r, k + 1] / count if count > 0 else 0.0
        out[r, 0] = 1.0 if count == 0 else 0.0
