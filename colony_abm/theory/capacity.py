"""The capacity limit, measured by simulation: how many always-foraging robots hold the colony.

A *team* of k robots always forages among the scenario's own N robots (the
other N - k stay idle in the nest, crowding it as in the scenario), with no
human and no trickle, for at least ``HORIZON`` seconds at the scenario's step
and each of ``SEEDS``. Twice: robots that forage on after each delivery (and
keep their memory of a source), and robots that start every trip from scratch
(idle after each delivery, memory cleared, drafted again at the next step, as
a robot just drafted does).

The simulated dynamics do not depend on the trickle loss, the cost per metre
or the source energy (an always-forage rule ignores the signal; the
simulation runs with no cost and no loss, so it never fails): those enter
only the rates, computed per seed s from the run's deliveries D_s, the
distance every robot moved M_s and its length T_s:

- delivery rate      = D_s / T_s                                   (deliveries / s)
- net energy rate    = (D_s * source energy - cost per metre * M_s) / T_s - trickle loss   (units / s)

each given as its mean over seeds with a Student-t interval at ``LEVEL``. A
team *covers the loss* when its mean net rate is >= 0: its deliveries pay
for the trickle and for its own movement (the deficits its robots run up).

:class:`Capacity` (from :func:`measure`):

- ``K``: the smallest k <= N whose team that forages on covers the loss, None
  if no team of at most N robots out-forages the loss (never a silent N + 1);
  ``K_interval`` = (smallest k whose upper bound is >= 0, smallest k whose
  lower bound is >= 0); either end None if no k <= N qualifies;
- ``K_fresh``, ``K_fresh_interval``: the same for teams that start every trip from scratch;
- ``theta_late`` = max(0, 1 - loss * T_fresh / J_max), T_fresh the fresh
  team's robot-seconds per delivery (at k = K_fresh, else at the largest team
  measured): the last urgency at which a robot drafted can bring energy home
  before the colony fails; ``theta_late_interval`` from T_fresh's interval;
- ``teams``, ``fresh_teams``: one :class:`Team` per k measured (every k from 1
  up to ``LINEAR``, then a grid growing by ``GROWTH`` with bisection for the
  first k that covers; up to the first k whose lower bound covers the loss, or N;
  above ``LARGE`` robots a doubling grid and ``LARGE_SEEDS`` only, to keep a
  colony of hundreds measurable in minutes: its K is exact where the net rate
  rises with k, its intervals wider);
- ``trip_time`` / ``fresh_trip_time``: robot-seconds per delivery at K / K_fresh;
- ``trip_times_memory``: the durations (s) of the trips from memory (from a
  delivery to the robot's next, its first trip left out) at team K;
  ``trip_times_fresh``: the durations of trips from scratch (draft to
  delivery) at team K_fresh (each at the largest team measured if None);
- ``cost_per_trip`` / ``fresh_cost_per_trip``: the movement cost (units) per
  delivery, cost per metre * distance / deliveries, at the same teams.

By construction K and K_fresh are non-decreasing in the loss and the cost per
metre and non-increasing in the source energy (the same simulations, rates
shifted monotonically), and K <= N wherever the team of all N robots covers
the loss. Cached per world (the scenario without mechanism, human, recording,
observation, information, loss, costs and source energy) and team.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from colony_abm.config import Scenario
from colony_abm.runtime import cache

SEEDS = tuple(range(12))
HORIZON = 1800.0   # s, at least (the scenario's horizon if longer): a trip from scratch takes minutes
LEVEL = 0.95
MODES = ("redecide", "idle")   # forage on (memory kept); idle after each delivery (from scratch)
LINEAR = 24        # every team size up to this one is measured; above it a grid
GROWTH = 1.25      # the grid's ratio
LARGE = 48         # above this many robots: a doubling grid from 1 and LARGE_SEEDS seeds (time)
LARGE_SEEDS = SEEDS[:3]
T_QUANTILES = {(11, 0.975): 2.200985160091639, (2, 0.975): 4.302652729749462}  # stdtrit(df, q), SciPy 1.17
CODE = ("fields.py", "config/*.py", "mechanisms/*.py", "core/*.py", "theory/capacity.py")  # what the runs depend on
NO_TEAM = "no team of at most {n} robots out-forages the loss"


@dataclass(frozen=True)
class Team:
    """k always-foraging robots: their delivery and net energy rates (mean and interval over seeds)."""

    size: int
    delivery_rate: float                      # deliveries / s
    delivery_rate_interval: tuple[float, float]
    net_rate: float                           # units / s: deliveries' energy - movement cost - trickle
    net_rate_interval: tuple[float, float]
    trip_time: float                          # robot-seconds per delivery (inf if none)
    trip_time_interval: tuple[float, float]
    cost_per_trip: float                      # movement cost per delivery, units (inf if none)

    @property
    def covers(self) -> bool:
        """Whether the team's mean net rate is >= 0."""
        return self.net_rate >= 0.0


@dataclass(frozen=True)
class Capacity:
    """The measured capacity limits of a scenario (see the module docstring)."""

    robots: int
    K: int | None
    K_interval: tuple[int | None, int | None]
    K_fresh: int | None
    K_fresh_interval: tuple[int | None, int | None]
    theta_late: float
    theta_late_interval: tuple[float, float]
    teams: tuple[Team, ...]
    fresh_teams: tuple[Team, ...]
    trip_time: float
    fresh_trip_time: float
    trip_times_memory: tuple[float, ...]
    trip_times_fresh: tuple[float, ...]
    cost_per_trip: float
    fresh_cost_per_trip: float

    def needed(self, fresh: bool = False) -> int:
        """K (or K_fresh) as a count to compare robots with: robots + 1 when no team covers the loss."""
        k = self.K_fresh if fresh else self.K
        return self.robots + 1 if k is None else k

    def line(self) -> str:
        """``capacity: K = <int> [lo, hi], K_fresh = <int> [lo, hi], theta_late = <float> [lo, hi]``."""
        lo, hi = self.theta_late_interval
        return (f"capacity: K = {_count(self.K, self.K_interval, self.robots)}, "
                f"K_fresh = {_count(self.K_fresh, self.K_fresh_interval, self.robots)}, "
                f"theta_late = {self.theta_late:.3f} [{lo:.3f}, {hi:.3f}]")


def _count(k: int | None, interval: tuple[int | None, int | None], robots: int) -> str:
    ends = ", ".join("none" if e is None else str(e) for e in interval)
    return f"{k} [{ends}]" if k is not None else f"none [{ends}] ({NO_TEAM.format(n=robots)})"


@dataclass(frozen=True)
class _Runs:
    """Per seed: deliveries, distance moved by all robots (m), run length (s); trip durations pooled."""

    deliveries: np.ndarray
    distance: np.ndarray
    seconds: np.ndarray
    trips: tuple[float, ...]


def measure(scenario: Scenario) -> Capacity:
    """The capacity limits of ``scenario`` by simulating always-foraging teams (module docstring)."""
    world = _world_key(scenario)
    loss = float(scenario.energy.trickle_loss)
    energy, cost = float(scenario.sources.energy), float(scenario.robots.cost_per_metre)
    n = int(scenario.robots.count)
    on = _scan(world, n, "redecide", loss, energy, cost)
    fresh = _scan(world, n, "idle", loss, energy, cost)
    k, k_interval, at = _limit(on)
    kf, kf_interval, at_fresh = _limit(fresh)
    fresh_team = fresh[at_fresh]
    late = _late(loss, fresh_team.trip_time, scenario.energy.capacity)
    late_interval = (_late(loss, fresh_team.trip_time_interval[1], scenario.energy.capacity),
                     _late(loss, fresh_team.trip_time_interval[0], scenario.energy.capacity))
    return Capacity(
        robots=n, K=k, K_interval=k_interval, K_fresh=kf, K_fresh_interval=kf_interval,
        theta_late=late, theta_late_interval=late_interval, teams=tuple(on), fresh_teams=tuple(fresh),
        trip_time=on[at].trip_time, fresh_trip_time=fresh_team.trip_time,
        trip_times_memory=_runs(world, n, on[at].size, "redecide").trips,
        trip_times_fresh=_runs(world, n, fresh_team.size, "idle").trips,
        cost_per_trip=on[at].cost_per_trip, fresh_cost_per_trip=fresh_team.cost_per_trip)


def _late(loss: float, trip: float, capacity: float) -> float:
    return max(0.0, 1.0 - loss * trip / capacity) if math.isfinite(trip) else 0.0


def _limit(teams: list[Team]) -> tuple[int | None, tuple[int | None, int | None], int]:
    """(K, (lo, hi), index of the team K names, else of the largest measured)."""
    def first(ok: list[bool]) -> int | None:
        return next((t.size for t, o in zip(teams, ok, strict=True) if o), None)

    k = first([t.covers for t in teams])
    lo = first([t.net_rate_interval[1] >= 0 for t in teams])
    hi = first([t.net_rate_interval[0] >= 0 for t in teams])
    at = next(i for i, t in enumerate(teams) if t.size == k) if k is not None else len(teams) - 1
    return k, (lo, hi), at


def sizes(robots: int) -> list[int]:
    """The team sizes tried, in order: every k up to LINEAR, then a grid growing by GROWTH, then N.

    Above LARGE robots: 1, 2, 4, ... doubling, then N (the bisection fills the last gap).
    """
    out = list(range(1, min(robots, LINEAR if robots <= LARGE else 1) + 1))
    growth = GROWTH if robots <= LARGE else 2.0
    while out[-1] < robots:
        out.append(min(robots, max(out[-1] + 1, math.ceil(out[-1] * growth))))
    return out


def _scan(world: str, robots: int, mode: str, loss: float, energy: float, cost: float) -> list[Team]:
    """Teams of the sizes tried until one's lower bound covers the loss (or all N robots).

    Past a gap of the grid, the first team that covers the loss is preceded by
    the teams between it and the last that did not (bisection on the mean), so
    K is exact where the net rate rises with k.
    """
    out: list[Team] = []
    for k in sizes(robots):
        out.append(team(_runs(world, robots, k, mode), k, loss, energy, cost))
        if out[-1].covers and len(out) > 1 and out[-2].size < k - 1 and not out[-2].covers:
            out[-1:] = _bisect(world, robots, mode, (loss, energy, cost), out[-2], out[-1])
        if out[-1].net_rate_interval[0] >= 0:
            break
    return sorted({t.size: t for t in out}.values(), key=lambda t: t.size)


def _bisect(world: str, robots: int, mode: str, rates: tuple[float, float, float],
            short: Team, covering: Team) -> list[Team]:
    """The teams measured between ``short`` (does not cover) and ``covering``, ending at the smallest that covers."""
    found = [covering]
    lo, hi = short.size, covering.size
    while hi - lo > 1:
        mid = (lo + hi) // 2
        found.append(team(_runs(world, robots, mid, mode), mid, *rates))
        lo, hi = (lo, mid) if found[-1].covers else (mid, hi)
    return sorted(found, key=lambda t: t.size)


def team(runs: _Runs, k: int, loss: float, energy: float, cost: float) -> Team:
    """The rates of a team of k from its runs (module docstring), each with its interval."""
    per_second = runs.deliveries / runs.seconds
    net = (runs.deliveries * energy - cost * runs.distance) / runs.seconds - loss
    with np.errstate(divide="ignore", invalid="ignore"):
        trip = np.where(runs.deliveries > 0, k * runs.seconds / np.maximum(runs.deliveries, 1), np.inf)
    total = float(runs.deliveries.sum())
    mean_trip = float(k * runs.seconds.sum() / total) if total else math.inf
    per_trip = float(cost * runs.distance.sum() / total) if total else math.inf
    return Team(k, float(per_second.mean()), _interval(per_second), float(net.mean()), _interval(net),
                mean_trip, _interval(trip) if np.all(np.isfinite(trip)) else (mean_trip, math.inf), per_trip)


def _interval(values: np.ndarray) -> tuple[float, float]:
    """The Student-t interval of the mean at LEVEL (the mean itself when the values do not vary)."""
    mean = float(values.mean())
    spread = float(values.std(ddof=1)) / math.sqrt(len(values)) if len(values) > 1 else 0.0
    if spread == 0.0:
        return mean, mean
    half = t_quantile(len(values) - 1, 0.5 + LEVEL / 2) * spread
    return mean - half, mean + half


def t_quantile(df: int, q: float) -> float:
    """Student's t quantile: SciPy's ``stdtrit(df, q)``, from :data:`T_QUANTILES` for the seeds' counts.

    The table spares a batch's workers SciPy's special functions (0.15 s of a worker's first run).
    """
    known = T_QUANTILES.get((df, q))
    if known is not None:
        return known
    from scipy import special

    return float(special.stdtrit(df, q))


def _world_key(scenario: Scenario) -> str:
    """What the simulated dynamics depend on: the scenario without what only enters the rates.

    The engine is left out too: both engines give identical runs, so the teams are always
    simulated by the compiled one (the agents engine would take minutes for the same numbers).
    """
    data = scenario.to_dict()
    for section in ("name", "mechanism", "human", "recording", "observation", "information", "engine"):
        data.pop(section, None)
    data["robots"] = {k: v for k, v in data["robots"].items()
                      if k not in ("costs", "cost_spread", "cost_per_metre", "after_delivery")}
    data["energy"] = {}
    data["sources"] = {k: v for k, v in data["sources"].items() if k != "energy"}
    return json.dumps(data, sort_keys=True, default=str)


@lru_cache(maxsize=512)
def _runs(world: str, robots: int, k: int, mode: str) -> _Runs:
    """A team of k among ``robots`` in ``world`` for every seed: from the on-disk cache
    (:mod:`colony_abm.runtime.cache`, keyed by the inputs and the simulation's code), or simulated now."""
    seeds = SEEDS if robots <= LARGE else LARGE_SEEDS
    name = cache.key("capacity", [world, robots, k, mode, list(seeds), HORIZON], CODE)
    stored = cache.get(name)
    if stored is not None:
        return _Runs(np.asarray(stored["deliveries"], dtype=np.float64), np.asarray(stored["distance"]),
                     np.asarray(stored["seconds"]), tuple(stored["trips"]))
    runs = _simulate(world, robots, k, mode, seeds)
    cache.put(name, {"deliveries": runs.deliveries.tolist(), "distance": runs.distance.tolist(),
                     "seconds": runs.seconds.tolist(), "trips": list(runs.trips)})
    return runs


def _simulate(world: str, robots: int, k: int, mode: str, seeds: Sequence[int]) -> _Runs:
    """Simulate a team of k among ``robots`` in ``world`` for each of ``seeds`` (the module docstring's runs)."""
    from colony_abm.config import from_mapping
    from colony_abm.core.model import ColonyModel

    data = json.loads(world)
    data["robots"].update(count=robots, costs=[], cost_spread=0.0, speeds=[], after_delivery=mode,
                          cost_per_metre=0.0)
    data["energy"] = {"trickle_loss": 0.0, "capacity": 100.0, "initial": 100.0}
    data["sources"]["energy"] = 1.0
    # thresholds on the signal s in (0, 1]: 2 forages always, -1 never
    data["mechanism"] = {"name": "response_threshold",
                         "params": {"thresholds": [2.0] * k + [-1.0] * (robots - k)}}
    data["recording"] = {"timeseries": False, "every": 1, "snapshots": []}
    data["human"] = {"recruitments": []}
    dt = data["time"]["horizon"] / (data["time"]["steps"] - 1)
    if data["time"]["horizon"] < HORIZON:  # a short run would see too few trips
        steps = math.ceil(HORIZON / dt) + 1
        data["time"].update(horizon=dt * (steps - 1), steps=steps)
    scenario = from_mapping(data)
    deliveries, distance, seconds, trips = [], [], [], []
    for seed in seeds:
        model = ColonyModel(scenario, seed=seed)
        model.run()
        rows = model.log.rows  # built from the log's blocks: once
        deliveries.append(sum(1 for e in rows if e.kind == "delivery"))
        distance.append(float(model.swarm.distance.sum()))
        seconds.append(float(model.t_end))
        trips.extend(_trip_durations(rows, fresh=mode == "idle"))
    return _Runs(np.asarray(deliveries, dtype=np.float64), np.asarray(distance), np.asarray(seconds),
                 tuple(trips))


def _trip_durations(rows: list, fresh: bool) -> list[float]:
    """Trip durations from the events: from scratch, draft to delivery; from memory, delivery to delivery."""
    start: dict[int, float] = {}
    first: set[int] = set()
    out = []
    for e in rows:
        if e.kind == "draft" and (fresh or e.robot not in start):
            start[e.robot] = e.t
            first.add(e.robot)
        elif e.kind == "delivery" and e.robot in start:
            if fresh or e.robot not in first:
                out.append(e.t - start[e.robot])
            first.discard(e.robot)
            start[e.robot] = e.t
    return out
