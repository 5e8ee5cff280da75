"""The mean-field model: rate equations for the expected colony, beside the agents (docs/theory.md).

A discrete-time map with the scenario's step dt for the expected numbers of
robots searching from scratch (Sf), searching from memory (Sm) and returning
(R), the colony's energy J and the deficits the three groups carry (Df, Dm,
Dr); the idle robots are the rest of the N present, I = N - Sf - Sm - R.
One step, from the state at its start (theta = 1 - (J - D) / J_max, n = Sf + Sm + R):

- every idle robot is drafted with the mechanism's own p(n, theta, N): I p new searchers from scratch;
- a searcher picks up a source with probability dt / T (T: its mean search time, from scratch or
  from memory), a returning robot delivers with probability dt / T_return;
- a delivering robot re-decides with p(n - 1, theta, N) (``after_delivery = "redecide"``): it
  searches again from memory, or goes idle (always idle with ``after_delivery = "idle"``);
- every active robot adds its cost rate dt to its deficit (one rate searching from scratch, one
  searching from memory or returning), which travels with it and is paid from
  the delivery: J <- min(J_max, J - loss dt + E deliveries - the deficits delivered).

The colony fails when J - D <= 0. Trip times and the movement cost come
from the capacity measurement of always-foraging robots (:func:`rates`). A
mechanism with per-robot thresholds (``response_threshold``) is treated as a
quenched population: the robots whose threshold is crossed, N x its
``equilibrium`` fraction, forage; the others idle (:class:`Rule`).
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.config import Scenario, build_mechanism
from colony_abm.errors import ScenarioError

FRAME_COLUMNS = ("t", "theta", "idle", "searching", "returning", "energy", "system_energy", "present")
STATE = ("searching_fresh", "searching_memory", "returning", "energy", "deficit_fresh",
         "deficit_memory", "deficit_returning")
MEAN_WINDOW = (600.0, 1800.0)   # s: the time-mean of active robots is taken over it
FIXED_POINT_TOL = 1e-11         # Newton stops at this largest residual of x -> map(x) - x
SUSTAIN_HORIZONS = 4.0          # a "sustained" survival: no failure for this many more horizons
POLISH_STEPS = 3000              # steps of the map before a second Newton
THETA_GRID = 81                 # theta points scanned for fixed points
N_GRID = 17                     # n points scanned, per theta, for the robots' balance
FOLD_STEPS = 16                 # thetas added between two grid thetas whose numbers of balance roots differ


# ---------------------------------------------------------------- inputs


@dataclass(frozen=True)
class Rates:
    """Mean times of a trip's two legs and the movement cost, against the number of robots active.

    For each team size in ``teams`` (robots active): ``search_fresh`` from a
    draft to a pickup, ``search_memory`` from a delivery (foraging on) to the
    next pickup, ``return_time`` from a pickup to the delivery, ``cost_rate``
    the deficit a robot searching from memory or returning adds per second,
    ``cost_fresh`` one searching from scratch. Between team sizes they are
    interpolated linearly, beyond them held at the end values.
    """

    teams: tuple[float, ...]
    search_fresh: tuple[float, ...]
    search_memory: tuple[float, ...]
    return_time: tuple[float, ...]
    cost_rate: tuple[float, ...]
    cost_fresh: tuple[float, ...]

    @staticmethod
    def constant(search_fresh: float, search_memory: float, return_time: float, cost_rate: float) -> Rates:
        """The same legs whatever the number active (one cost rate for every leg)."""
        return Rates((1.0,), (search_fresh,), (search_memory,), (return_time,), (cost_rate,), (cost_rate,))

    def at(self, n: float) -> tuple[float, float, float, float, float]:
        """(search_fresh, search_memory, return_time, cost_rate, cost_fresh) with n robots active."""
        teams = self.teams
        if n <= teams[0] or len(teams) == 1:
            k, f = 0, 0.0
        elif n >= teams[-1]:
            k, f = len(teams) - 2, 1.0
        else:
            k = bisect.bisect_right(teams, n) - 1
            f = (n - teams[k]) / (teams[k + 1] - teams[k])
        j = min(k + 1, len(teams) - 1)
        sf, sm, rt, cr, cf = self.search_fresh, self.search_memory, self.return_time, self.cost_rate, self.cost_fresh
        return (sf[k] + f * (sf[j] - sf[k]), sm[k] + f * (sm[j] - sm[k]), rt[k] + f * (rt[j] - rt[k]),
                cr[k] + f * (cr[j] - cr[k]), cf[k] + f * (cf[j] - cf[k]))

    def trip(self, n: float, fresh: bool = False) -> float:
        """A whole trip's mean with n active: search (from scratch or memory) and return."""
        legs = self.at(n)
        return (legs[0] if fresh else legs[1]) + legs[2]


def rates(scenario: Scenario) -> Rates:
    """The trip legs and the cost rate of ``scenario``'s world against the team size.

    From the capacity measurement (:func:`colony_abm.theory.capacity.measure`):
    its teams of k robots always foraging among the scenario's robots,
    foraging on after each delivery (trips from memory) and idle after each
    (from scratch). A trip is the team's robot-seconds per delivery, made
    interpolated linearly between the team sizes measured; the cost rate is
    the movement cost per delivery over the trip of the teams that forage on,
    the fresh cost rate what is left of a fresh team's cost per delivery after
    the return leg, over the search. The return leg is
    the mean distance from a source to the nest's edge (sources at radius
    sqrt(U) (R - r_in) + r_in: mean r_in + 2 (R - r_in) / 3) at the mean
    speed of an active robot (cost rate / cost per metre), at most half a
    trip from memory; the searches are the rest (less one idle step from scratch).
    Beyond the largest team measured the legs are held at its values.
    """
    from colony_abm.theory import capacity

    cap = capacity.measure(scenario)
    on = [t for t in cap.teams if math.isfinite(t.trip_time) and math.isfinite(t.cost_per_trip)]
    fresh = [t for t in cap.fresh_teams if math.isfinite(t.trip_time)]
    if not on or not fresh:
        raise ScenarioError(f"{scenario.name}: always-foraging robots delivered nothing in the capacity "
                            "measurement: the mean-field model has no trip time")
    ks = np.array(sorted({float(t.size) for t in on + fresh}))
    mem = _on_grid(ks, on, [t.trip_time for t in on])
    anew = _on_grid(ks, fresh, [t.trip_time for t in fresh])
    cost = np.maximum(0.0, _on_grid(ks, on, [t.cost_per_trip / t.trip_time for t in on]))
    fresh_cost = _on_grid(ks, fresh, [t.cost_per_trip if math.isfinite(t.cost_per_trip) else 0.0 for t in fresh])
    per_metre = scenario.robots.cost_per_metre
    speed = np.where(cost > 0, cost / per_metre if per_metre > 0 else 1.0, scenario.robots.max_speed)
    inner = scenario.sources.inner_radius
    inner = 2.0 * scenario.robots.sensing_horizon if inner < 0 else inner
    distance = inner + 2.0 * (scenario.arena.radius - inner) / 3.0 - scenario.arena.nest_radius
    dt = scenario.time.dt
    back = np.minimum(np.maximum(distance / speed, dt), 0.5 * mem)
    search = np.maximum(anew - back - dt, dt)
    cost_fresh = np.maximum(0.0, (fresh_cost - cost * back) / search)
    return Rates(tuple(ks.tolist()), tuple(search.tolist()), tuple(np.maximum(mem - back, dt).tolist()),
                 tuple(back.tolist()), tuple(cost.tolist()), tuple(cost_fresh.tolist()))


def _on_grid(ks: np.ndarray, teams: Sequence[Any], values: Sequence[float]) -> np.ndarray:
    """``values`` of ``teams`` at the sizes ``ks`` (linear between sizes, the end values beyond)."""
    return np.interp(ks, np.array([float(t.size) for t in teams]), np.asarray(values, dtype=np.float64))


# ---------------------------------------------------------------- the draft rule


@dataclass(frozen=True)
class Rule:
    """The mechanism's rule on the expected state: p(drafted) and p(forage on after a delivery).

    A mechanism whose robots carry their own thresholds (per-robot
    attributes) is a quenched population: e = ``equilibrium(theta, N)``
    robots are eligible; an idle robot is drafted with (e - n) / (N - n)
    (the eligible ones among the idle, if the active are eligible) and a
    delivering robot forages on with e / n. Any other decentralised
    mechanism is asked ``probability(n, theta, N)`` as it is.
    """

    mechanism: Any
    quenched: bool
    two_point: bool = True

    @staticmethod
    def of(mechanism: Any, two_point: bool = True) -> Rule:
        """The rule of a decentralised mechanism (a centralised one is refused, one line)."""
        if getattr(mechanism, "kind", None) != "decentralised" or not hasattr(mechanism, "probability"):
            raise ScenarioError(f"--mechanism: {getattr(mechanism, 'name', mechanism)!r} is not a "
                                "decentralised single-task mechanism; the mean-field model needs p(n, theta)")
        return Rule(mechanism, bool(getattr(mechanism, "robot_attributes", ())), two_point)

    def draft(self, n: float, theta: float, present: float) -> float:
        """The chance that one idle robot starts foraging this step."""
        if present - n <= 1e-12:
            return 0.0
        if self.quenched:
            eligible = self.mechanism.equilibrium(theta, present)
            return min(1.0, max(0.0, (eligible - n) / (present - n)))
        whole = _whole(present)
        if not self.two_point:
            return float(self.mechanism.probability(n, theta, whole))
        low = math.floor(n)
        f = n - low
        drafts = (1 - f) * (present - low) * self.mechanism.probability(float(low), theta, whole)
        if f > 0:
            drafts += f * max(0.0, present - low - 1) * self.mechanism.probability(float(low + 1), theta, whole)
        return min(1.0, drafts / (present - n))

    def stay(self, n: float, theta: float, present: float) -> float:
        """The chance that a delivering robot (one of the n active) forages on."""
        if self.quenched:
            eligible = self.mechanism.equilibrium(theta, present)
            return min(1.0, max(0.0, eligible / n)) if n > 0 else 0.0
        whole, others = _whole(present), max(n - 1.0, 0.0)
        if not self.two_point:
            return float(self.mechanism.probability(others, theta, whole))
        low = math.floor(others)
        f = others - low
        p = (1 - f) * self.mechanism.probability(float(low), theta, whole)
        return p + f * self.mechanism.probability(float(low + 1), theta, whole) if f > 0 else p


    def decisions(self, n: float, theta: float, present: float, redecide: bool) -> tuple[float, float]:
        """(:meth:`draft`, :meth:`stay` or 0 without ``redecide``), equal to them, bit for bit, with the
        mechanism asked once per count (the two share the count floor(n): one call of four saved a step)."""
        if self.quenched or not self.two_point:
            return self.draft(n, theta, present), (self.stay(n, theta, present) if redecide else 0.0)
        probability, whole = self.mechanism.probability, _whole(present)
        low = math.floor(n)
        f = n - low
        at_low = probability(float(low), theta, whole)
        above = probability(float(low + 1), theta, whole) if f > 0 else 0.0
        if present - n <= 1e-12:
            draft = 0.0
        else:
            drafts = (1 - f) * (present - low) * at_low
            if f > 0:
                drafts += f * max(0.0, present - low - 1) * above
            draft = min(1.0, drafts / (present - n))
        if not redecide:
            return draft, 0.0
        others = max(n - 1.0, 0.0)
        low_o = math.floor(others)
        f_o = others - low_o
        p = (1 - f_o) * (at_low if low_o == low else probability(float(low_o), theta, whole))
        if f_o > 0:
            p += f_o * (at_low if low_o + 1 == low else probability(float(low_o + 1), theta, whole))
        return draft, p


def _whole(present: float) -> int:
    return max(1, round(present))


# ---------------------------------------------------------------- the model


@dataclass(frozen=True)
class MeanField:
    """The map of one scenario and mechanism (see the module docstring)."""

    scenario: Scenario
    rule: Rule
    rates: Rates
    redecide: bool = field(default=True)

    @functools.cached_property
    def dt(self) -> float:
        return self.scenario.time.dt

    @functools.cached_property
    def _world(self) -> tuple[float, float, float]:
        """(J_max, trickle loss x dt, source energy): what every step reads of the scenario."""
        s = self.scenario
        return s.energy.capacity, s.energy.trickle_loss * self.dt, s.sources.energy

    def legs(self, n: float) -> tuple[float, float, float, float, float]:
        """Per-step chances of a pickup (from scratch, from memory) and of a delivery, and the deficit a
        step, with n active (a leg whose mean is T ends with chance dt / T: its mean is T exactly)."""
        fresh, memory, back, cost, cost_fresh = self.rates.at(n)
        dt = self.dt
        return min(1.0, dt / fresh), min(1.0, dt / memory), min(1.0, dt / back), cost * dt, cost_fresh * dt

    def step(self, x: np.ndarray, present: float) -> np.ndarray:
        """The expected state one step later (x as STATE)."""
        return np.array(self.advance(tuple(float(v) for v in x), present))

    def advance(self, x: tuple[float, ...], present: float) -> tuple[float, ...]:
        """:meth:`step` on a tuple of floats (the loop of a trajectory)."""
        sf, sm, r, j, df, dm, dr = x
        jmax, loss, source = self._world
        n = sf + sm + r
        theta = 1.0 - (j - df - dm - dr) / jmax
        draft, stay = self.rule.decisions(n, theta, present, self.redecide)
        drafts = (present - n) * draft
        qf, qm, qr, cost, cost_f = self.legs(n)
        home = qr * r
        df_, dm_, dr_ = df + cost_f * sf, dm + cost * sm, dr + cost * r
        energy = min(jmax, j - loss + home * source - qr * dr_)
        return (sf - qf * sf + drafts, sm - qm * sm + home * stay, r + qf * sf + qm * sm - home,
                energy, df_ * (1 - qf), dm_ * (1 - qm), dr_ * (1 - qr) + qf * df_ + qm * dm_)

    def initial(self) -> np.ndarray:
        """The scenario's start: every robot idle, no deficit, J = J(0)."""
        return np.array([0.0, 0.0, 0.0, self.scenario.energy.initial, 0.0, 0.0, 0.0])

    def jacobian(self, x: np.ndarray, present: float, h: float = 1e-7) -> np.ndarray:
        """d step / d x by central differences."""
        out = np.empty((x.size, x.size))
        for k in range(x.size):
            e = np.zeros(x.size)
            e[k] = h * max(1.0, abs(float(x[k])))
            out[:, k] = (self.step(x + e, present) - self.step(x - e, present)) / (2 * e[k])
        return out


def model(scenario: Scenario, mechanism: Any = None, measured: Rates | None = None) -> MeanField:
    """The mean-field map of ``scenario`` with its own mechanism, or ``mechanism`` (a name or an instance)."""
    if isinstance(mechanism, str):
        from colony_abm.mechanisms import registry

        own = scenario.mechanism.params if mechanism == scenario.mechanism.name else {}
        mechanism = registry.build(mechanism, own)
    if mechanism is None:
        mechanism = build_mechanism(scenario)
    rule = Rule.of(mechanism)
    return MeanField(scenario, rule, measured or rates(scenario), scenario.robots.after_delivery == "redecide")


def system_energy(x: np.ndarray) -> float:
    """J - D: the colony fails when it reaches 0."""
    return float(x[3] - x[4] - x[5] - x[6])


def active(x: np.ndarray) -> float:
    return float(x[0] + x[1] + x[2])


# ---------------------------------------------------------------- removals and trajectories


def remove(x: np.ndarray, present: float, count: float, choice: str = "random") -> tuple[np.ndarray, float]:
    """The expected state after ``count`` robots leave with what they carry (choice as the human's).

    ``random`` (and ``ids``, treated as random) takes the same fraction of
    every group; ``foragers_first`` the active groups first, in proportion;
    ``idle_first`` the idle ones first.
    """
    count = min(float(count), present)
    if count <= 0:
        return x.copy(), present
    n = active(x)
    idle = present - n
    if choice == "foragers_first":
        from_active = min(count, n)
    elif choice == "idle_first":
        from_active = max(0.0, count - idle)
    else:
        from_active = count * n / present
    keep = 1.0 - from_active / n if n > 0 else 1.0
    y = x.copy()
    for k in (0, 1, 2, 4, 5, 6):
        y[k] *= keep
    return y, present - count


@dataclass(frozen=True)
class Trajectory:
    """A run of the map: one row per step until the horizon or the failure."""

    frame: pd.DataFrame     # t, theta, idle, searching, returning, energy, system_energy, present
    failed_at: float | None
    final: tuple[tuple[float, ...], float] = ((), 0.0)   # the last state (as STATE) and the robots present

    @property
    def survived(self) -> bool:
        return self.failed_at is None

    def mean_active(self, window: tuple[float, float] = MEAN_WINDOW) -> float:
        """Time-mean of searching + returning robots over ``window`` (NaN if the run ended before it)."""
        f = self.frame
        rows = f[(f.t >= window[0]) & (f.t <= window[1])]
        return float((rows.searching + rows.returning).mean()) if len(rows) else math.nan


def _removal_steps(mf: MeanField, removals: Sequence[tuple[float, float, str]]) -> dict[int, list]:
    out: dict[int, list] = {}
    for time, count, choice in removals:
        out.setdefault(max(0, math.ceil(time / mf.dt - 1e-9)), []).append((count, choice))
    return out


def scheduled(scenario: Scenario) -> list[tuple[float, float, str]]:
    """The scenario's recruitments as (time, count, choice)."""
    return [(r.time, float(r.count), r.choice) for r in scenario.human.recruitments]


def simulate(mf: MeanField, removals: Sequence[tuple[float, float, str]] | None = None,
             start: tuple[np.ndarray, float, int] | None = None, record: bool = True) -> Trajectory:
    """Iterate the map from the scenario's start (or ``start``: state, present, step) to the horizon.

    ``removals`` default to the scenario's recruitments. Without ``record``
    the frame holds the last row only (for the many runs of a tolerance or phase map).
    """
    s = mf.scenario
    x0, present, first = start if start is not None else (mf.initial(), float(s.robots.count), 0)
    x = tuple(float(v) for v in x0)
    at = _removal_steps(mf, scheduled(s) if removals is None else removals)
    rows: list[tuple[float, ...]] = []
    failed, jmax, last = None, s.energy.capacity, s.time.steps - 1
    for k in range(first, s.time.steps):
        for count, choice in at.get(k, []):
            y, present = remove(np.array(x), present, count, choice)
            x = tuple(float(v) for v in y)
        w = x[3] - x[4] - x[5] - x[6]
        if record or k == last or w <= 0:
            rows.append((k * mf.dt, 1.0 - w / jmax, present - x[0] - x[1] - x[2], x[0] + x[1], x[2], x[3], w, present))
        if w <= 0:
            failed = k * mf.dt
            break
        if k < last:
            x = mf.advance(x, present)
    frame = pd.DataFrame(rows, columns=list(FRAME_COLUMNS))
    return Trajectory(frame, failed, (x, present))


def sustains(mf: MeanField, run: Trajectory, horizons: float = SUSTAIN_HORIZONS) -> bool:
    """Whether the map, continued from ``run``'s last state for ``horizons`` more horizons, never fails."""
    if not run.survived:
        return False
    x, present = run.final
    for _ in range(int(horizons * mf.scenario.time.steps)):
        x = mf.advance(x, present)
        if x[3] - x[4] - x[5] - x[6] <= 0:
            return False
    return True


def state_at(mf: MeanField, time: float) -> tuple[np.ndarray, float, int]:
    """The state, robots present and step index reached at ``time`` by the intact map (None if failed)."""
    s = mf.scenario
    stop = max(0, math.ceil(time / mf.dt - 1e-9))
    x, present = mf.initial(), float(s.robots.count)
    for _ in range(min(stop, s.time.steps - 1)):
        if system_energy(x) <= 0:
            break
        x = mf.step(x, present)
    return x, present, min(stop, s.time.steps - 1)


# ---------------------------------------------------------------- fixed points


@dataclass(frozen=True)
class FixedPoint:
    """A fixed point of the map for ``present`` robots, with its Jacobian's eigenvalues."""

    present: float
    theta: float
    state: np.ndarray
    eigenvalues: np.ndarray
    residual: float    # largest |map(x) - x|

    @property
    def active(self) -> float:
        return active(self.state)

    @property
    def stable(self) -> bool:
        """All eigenvalues strictly inside the unit circle."""
        return bool(np.max(np.abs(self.eigenvalues)) < 1.0 - 1e-9)


def _idle_balance(mf: MeanField, n: float, theta: float, present: float) -> float:
    """Drafts less the robots going idle, a step, in the stationary flows at fixed (n, theta)."""
    qf, qm, qr, _, _ = mf.legs(n)
    pr = mf.rule.stay(n, theta, present) if mf.redecide else 0.0
    deliveries = n / ((1 - pr) / qf + pr / qm + 1 / qr)
    return (present - n) * mf.rule.draft(n, theta, present) - deliveries * (1 - pr)


def _stationary(mf: MeanField, n: float, theta: float, present: float) -> tuple[np.ndarray, float]:
    """The state of the stationary flows with n active at theta, and its deliveries a step."""
    qf, qm, qr, c, cf = mf.legs(n)
    pr = mf.rule.stay(n, theta, present) if mf.redecide else 0.0
    deliveries = n / ((1 - pr) / qf + pr / qm + 1 / qr)
    sf, sm, r = deliveries * (1 - pr) / qf, deliveries * pr / qm, deliveries / qr
    df, dm = cf * sf * (1 - qf) / qf, c * sm * (1 - qm) / qm
    dr = (c * r * (1 - qr) + cf * sf + c * sm) / qr
    j = mf.scenario.energy.capacity * (1 - theta) + df + dm + dr
    return np.array([sf, sm, r, j, df, dm, dr]), deliveries


def _candidates(mf: MeanField, present: float) -> list[np.ndarray]:
    """Starting points for Newton, from a scan of theta.

    At each theta the robots' balance is solved for n (every root on a grid
    of n); between neighbouring thetas an interior point lies where the
    energy balance changes sign (the store below J_max), a capped one where
    the store needed crosses J_max with a surplus.
    """
    jmax = mf.scenario.energy.capacity
    found: list[np.ndarray] = []
    previous: list[tuple[float, float, np.ndarray]] = []
    for roots in _scan(mf, present):
        for n, gain, y in roots:
            near = min(previous, key=lambda p: abs(p[0] - n), default=None)
            if near is None:
                continue
            if near[1] * gain <= 0 and y[3] <= jmax:
                found.append(y.copy())
            if near[2][3] > jmax >= y[3] and gain > 0:
                cap = y.copy()
                cap[3] = jmax
                found.append(cap)
        previous = roots
    return found


def _scan(mf: MeanField, present: float) -> list[list[tuple[float, float, np.ndarray]]]:
    """The robots' balance roots at each theta of the grid, in order, the grid refined FOLD_STEPS
    times between two thetas where a branch of roots ends or jumps (their numbers of roots differ, or
    a root moves more than one n cell): the stretch before a fold can hold a fixed point."""
    ns = np.linspace(0.0, present, N_GRID)
    cell = present / (N_GRID - 1)

    def broken(a: list, b: list) -> bool:
        return len(a) != len(b) or any(abs(x[0] - y[0]) > cell for x, y in zip(a, b, strict=True))

    grid = [float(v) for v in np.linspace(0.0, 1.0 - 1e-6, THETA_GRID)]
    at_grid = _roots_at(mf, ns, grid, present)
    out: list[list[tuple[float, float, np.ndarray]]] = []
    for k, (theta, roots) in enumerate(zip(grid, at_grid, strict=True)):
        if k > 0 and broken(out[-1], roots):
            out.extend(_roots_at(mf, ns, [float(v) for v in np.linspace(grid[k - 1], theta, FOLD_STEPS + 2)[1:-1]],
                                 present))
        out.append(roots)
    return out


def _roots_at(mf: MeanField, ns: np.ndarray, thetas: Sequence[float],
              present: float) -> list[list[tuple[float, float, np.ndarray]]]:
    """For each theta, (n, energy gained a step, state) at every root of the robots' balance in n: the
    balance on the grid ``ns`` brackets them, the Illinois method finds them (all thetas in columns
    where the rule allows, :mod:`meanfield_batch`, root for root the scalar method's)."""
    from colony_abm.theory import meanfield_batch

    if not meanfield_batch.supports(mf.rule):
        return [[_root(mf, float(lo), float(hi), theta, present) for lo, hi in _brackets(mf, ns, theta, present)]
                for theta in thetas]
    grid_n = np.tile(ns, len(thetas))
    grid_theta = np.repeat(np.asarray(thetas, dtype=np.float64), ns.size)
    res = meanfield_batch.idle_balance(mf, grid_n, grid_theta, present).reshape(len(thetas), ns.size)
    where = [(t, lo, hi) for t in range(len(thetas)) for lo, hi in _bracketed(ns, res[t].tolist())]
    at = np.array([thetas[t] for t, _, _ in where])
    n = meanfield_batch.illinois(lambda x, lanes: meanfield_batch.idle_balance(mf, x, at[lanes], present),
                                 np.array([lo for _, lo, _ in where]), np.array([hi for _, _, hi in where]))
    out: list[list[tuple[float, float, np.ndarray]]] = [[] for _ in thetas]
    for (t, _, _), root in zip(where, n.tolist(), strict=True):
        out[t].append(_settled(mf, root, thetas[t], present))
    return out


def _brackets(mf: MeanField, ns: np.ndarray, theta: float, present: float) -> list[tuple[float, float]]:
    return _bracketed(ns, [_idle_balance(mf, float(n), theta, present) for n in ns])


def _bracketed(ns: np.ndarray, res: Sequence[float]) -> list[tuple[float, float]]:
    """The grid cells [n_a, n_a+1] where the balance changes sign or is 0 at n_a, and [N, N] if it is 0
    at the grid's end (every robot active: the rule's dominance region, where no robot goes idle)."""
    out = [(ns[a], ns[a + 1]) for a in range(len(ns) - 1) if res[a] == 0 or res[a] * res[a + 1] < 0]
    return [*out, (ns[-1], ns[-1])] if res[-1] == 0 else out


def _root(mf: MeanField, lo: float, hi: float, theta: float, present: float) -> tuple[float, float, np.ndarray]:
    """(n, energy gained a step, state) where the robots balance in [lo, hi] (the Illinois method)."""
    return _settled(mf, _illinois(lambda v: _idle_balance(mf, v, theta, present), lo, hi), theta, present)


def _settled(mf: MeanField, n: float, theta: float, present: float) -> tuple[float, float, np.ndarray]:
    """(n, energy gained a step, state) of the stationary flows with n active at theta."""
    s = mf.scenario
    y, deliveries = _stationary(mf, n, theta, present)
    _, _, _, c, cf = mf.legs(n)
    gain = deliveries * s.sources.energy - mf.dt * s.energy.trickle_loss - cf * y[0] - c * (y[1] + y[2])
    return n, gain, y


def _illinois(f: Any, lo: float, hi: float, xtol: float = 1e-9, maxiter: int = 100) -> float:
    """A zero of f in [lo, hi], where f(lo) and f(hi) differ in sign or one is 0: the false position
    with the Illinois rule (an end kept twice has its value halved), so the bracket shrinks from both
    sides, superlinearly. Stops when a step moves less than ``xtol`` (the point only seeds Newton's
    method, which polishes the fixed point; SciPy's brentq would cost this command its 0.3 s import)."""
    flo, fhi = f(lo), f(hi)
    if flo == 0.0 or fhi == 0.0:
        return float(lo if flo == 0.0 else hi)
    x, kept = lo, 0
    for _ in range(maxiter):
        previous, x = x, (lo * fhi - hi * flo) / (fhi - flo)
        fx = f(x)
        if fx == 0.0 or abs(x - previous) < xtol:
            break
        if (fx > 0.0) == (fhi > 0.0):
            hi, fhi = x, fx
            flo, kept = (flo / 2.0 if kept == -1 else flo), -1
        else:
            lo, flo = x, fx
            fhi, kept = (fhi / 2.0 if kept == 1 else fhi), 1
    return float(x)


def _newton(mf: MeanField, x: np.ndarray, present: float) -> tuple[np.ndarray, float]:
    """Damped Newton on map(x) - x (a numerical Jacobian, steps halved until the residual falls).

    Returns the point and its largest residual (inf if it left the states).
    The rules' kinks (a clip, an integer of the two-point closure) can stall
    it; :func:`_polished` then lets the map itself run first.
    """
    try:
        residual = float(np.max(np.abs(mf.step(x, present) - x)))
        for _ in range(60):
            if residual < FIXED_POINT_TOL:
                break
            g = mf.step(x, present) - x
            dx = np.linalg.lstsq(mf.jacobian(x, present) - np.eye(x.size), -g, rcond=None)[0]
            for _ in range(30):
                y = x + dx
                if np.all(np.isfinite(y)) and -1e-9 <= active(y) <= present + 1e-9:
                    r = float(np.max(np.abs(mf.step(y, present) - y)))
                    if r < residual:
                        x, residual = y, r
                        break
                dx = dx / 2
            else:
                break
        return x, residual
    except (OverflowError, ValueError, np.linalg.LinAlgError):
        return x, math.inf


def _polished(mf: MeanField, guess: np.ndarray, present: float) -> tuple[np.ndarray, float]:
    """Newton from ``guess``; failing that, Newton after POLISH_STEPS steps of the map (a stable point's basin)."""
    x, residual = _newton(mf, guess, present)
    if residual <= 1e-9:
        return x, residual
    y = tuple(float(v) for v in guess)
    for _ in range(POLISH_STEPS):
        y = mf.advance(y, present)
        if y[3] - y[4] - y[5] - y[6] <= 0:
            return x, residual
    return _newton(mf, np.array(y), present)


def fixed_points(mf: MeanField, present: float | None = None) -> list[FixedPoint]:
    """The surviving fixed points (J - D > 0, 0 <= n <= N, J <= J_max) for ``present`` robots, by theta."""
    s = mf.scenario
    present = float(s.robots.count if present is None else present)
    out: list[FixedPoint] = []
    for guess in _candidates(mf, present):
        x, residual = _polished(mf, guess, present)
        n = active(x)
        if residual > 1e-9 or system_energy(x) <= 0 or not (-1e-9 <= n <= present + 1e-9) \
                or x[3] > s.energy.capacity + 1e-9 or np.any(x < -1e-9):
            continue
        theta = 1.0 - system_energy(x) / s.energy.capacity
        if any(abs(theta - p.theta) < 1e-7 for p in out):
            continue
        out.append(FixedPoint(present, theta, x, np.linalg.eigvals(mf.jacobian(x, present)), residual))
    return sorted(out, key=lambda p: p.theta)


def bifurcation(mf: MeanField) -> pd.DataFrame:
    """Fixed points against the robots present, 0..N: present, theta, active, stable."""
    rows = [(int(k), p.theta, p.active, p.stable) for k in range(mf.scenario.robots.count + 1)
            for p in fixed_points(mf, float(k))]
    return pd.DataFrame(rows, columns=["present", "theta", "active", "stable"])


# ---------------------------------------------------------------- tolerance and phase map


def removal_event(scenario: Scenario) -> tuple[float, str]:
    """(time, choice) of the scenario's first recruitment (mid-horizon, random, if it has none)."""
    recruitments = scenario.human.recruitments
    if not recruitments:
        return 0.5 * scenario.time.horizon, "random"
    return recruitments[0].time, recruitments[0].choice


def survival_by_count(mf: MeanField) -> pd.DataFrame:
    """For each count 0..N removed at the removal time: survived (to the horizon) and sustained.

    ``sustained``: the map goes on without failing for SUSTAIN_HORIZONS more
    horizons (it reaches a surviving state, not merely outlasts the run). It
    is checked from the largest count that survived downward, until a count
    sustains (the counts below it are taken to sustain, fewer removed never
    hurting: the rows say ``checked``).
    """
    time, choice = removal_event(mf.scenario)
    x, present, k = state_at(mf, time)
    runs = []
    for count in range(mf.scenario.robots.count + 1):
        y, left = remove(x, present, float(count), choice)
        runs.append(simulate(mf, removals=[], start=(y, left, k), record=False) if system_energy(x) > 0 else None)
    survived = [r is not None and r.survived for r in runs]
    sustained, checked = [False] * len(runs), [False] * len(runs)
    for count in reversed(range(len(runs))):
        if survived[count]:
            checked[count] = True
            if sustains(mf, runs[count]):  # type: ignore[arg-type]
                sustained[: count + 1] = [bool(v) for v in survived[: count + 1]]
                break
    return pd.DataFrame({"count": range(len(runs)), "survived": survived, "sustained": sustained,
                         "checked": checked})


def tolerance(mf: MeanField, sustained: bool = False, table: pd.DataFrame | None = None) -> int:
    """The largest count removed at the removal time after which the map survives to the horizon
    (with ``sustained``: goes on surviving); -1 if not even 0."""
    table = survival_by_count(mf) if table is None else table
    alive = table[table["sustained" if sustained else "survived"]]["count"]
    return int(alive.max()) if len(alive) else -1


def intact(scenario: Scenario) -> Scenario:
    """The scenario without its recruitments."""
    return scenario.replace({"human.recruitments": []})


def phase_map(mf: MeanField, x_name: str, x_values: Sequence[float] | np.ndarray, y_name: str,
              y_values: Sequence[float] | np.ndarray) -> pd.DataFrame:
    """Predicted survival of the scenario (its removals included) over two mechanism parameters.

    A name is a field of the mechanism (``lambda`` for ``lam``, as in a
    scenario); the trip times do not depend on them, so they are measured once.
    """
    aliases = phase_fields(mf.rule.mechanism, x_name, y_name)
    cells = [(float(xv), float(yv)) for xv in x_values for yv in y_values]
    survived = _cells_survive(mf, [{aliases.get(x_name, x_name): xv, aliases.get(y_name, y_name): yv}
                                   for xv, yv in cells])
    return pd.DataFrame([(xv, yv, alive) for (xv, yv), alive in zip(cells, survived, strict=True)],
                        columns=[x_name, y_name, "survived"])


def phase_fields(mechanism: Any, x_name: str, y_name: str) -> dict[str, str]:
    """The mechanism's aliases, once both names are checked to be its parameters (one line if not)."""
    aliases = getattr(type(mechanism), "aliases", {})
    fields = {f.name for f in dataclasses.fields(mechanism)}
    for name in (x_name, y_name):
        if aliases.get(name, name) not in fields:
            raise ScenarioError(f"--phase: {name!r} is not a parameter of {mechanism.name} "
                                f"(known: {', '.join(sorted(fields))})")
    return aliases


def _cells_survive(mf: MeanField, cells: Sequence[dict[str, float]]) -> list[bool]:
    """Whether the scenario survives with each cell's mechanism parameters: all cells in columns (one
    mechanism whose fields are columns) where the rule allows, else one run a cell."""
    from colony_abm.theory import meanfield_batch

    mechanism = mf.rule.mechanism
    if not cells:
        return []
    if not meanfield_batch.supports(mf.rule):
        return [simulate(dataclasses.replace(mf, rule=Rule.of(dataclasses.replace(mechanism, **cell))),
                         record=False).survived for cell in cells]
    columns = {name: np.array([cell[name] for cell in cells]) for name in cells[0]}
    stack = dataclasses.replace(mf, rule=dataclasses.replace(mf.rule, mechanism=meanfield_batch.stacked(mechanism,
                                                                                                      columns)))
    lanes = len(cells)
    start = np.repeat(mf.initial()[:, None], lanes, axis=1)
    present = np.full(lanes, float(mf.scenario.robots.count))
    steps = _removal_steps(mf, scheduled(mf.scenario))
    return [bool(v) for v in meanfield_batch.simulate(stack, start, present, 0, steps).survived]
