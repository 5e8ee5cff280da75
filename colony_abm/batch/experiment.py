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

Loading checks everything before any run starts: every design point is
turned into a scenario through the scenario's validation, so an unknown
factor, a bad value or an unknown mechanism is one line naming it. Batch runs
take no arena snapshots (``recording.snapshots`` is emptied).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from colony_abm.batch import calibration, design, factors, outputs, regimes, sampling, seeds
from colony_abm.config import Scenario, load, shipped
from colony_abm.errors import ScenarioError
from colony_abm.runtime import limits, safe_io

TOP_KEYS = ("name", "scenario", "seed", "replicates", "set", "design", "factors", "output",
            "common_random_numbers", "regimes", "calibration")
TIMESERIES = ("none", "all", "decimated")
DESIGN_KEYS = ("kind", "count", "levels", "outputs")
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

    timeseries: str = "none"
    every: int = 1

    def keeps_timeseries(self) -> bool:
        """Whether runs return timeseries rows at all."""
        return self.timeseries != "none"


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
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise ScenarioError(f"{unknown[0]}: unknown key (known: {', '.join(TOP_KEYS)})")
    root_seed = _natural("seed", data.get("seed", 0), allow_zero=True)
    replicates = _natural("replicates", data.get("replicates", 1), allow_zero=False)
    base = _base(data.get("scenario", "paper"), base_dir)
    fixed = _table("set", data.get("set", {}))
    base = base.replace(factors.overrides(base, fixed)) if fixed else base
    base = base.replace({"recording.snapshots": []})
    spec = _table("design", data.get("design", {}))
    bad = [k for k in spec if k not in DESIGN_KEYS]
    if bad:
        raise ScenarioError(f"design.{bad[0]}: unknown key (known: {', '.join(DESIGN_KEYS)})")
    factor_specs = _flatten(_table("factors", data.get("factors", {})))
    both = sorted(set(fixed) & set(factor_specs))
    if both:
        raise ScenarioError(f"set.{both[0]}: also a factor; fix it in [set] or vary it in [factors], not both")
    options = {k: spec[k] for k in ("levels",) if k in spec}
    points = design.points(spec.get("kind", "grid"), factor_specs, spec.get("count"), root_seed, options)
    limits.RUNS.check("runs (design points x replicates)", len(points) * replicates)
    plan = regimes.Plan(regimes.parse(data.get("regimes", {}), factor_specs))
    regimes.check_levels(plan.regimes, _levels(points, regimes.REGIME), _levels(points, regimes.TUNING))
    common = _common(data.get("common_random_numbers", []), factor_specs)
    tuned = any(p.get(regimes.TUNING) == "calibrated" for p in points)
    settings = calibration.settings(_table("calibration", data.get("calibration", {}))) if tuned else None
    if tuned:
        calibration.check_mechanisms(_levels(points, "mechanism") or [base.mechanism.name])
    if not tuned and "calibration" in data:
        raise ScenarioError("calibration: only with a factor tuning that has the level \"calibrated\"")
    experiment = Experiment(str(data.get("name", where)), base, spec.get("kind", "grid"), points,
                            replicates, root_seed, _output(_table("output", data.get("output", {}))),
                            common, plan, settings)
    _validate_points(experiment)
    return _with_sensitivity(experiment, spec, factor_specs)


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


def _common(value: Any, factor_specs: Mapping[str, Any]) -> tuple[str, ...]:
    """The factors left out of the seed: a list of factor names of the design."""
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"common_random_numbers: must be a list of factor names, got {value!r}")
    for name in value:
        if name not in factor_specs:
            raise ScenarioError(f"common_random_numbers: {name!r} is not a factor of the design "
                                f"(factors: {', '.join(factor_specs) or 'none'})")
    return tuple(value)


def _natural(name: str, value: Any, allow_zero: bool) -> int:
    low = 0 if allow_zero else 1
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        kind = "a non-negative" if allow_zero else "a positive"
        raise ScenarioError(f"{name}: must be {kind} integer, got {value!r}")
    return value


def _table(name: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{name}: must be a table, got {value!r}")
    return dict(value)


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
    for name, spec in specs.items():
        full = prefix + name
        if isinstance(spec, Mapping) and not _is_leaf(spec):
            out.update(_flatten(spec, full + "."))
        else:
            out[full] = spec
    return out


def _is_leaf(spec: Mapping[str, Any]) -> bool:
    return bool(set(spec) & {"from", "to", "low", "high"})


def _output(spec: Mapping[str, Any]) -> Output:
    bad = [k for k in spec if k not in ("timeseries", "every")]
    if bad:
        raise ScenarioError(f"output.{bad[0]}: unknown key (known: timeseries, every)")
    kind = spec.get("timeseries", "none")
    if kind not in TIMESERIES:
        raise ScenarioError(f"output.timeseries: must be one of {', '.join(TIMESERIES)}, got {kind!r}")
    every = _natural("output.every", spec.get("every", 1), allow_zero=False)
    if "every" in spec and kind != "decimated":
        raise ScenarioError("output.every: only with timeseries = \"decimated\"")
    return Output(kind, every)


def _validate_points(experiment: Experiment) -> None:
    """Build every point's scenario, so a bad factor is reported before any run starts."""
    for point in experiment.points:
        try:
            experiment.scenario(point)
        except ScenarioError as exc:
            shown = ", ".join(f"{k} = {v!r}" for k, v in point.items())
            raise ScenarioError(f"factors: {exc} (at {shown})") from None
