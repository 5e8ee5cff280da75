"""Scenarios: every quantity of the model, validated, loadable from TOML.

A scenario is a tree of frozen dataclasses. It is built from a plain mapping
(a parsed TOML file, a preset, or a dict in Python) by :func:`from_mapping`,
which rejects unknown keys, wrong types and out-of-range values with a
:class:`~colony_abm.errors.ScenarioError` whose one-line message names the
field. Command-line overrides are ``section.key=value`` strings whose values
are read as TOML literals (``arena.radius=40``, ``robots.after_delivery="idle"``
or simply ``robots.after_delivery=idle``).

The published simulation's slips are switches under ``[slips]``; all are off
in the ``paper`` preset.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from colony_abm.config import geometry
from colony_abm.errors import ScenarioError
from colony_abm.fields import build_section, check_type, kind_of, set_dotted, spec
from colony_abm.mechanisms import registry
from colony_abm.mechanisms.contract import Mechanism as MechanismType
from colony_abm.runtime import limits

RECRUIT_CHOICES = ("random", "foragers_first", "idle_first", "ids")
INFORMATION_MODELS = ("broadcast", "delayed", "local")


@dataclass(frozen=True)
class Arena:
    """The disc world, centred on the colony (the nest)."""

    radius: float = spec(30.0, gt=0, doc="arena radius, m")
    nest_radius: float = spec(5.0, gt=0, doc="colony (nest) radius, m; the paper's text says 3")


@dataclass(frozen=True)
class Robots:
    """The robots: body, speed, sensing, energy use and post-delivery rule."""

    count: int = spec(12, ge=1, doc="number of robots N")
    radius: float = spec(0.25, gt=0, doc="body radius, m")
    max_speed: float = spec(1.0, gt=0, doc="maximum speed, m/s")
    sensing_horizon: float = spec(5.0, gt=0, doc="sensing horizon h, m (also the random-walk step)")
    cost_per_metre: float = spec(0.01, ge=0, doc="energy deficit per metre moved")
    after_delivery: str = spec("redecide", choices=("redecide", "idle"),
                                doc="redecide: the mechanism decides at once; idle: always Idle")
    costs: list[float] = spec([], doc="per-robot cost c_a (heterogeneous robots, Remark 4); empty: the mechanism's")
    cost_spread: float = spec(0.0, ge=0, doc="per-robot c_a drawn uniformly in c_a +- spread")
    speeds: list[float] = spec([], doc="per-robot maximum speed, m/s; empty: max_speed for all")
    speed_spread: float = spec(0.0, ge=0, doc="per-robot speed drawn uniformly in max_speed +- spread")


@dataclass(frozen=True)
class Sources:
    """Energy sources, one per equal angular slice of the source annulus."""

    count: int = spec(6, ge=1, doc="number of sources F")
    inner_radius: float = spec(-1.0, doc="inner radius of the source annulus, m; < 0 means 2 h")
    energy: float = spec(5.0, ge=0, doc="energy one source brings")
    memory_noise: float = spec(0.35, ge=0, doc="std of the remembered location / distance from centre")
    replacement: str = spec("same_place", choices=("same_place", "new_place"),
                             doc="where a picked-up source reappears")
    replacement_delay: float = spec(0.0, ge=0, doc="seconds before a picked-up source reappears")


@dataclass(frozen=True)
class Energy:
    """The colony's energy store."""

    capacity: float = spec(100.0, gt=0, doc="J_max")
    initial: float = spec(50.0, ge=0, doc="J(0)")
    trickle_loss: float = spec(0.1, ge=0, doc="trickle loss, units/s")


@dataclass(frozen=True)
class Time:
    """The sampled time grid: ``steps`` instants from 0 to ``horizon`` inclusive."""

    horizon: float = spec(1800.0, gt=0, doc="simulated seconds")
    steps: int = spec(1800, ge=2, doc="number of time samples, including t = 0")

    @property
    def dt(self) -> float:
        """The step length: horizon / (steps - 1) (linspace, as in the simulation)."""
        return self.horizon / (self.steps - 1)


@dataclass(frozen=True)
class Mechanism:
    """Which allocation mechanism the idle robots use, and its parameters."""

    name: str = spec("negative_feedback", doc="a registered mechanism name")
    params: dict[str, Any] = spec({"cost": 1.0, "kappa": 0.25, "lambda": 5.5},
                         doc="the mechanism's own parameters")


@dataclass(frozen=True)
class Observation:
    """How robots observe the broadcast signals: exactly, or with Gaussian noise per robot and step."""

    theta_noise: float = spec(0.0, ge=0, doc="std of the noise on theta each robot sees")
    n_noise: float = spec(0.0, ge=0, doc="std of the noise on n each robot sees")


@dataclass(frozen=True)
class Information:
    """What each robot believes about n and theta (docs/information.md): the truth, late news, or its neighbours'."""

    model: str = spec("broadcast", choices=INFORMATION_MODELS,
                       doc="broadcast: every robot knows the exact n and theta each step; delayed: the "
                           "broadcast arrives latency s late and each message may be lost; local: robots "
                           "estimate from their neighbours on a communication graph")
    latency: float = spec(0.0, ge=0, doc="delayed: seconds from a broadcast to its arrival")
    loss: float = spec(0.0, ge=0, le=1, doc="delayed: the chance that one robot misses one message")
    graph: str = spec("disc", choices=("disc", "nearest", "given"),
                       doc="local: who hears whom: robots within radius, each robot's k nearest, or edges")
    radius: float = spec(5.0, gt=0, doc="local, disc: communication radius, m (>= the arena's diameter: "
                                         "everyone hears everyone)")
    neighbours: int = spec(4, ge=1, doc="local, nearest: k, the robots each robot hears")
    edges: list[list[int]] = spec([], doc="local, given: [i, j] pairs of robot indices (0-based), undirected")
    estimate: str = spec("count", choices=("count", "gossip"),
                          doc="local: n as the active robots heard, scaled by robots present / robots "
                              "heard; or gossip averaging of the active fraction")
    mix: float = spec(0.1, gt=0, le=1, doc="local, gossip: weight of a robot's own state in its update")
    theta: str = spec("beacon", choices=("beacon", "carried"),
                       doc="local: theta read from the nest's beacon within beacon_range, or read at a "
                           "delivery and passed on as the freshest value a neighbour holds")
    beacon_range: float = spec(-1.0, doc="local: beacon range from the nest's centre, m; < 0 means the "
                                         "nest radius")


@dataclass(frozen=True)
class Safety:
    """The safety step: the published control-barrier-function filter, or an overlap projection (docs/safety.md)."""

    filter: str = spec("cbf", choices=("cbf", "overlap"),
                        doc="cbf: each robot's velocity projected onto its barrier constraints, as the "
                            "published simulation; overlap: move freely, then push overlapping pairs apart")
    gain: float = spec(0.5, ge=0, doc="cbf: barrier gain g (pairs g^2 h, the arena g h)")
    speed_term: float = spec(0.5, ge=0, doc="cbf: the pair barrier is d^2 - (2 r)^2 - speed_term v_max d, s")
    order: str = spec("index", choices=("index", "simultaneous"),
                       doc="cbf: robots filtered in index order, each seeing those before it moved; "
                           "or all against the step's start")
    aim: float = spec(1.0, gt=0, doc="cbf: the filter minimises |u - aim u_d|^2 (the published code's "
                                      "linear term aims at 2)")
    max_iterations: int = spec(200, ge=1, doc="overlap: bound on projection sweeps per step")
    tolerance: float = spec(1e-3, gt=0, doc="overlap: largest overlap left after projection, m")
    index: str = spec("auto", choices=("auto", "grid", "brute"),
                       doc="how neighbours and sources are found: a spatial grid or a scan of all "
                           "(identical runs; the scan costs O(N^2)); auto: the scan for tiny swarms")


@dataclass(frozen=True)
class Timing:
    """Where in a step things happen, when colony_abm's and the published simulation's order differ.

    The defaults are the published simulation's (see docs/safety.md for what each changes).
    """

    redecision: str = spec("step_start", choices=("step_start", "after_delivery"),
                            doc="the theta and n a delivering robot re-decides with: those broadcast at "
                                "the step's start, or those after its own delivery")
    delivery: str = spec("next_step", choices=("next_step", "on_entry"),
                          doc="a returning robot delivers in the step after it enters the nest (making "
                              "that step's move home first), or as it enters")
    draft_moves: str = spec("next_step", choices=("next_step", "same_step"),
                             doc="a drafted robot starts moving in the next step, or in the step it is drafted")


@dataclass(frozen=True)
class Recruitment:
    """The human takes ``count`` robots away at ``time``, chosen by ``choice``."""

    time: float = spec(900.0, ge=0, doc="when, s")
    count: int = spec(6, ge=0, doc="how many robots")
    choice: str = spec("random", choices=RECRUIT_CHOICES, doc="which robots")
    ids: list[int] = spec([], doc="robot indices (0-based) for choice = 'ids'")


@dataclass(frozen=True)
class Human:
    """The human colonist's recruitment events."""

    recruitments: list[Recruitment] = spec([], doc="list of [[human.recruitments]] tables (after the horizon: "
                                                  "never)")


@dataclass(frozen=True)
class Recording:
    """What a run keeps besides its summary."""

    timeseries: bool = spec(True, doc="keep one row per step")
    every: int = spec(1, ge=1, doc="keep every k-th timeseries row (and the last); events are all kept")
    snapshots: list[float] = spec([800.0, 901.0], doc="times of arena snapshots, s (after the end: not taken)")


@dataclass(frozen=True)
class Slips:
    """Switches that reproduce the published simulation's slips (all off in ``paper``)."""

    polar_heading: bool = spec(False, doc="head for a fresh walk point along its polar angle")
    double_count: bool = spec(False, doc="post-delivery decision counts the robot itself")
    removed_as_obstacles: bool = spec(False, doc="recruited robots stay as static obstacles")
    log_of_negative: bool = spec(False, doc="real part of log of a negative number past c_a - kappa")


ENGINE_KINDS = ("compiled", "agents")


@dataclass(frozen=True)
class Engine:
    """Which code takes the steps: the compiled kernel, or the Mesa agents' own ``Robot.step`` (the same run)."""

    kind: str = spec("compiled", choices=ENGINE_KINDS,
                      doc="compiled: the Numba kernel takes the steps between events (fast); agents: every "
                          "robot's plain-Python Robot.step, the model to read (identical tables, slower; one "
                          "task, broadcast information)")


TASK_KINDS = ("forage", "survey")


@dataclass(frozen=True)
class Survey:
    """The survey task: the arena in square cells whose coverage decays and is restored by patrolling robots."""

    cell: float = spec(10.0, gt=0, doc="side of a square cell, m (cells whose centre lies inside the arena, "
                                        "outside the nest)")
    decay: float = spec(0.003, ge=0, doc="coverage a cell loses per second (down to 0)")
    initial: float = spec(1.0, ge=0, le=1, doc="every cell's coverage at t = 0")
    floor: float = spec(0.2, ge=0, le=1, doc="the colony fails when the mean coverage falls below it")
    search_radius: float = spec(15.0, gt=0, doc="a surveyor heads for the least-covered cell whose centre is "
                                                 "this near, m")
    patrol: int = spec(3, ge=1, doc="cells a surveyor restores before it may stop (the hysteresis)")
    release: float = spec(0.9, ge=0, le=1, doc="a surveyor stops once every cell near it has at least this "
                                                "coverage (and it has patrolled)")


@dataclass(frozen=True)
class Tasks:
    """The tasks the colony must keep up (docs/tasks.md, Simulating several tasks)."""

    names: list[str] = spec(["forage"], doc="the colony's tasks, the energy store ('forage') first; "
                                       "with more than one, the mechanism must be a multi-task one")
    survey: Survey = field(default_factory=Survey)


@dataclass(frozen=True)
class Scenario:
    """Every quantity of the colony maintenance model."""

    name: str = "custom"
    arena: Arena = field(default_factory=Arena)
    robots: Robots = field(default_factory=Robots)
    sources: Sources = field(default_factory=Sources)
    energy: Energy = field(default_factory=Energy)
    time: Time = field(default_factory=Time)
    mechanism: Mechanism = field(default_factory=Mechanism)
    observation: Observation = field(default_factory=Observation)
    information: Information = field(default_factory=Information)
    safety: Safety = field(default_factory=Safety)
    timing: Timing = field(default_factory=Timing)
    human: Human = field(default_factory=Human)
    recording: Recording = field(default_factory=Recording)
    slips: Slips = field(default_factory=Slips)
    tasks: Tasks = field(default_factory=Tasks)
    engine: Engine = field(default_factory=Engine)

    @property
    def source_inner_radius(self) -> float:
        """The resolved inner radius of the source annulus (2 h when not given)."""
        r = self.sources.inner_radius
        return 2.0 * self.robots.sensing_horizon if r < 0 else r

    @property
    def survey_cells(self) -> int:
        """How many cells the survey task's grid has (see :mod:`colony_abm.config.geometry`)."""
        return geometry.cell_centres(self.tasks.survey.cell, self.arena.radius - self.robots.radius,
                                   self.arena.nest_radius).size

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain data (TOML- and JSON-ready)."""
        return dataclasses.asdict(self)

    def replace(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new scenario with dotted-key overrides applied and validated."""
        data = self.to_dict()
        name = overrides.get("mechanism.name", data["mechanism"]["name"])
        if name != data["mechanism"]["name"]:
            data["mechanism"]["params"] = {}  # another mechanism: start from its own defaults
        for key, value in overrides.items():
            set_dotted(data, key, value, _is_open_table)
        return from_mapping(data)


# ---------------------------------------------------------------- building


def from_mapping(data: Mapping[str, Any]) -> Scenario:
    """Build and validate a scenario from plain data; raise ScenarioError on bad input."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"scenario: must be a table, got {type(data).__name__}")
    scenario = build_section(Scenario, data, "")
    _check_whole(scenario)
    return scenario


def _check_name(name: Any) -> None:
    """A scenario's name names output folders: one plain path component."""
    if not isinstance(name, str):
        raise ScenarioError(f"name: must be a string, got {kind_of(name)} {name!r}")
    bad = not name or name in (".", "..") or len(name) > 100 or any(
        c in name for c in "/\\\0") or not name.isprintable()
    if bad:
        raise ScenarioError(f"name: must be one path component (no / or \\, not . or .., at most 100 "
                            f"printable characters), got {name!r}")



def _check_whole(s: Scenario) -> None:
    """Rules that tie several fields together."""
    _check_name(s.name)
    limits.check_run_size(s.time.steps, s.robots.count)
    _check_memory(s)
    limits.SNAPSHOTS.check("recording.snapshots", len(s.recording.snapshots))
    if s.arena.nest_radius >= s.arena.radius:
        raise ScenarioError(
            f"arena.nest_radius: must be < arena.radius ({s.arena.radius}), got {s.arena.nest_radius}")
    if s.robots.radius * 2 >= s.arena.radius:
        raise ScenarioError(f"robots.radius: too large for the arena, got {s.robots.radius}")
    room = geometry.capacity(s.arena.nest_radius, s.robots.radius)
    if s.robots.count > room:
        raise ScenarioError(
            f"robots.count: {s.robots.count} robots do not fit in the nest of radius "
            f"{s.arena.nest_radius} (at most {room}, 4 r apart)")
    inner = s.source_inner_radius
    if inner >= s.arena.radius:
        raise ScenarioError(
            f"sources.inner_radius: must be < arena.radius ({s.arena.radius}), got {inner}")
    if s.energy.initial > s.energy.capacity:
        raise ScenarioError(
            f"energy.initial: must be <= energy.capacity ({s.energy.capacity}), got {s.energy.initial}")
    _check_recruitments(s)
    _check_per_robot(s)
    _check_information(s)
    _check_engine(s)
    for i, t in enumerate(s.recording.snapshots):
        where = f"recording.snapshots[{i}]"
        if check_type(where, t, float) < 0:
            raise ScenarioError(f"{where}: must be >= 0, got {t}")
    _check_mechanism(s)


def _check_memory(s: Scenario) -> None:
    """The run's estimated memory (robots, rows, messages in flight, listed neighbours, survey cells), before
    anything is allocated (:func:`colony_abm.runtime.limits.run_memory`)."""
    info = s.information
    latency_steps = math.ceil(info.latency / s.time.dt - 1e-9) if info.model != "broadcast" else 0
    degree = info.neighbours if info.model == "local" and info.graph == "nearest" else 0
    side = 2 * math.ceil((s.arena.radius - s.robots.radius) / s.tasks.survey.cell) if "survey" in s.tasks.names else 0
    limits.check_run_memory(limits.run_memory(s.robots.count, s.time.steps, max(latency_steps, 0), degree, side))


def _check_recruitments(s: Scenario) -> None:
    events = s.human.recruitments
    remaining = s.robots.count
    for index, ev in sorted(enumerate(events), key=lambda item: item[1].time):
        where = f"human.recruitments[{index}]"
        if ev.choice == "ids":
            ids = [check_type(f"{where}.ids", x, int) for x in ev.ids]
            bad = [x for x in ids if not 0 <= x < s.robots.count]
            if bad:
                raise ScenarioError(
                    f"{where}.ids: robot ids must lie in 0..{s.robots.count - 1}, got {bad[0]}")
            if len(set(ids)) != len(ids):
                raise ScenarioError(f"{where}.ids: robot ids must be distinct")
            if ev.count != len(ids):
                raise ScenarioError(
                    f"{where}.count: must equal the number of ids ({len(ids)}), got {ev.count}")
        elif ev.ids:
            raise ScenarioError(f"{where}.ids: only allowed with choice = 'ids'")
        if ev.count > remaining:
            raise ScenarioError(
                f"{where}.count: recruits {ev.count} robots but only {remaining} of "
                f"robots.count = {s.robots.count} remain")
        remaining -= ev.count


def _check_per_robot(s: Scenario) -> None:
    n = s.robots.count
    for key in ("costs", "speeds"):
        values = getattr(s.robots, key)
        if not values:
            continue
        if len(values) != n:
            raise ScenarioError(f"robots.{key}: needs one value per robot ({n}), got {len(values)}")
        for i, v in enumerate(values):
            v = check_type(f"robots.{key}[{i}]", v, float)
            if key == "speeds" and not v > 0:
                raise ScenarioError(f"robots.speeds[{i}]: must be > 0, got {v}")
    if s.robots.speed_spread >= s.robots.max_speed:
        raise ScenarioError(f"robots.speed_spread: must be < robots.max_speed ({s.robots.max_speed}), "
                            f"got {s.robots.speed_spread}")


def _check_information(s: Scenario) -> None:
    """A given graph's edges: pairs of distinct robot indices."""
    info, n = s.information, s.robots.count
    if info.edges and info.graph != "given":
        raise ScenarioError("information.edges: only allowed with graph = 'given'")
    for index, edge in enumerate(info.edges):
        where = f"information.edges[{index}]"
        pair = check_type(where, edge, list[int])
        if len(pair) != 2 or pair[0] == pair[1]:
            raise ScenarioError(f"{where}: must be a pair [i, j] of two different robots, got {edge!r}")
        bad = [x for x in pair if not 0 <= x < n]
        if bad:
            raise ScenarioError(f"{where}: robot ids must lie in 0..{n - 1}, got {bad[0]}")


def _check_engine(s: Scenario) -> None:
    """The agents engine runs one task on the broadcast signals (colony_abm.core.agents.engine)."""
    if s.engine.kind != "agents":
        return
    if len(s.tasks.names) > 1:
        raise ScenarioError(f"engine.kind: 'agents' runs a colony of one task (forage), got tasks.names = "
                            f"{s.tasks.names!r}; use engine.kind = 'compiled'")
    if s.information.model != "broadcast":
        raise ScenarioError(f"engine.kind: 'agents' decides on the broadcast signals, got information.model = "
                            f"{s.information.model!r}; use engine.kind = 'compiled'")


def _check_mechanism(s: Scenario) -> None:
    _check_tasks(s)
    build_mechanism(s)


def _check_tasks(s: Scenario) -> None:
    """Known, distinct task kinds, the energy store first; a mechanism that decides as many tasks."""
    names = s.tasks.names
    for i, name in enumerate(names):
        where = f"tasks.names[{i}]"
        if check_type(where, name, str) not in TASK_KINDS:
            raise ScenarioError(f"{where}: must be one of {', '.join(TASK_KINDS)}, got {name!r}")
        if name in names[:i]:
            raise ScenarioError(f"{where}: task names must be distinct, {name!r} is used twice")
    if not names or names[0] != "forage":
        raise ScenarioError(f"tasks.names: must start with 'forage' (the energy store is always a task), "
                            f"got {names!r}")
    multi = s.mechanism.name in registry.task_names()
    if len(names) > 1 and not multi:
        raise ScenarioError(
            f"mechanism.name: {s.mechanism.name!r} decides one task; a colony of {len(names)} tasks "
            f"({', '.join(names)}) needs a multi-task mechanism ({', '.join(registry.task_names())})")
    if len(names) == 1 and multi:
        raise ScenarioError(f"mechanism.name: {s.mechanism.name!r} decides several tasks; the colony has one "
                            f"(set tasks.names, e.g. [\"forage\", \"survey\"])")
    if len(names) > 1 and s.information.model != "broadcast":
        raise ScenarioError(f"information.model: a colony of several tasks decides on the broadcast signals "
                            f"(the beliefs of several tasks are not built yet), got {s.information.model!r}")
    if "survey" in names and s.survey_cells < 1:
        raise ScenarioError(f"tasks.survey.cell: no cell of side {s.tasks.survey.cell} has its centre "
                            f"inside the arena and outside the nest")


def build_mechanism(s: Scenario) -> MechanismType:
    """The scenario's mechanism instance (built once per mechanism, parameters and slips: see the registry).

    A colony of several tasks gets a multi-task mechanism whose tasks are the colony's, in order.
    """
    if len(s.tasks.names) == 1:
        return registry.build(s.mechanism.name, s.mechanism.params, **_switches(s))
    mechanism = registry.build_tasks(s.mechanism.name, s.mechanism.params)
    if list(mechanism.task_names) != list(s.tasks.names):
        raise ScenarioError(f"mechanism.params.tasks: the mechanism's tasks ({', '.join(mechanism.task_names)}) "
                            f"must be the colony's tasks.names ({', '.join(s.tasks.names)}), in order")
    return mechanism


def with_mechanism(s: Scenario, mechanism: MechanismType) -> Scenario:
    """``s`` with its mechanism section describing the instance ``mechanism`` (its class and parameters).

    A parameter a scenario cannot hold (a ``function`` given from Python) is not described.
    """
    defaults = {f.name: f.default for f in dataclasses.fields(mechanism)}
    aliases = getattr(mechanism, "aliases", {})
    params = {key: value for key, value in registry.settings(mechanism, leave_out=tuple(_switches(s))).items()
              if not _same(value, defaults[aliases.get(key, key)])}
    overrides: dict[str, Any] = {"mechanism.name": registry.spec_of(mechanism), "mechanism.params": params}
    if hasattr(mechanism, "log_of_negative"):
        overrides["slips.log_of_negative"] = mechanism.log_of_negative
    return s.replace(overrides)


def _same(value: Any, default: Any) -> bool:
    """Whether a parameter keeps its default (NaN keeps a NaN default)."""
    if default is dataclasses.MISSING:
        return False
    if isinstance(value, float) and isinstance(default, float) and math.isnan(value) and math.isnan(default):
        return True
    return bool(value == default)


def _switches(s: Scenario) -> dict[str, Any]:
    """The scenario settings a mechanism takes as fields when it declares them (the slips' own)."""
    return {"log_of_negative": s.slips.log_of_negative}


def recruitments(s: Scenario) -> list[Recruitment]:
    """The scenario's recruitment events as typed records, in time order."""
    return sorted(s.human.recruitments, key=lambda e: e.time)


def _is_open_table(parts: list[str]) -> bool:
    """Tables whose keys are not fixed by colony_abm (a mechanism's parameters)."""
    return parts[:2] == ["mechanism", "params"]
