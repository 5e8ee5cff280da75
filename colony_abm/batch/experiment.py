"""Experiments: a base scenario, factors, a design, replicates and a root seed.

An experiment file is TOML (see ``experiments/cascade.toml``)::

    name = "radius"             # optional; default: the file's stem
    scenario = "paper"          # a preset, or a scenario TOML path relative to this file
    seed = 7                    # the root seed (a non-negative integer)
    replicates = 20             # runs per design point

    [set]                       # fixed overrides for every run (factor names allowed)
    "time.horizon" = 600.0

    [design]
    kind = "grid"               # "grid", "lhs" or "sobol" (then count = N points),
                                # "saltelli" or "morris" (see sampling.py; levels = 4,
                                # outputs = ["failed", "min_system_energy", ...] to analyse)

    [factors]                   # factor name -> levels (see design.py and factors.py)
    "arena.radius" = [20.0, 30.0, 40.0]
    "recruit.count" = { from = 0, to = 11 }

    [output]
    timeseries = "none"         # "none", "all", or "decimated" with every = K steps

    common_random_numbers = ["mechanism", "tuning"]   # factors left out of the seed

    [regimes.unreachable]       # levels of a factor `regime` (see regimes.py)
    "mechanism.params.kappa" = 0.0

    [calibration]               # for a factor `tuning` (see calibration.py)
    reference = "negative_feedback"
    seeds = 16

``common_random_numbers`` names factors that do not enter a run's seed
(see seeds.py): runs differing only in them share layouts and draws.
Without it every factor enters the seed, as before.

Loading checks everything before any run starts: the file's keys go through
the validation engine (:class:`ExperimentFile`, :mod:`colony_abm.fields`),
and every design point is turned into a scenario through the scenario's
validation, so an unknown key or factor, a bad value or an unknown mechanism is
one line naming it. Batch runs take no arena snapshots (``recording.snapshots``
is emptied).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from colony_abm.batch import calibration, design, factors, outputs, regimes, sampling, seeds, viability
from colony_abm.config import Scenario, load, shipped
from colony_abm.errors import ScenarioError
from colony_abm.fields import build_section, spec
from colony_abm.runtime import limits, safe_io

TIMESERIES = ("none", "all", "decimated")
DEFAULT_OUTPUTS = (outputs.FAILED, "min_system_energy", "forage_robot_seconds", "mean_n_active")


@dataclass(frozen=True)
class Run:
    """One run of an experiment: its position, key, factor values, replicate and seed."""

    index: int
    key: str
    factors: dict[str, Any]
    replicate: int
    seed: int


@dataclass(frozen=True)
class Output:
    """What a run keeps besides its summary row: no timeseries, all of it, or every k-th step."""

    timeseries: str = spec("none", choices=TIMESERIES, doc="none, all, or decimated (every k-th step)")
    every: int = spec(1, ge=1, doc="decimated: keep every k-th step (and the last)")

    def keeps_timeseries(self) -> bool:
        """Whether runs return timeseries rows at all."""
        return self.timeseries != "none"


@dataclass(frozen=True)
class ExperimentFile:
    """The keys of an experiment file (the module docstring shows one), each checked by its rule."""

    name: str = spec("experiment", doc="the experiment's name; default: the file's stem")
    scenario: Any = spec("paper", doc="a preset, a scenario TOML path relative to the file, or a table")
    seed: int = spec(0, ge=0, doc="the root seed")
    replicates: int = spec(1, ge=1, doc="runs per design point")
    set: dict = spec({}, doc="fixed overrides for every run (factor names allowed)")
    design: dict = spec({}, doc="kind and count (design.Design)")
    factors: dict = spec({}, doc="factor name -> levels (design.py, factors.py)")
    output: Output = field(default_factory=Output)
    common_random_numbers: list[str] = spec([], doc="factors left out of the seed (seeds.py)")
    regimes: dict = spec({}, doc="the levels of a factor regime (regimes.py)")
    calibration: dict = spec({}, doc="for a factor tuning (calibration.py)")
    viability: dict = spec({}, doc="for a factor tuning with the level viable (viability.py)")


@dataclass(frozen=True)
class Experiment:
    """A validated experiment; ``runs()`` yields its runs lazily, in a fixed order."""

    name: str
    base: Scenario
    design_kind: str
    points: list[dict[str, Any]]
    replicates: int
    seed: int
    output: Output = field(default_factory=Output)
    common: tuple[str, ...] = ()
    plan: regimes.Plan = field(default_factory=regimes.Plan)
    calibration: calibration.Settings | None = None
    sensitivity: sampling.Spec | None = None  # a saltelli or morris design: what regenerates its sample
    viability: viability.Settings | None = None

    def __len__(self) -> int:
        return design.count_runs(self.points, self.replicates)

    @property
    def factor_names(self) -> list[str]:
        """The factor names, in the order the file gives them."""
        return list(self.points[0]) if self.points else []

    def runs(self, skip: frozenset[str] | set[str] = frozenset()) -> Iterator[Run]:
        """Every run not in ``skip`` (a set of keys): point by point, replicate by replicate."""
        index = 0
        for point in self.points:
            for replicate in range(self.replicates):
                key = seeds.run_key(point, replicate)
                if key not in skip:
                    seed = seeds.run_seed(self.seed, seeds.seed_key(point, replicate, self.common))
                    yield Run(index, key, point, replicate, seed)
                index += 1

    def scenario(self, point: Mapping[str, Any]) -> Scenario:
        """The validated scenario of one design point."""
        return self.base.replace(self.plan.overrides(self.base, point))

    @property
    def needs_calibration(self) -> bool:
        """Whether some point is ``tuning = "calibrated"`` and the values are not known yet."""
        return self.plan.calibration is None and any(
            p.get(regimes.TUNING) == "calibrated" for p in self.points)

    @property
    def needs_viability(self) -> bool:
        """Whether some point is ``tuning = "viable"`` and the values are not known yet."""
        return self.plan.viability is None and any(p.get(regimes.TUNING) == viability.TUNING for p in self.points)

    def with_viability(self, values: Mapping[str, Any]) -> Experiment:
        """The experiment with its viability values known (from the manifest or a search)."""
        return dataclasses.replace(self, plan=dataclasses.replace(self.plan, viability=values))

    def with_calibration(self, values: Mapping[str, Any]) -> Experiment:
        """The experiment with its calibrated values known (from the manifest or a calibration)."""
        return dataclasses.replace(self, plan=dataclasses.replace(self.plan, calibration=values))

    def fingerprint(self) -> str:
        """A hash of everything that decides the results (to refuse resuming another experiment).

        The calibrated values are not in it (they are computed, and kept in the
        manifest); the calibration settings are. Settings an experiment does not
        use are left out, so the fingerprints of older stores do not change.
        """
        data = {"base": self.base.to_dict(), "points": self.points, "replicates": self.replicates,
                "seed": self.seed, "output": [self.output.timeseries, self.output.every]}
        if self.common:
            data["common_random_numbers"] = list(self.common)
        if self.plan.regimes:
            data["regimes"] = self.plan.regimes
        if self.calibration is not None:
            data["calibration"] = dataclasses.asdict(self.calibration)
        if self.viability is not None:
            data["viability"] = dataclasses.asdict(self.viability)
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=repr).encode()).hexdigest()


def load_experiment(source: str | Path | Mapping[str, Any] | Experiment,
                    base_dir: str | Path | None = None) -> Experiment:
    """An experiment from a TOML path, a shipped experiment's name (``cascade``) or a mapping;
    raise ScenarioError on bad input."""
    if isinstance(source, Experiment):
        return source
    if isinstance(source, Mapping):
        return _build(source, Path(base_dir or "."), "experiment")
    path = shipped.resolve("experiments", source, "experiment")
    data = safe_io.read_toml(path, "experiment")
    data.setdefault("name", path.stem)
    try:
        return _build(data, path.parent, str(path))
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def _build(data: Mapping[str, Any], base_dir: Path, where: str) -> Experiment:
    given: ExperimentFile = build_section(ExperimentFile, {"name": where, **data}, "")
    chosen = design.from_table(given.design)
    _check_output(given.output, data.get("output", {}))
    base = _base(given.scenario, base_dir)
    fixed = given.set
    base = base.replace(factors.overrides(base, fixed)) if fixed else base
    base = base.replace({"recording.snapshots": []})
    factor_specs = _flatten(given.factors)
    both = sorted(set(fixed) & set(factor_specs))
    if both:
        raise ScenarioError(f"set.{both[0]}: also a factor; fix it in [set] or vary it in [factors], not both")
    options = {k: given.design[k] for k in ("levels",) if k in given.design}
    points = design.points(chosen, factor_specs, given.seed, options)
    limits.RUNS.check("runs (design points x replicates)", len(points) * given.replicates)
    plan = regimes.Plan(regimes.parse(given.regimes, factor_specs))
    regimes.check_levels(plan.regimes, _levels(points, regimes.REGIME), _levels(points, regimes.TUNING))
    common = _common(given.common_random_numbers, factor_specs)
    tuned = any(p.get(regimes.TUNING) == "calibrated" for p in points)
    settings = calibration.settings(given.calibration) if tuned else None
    if tuned:
        calibration.check_mechanisms(_levels(points, "mechanism") or [base.mechanism.name])
    if not tuned and "calibration" in data:
        raise ScenarioError("calibration: only with a factor tuning that has the level \"calibrated\"")
    viable = any(p.get(regimes.TUNING) == viability.TUNING for p in points)
    if viable:
        calibration.check_mechanisms(_levels(points, "mechanism") or [base.mechanism.name])
    elif "viability" in data:
        raise ScenarioError("viability: only with a factor tuning that has the level \"viable\"")
    experiment = Experiment(given.name, base, chosen.kind, points, given.replicates, given.seed, given.output,
                            common, plan, settings, viability=viability.settings(given.viability) if viable else None)
    _validate_points(experiment)
    return _with_sensitivity(experiment, given.design, factor_specs)


def _with_sensitivity(experiment: Experiment, spec: Mapping[str, Any], factor_specs: Mapping[str, Any]) -> Experiment:
    """A saltelli or morris experiment with its sampling spec and checked outputs."""
    kind = experiment.design_kind
    if kind not in sampling.KINDS:
        if "outputs" in spec:
            raise ScenarioError(f"design.outputs: only for a sensitivity design (saltelli or morris), got {kind!r}")
        return experiment
    events = len(experiment.scenario(experiment.points[0]).human.recruitments)
    names = sampling.outputs(list(spec.get("outputs", DEFAULT_OUTPUTS)), outputs.known(experiment.base, events))
    found = sampling.Spec(kind, spec["count"], tuple(factor_specs), experiment.seed,
                          spec.get("levels", sampling.DEFAULT_LEVELS), names)
    return dataclasses.replace(experiment, sensitivity=found)


def _levels(points: list[dict[str, Any]], name: str) -> list[Any]:
    """The distinct values factor ``name`` takes, in order (tables compared as JSON)."""
    seen = {json.dumps(p[name], sort_keys=True): p[name] for p in points if name in p}
    return list(seen.values())


def _common(value: list[str], factor_specs: Mapping[str, Any]) -> tuple[str, ...]:
    """The factors left out of the seed: factor names of the design."""
    for name in value:
        if name not in factor_specs:
            raise ScenarioError(f"common_random_numbers: {name!r} is not a factor of the design "
                                f"(factors: {', '.join(factor_specs) or 'none'})")
    return tuple(value)


def _base(source: Any, base_dir: Path) -> Scenario:
    if isinstance(source, Mapping | Scenario):
        return load(source)
    if not isinstance(source, str):
        raise ScenarioError(f"scenario: must be a preset name or a TOML path, got {source!r}")
    candidate = base_dir / source
    return load(candidate if source.endswith(".toml") and candidate.is_file() else source)


def _flatten(specs: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested factor tables (``[factors.arena] radius = [...]``) become dotted names."""
    out: dict[str, Any] = {}
    for name, given in specs.items():
        full = prefix + name
        if isinstance(given, Mapping) and not _is_leaf(given):
            out.update(_flatten(given, full + "."))
        else:
            out[full] = given
    return out


def _is_leaf(spec: Mapping[str, Any]) -> bool:
    return bool(set(spec) & {"from", "to", "low", "high"})


def _check_output(output: Output, table: Mapping[str, Any]) -> None:
    if "every" in table and output.timeseries != "decimated":
        raise ScenarioError("output.every: only with timeseries = \"decimated\"")


def _validate_points(experiment: Experiment) -> None:
    """Build every point's scenario, so a bad factor is reported before any run starts."""
    for point in experiment.points:
        try:
            experiment.scenario(point)
        except ScenarioError as exc:
            shown = ", ".join(f"{k} = {v!r}" for k, v in point.items())
            raise ScenarioError(f"factors: {exc} (at {shown})") from None
