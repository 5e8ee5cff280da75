"""A tuning file: which parameters to search, for which objective, on how many runs.

A tuning file is TOML::

    name = "lean"               # optional; default: the file's stem
    scenario = "paper"          # a preset, or a scenario TOML path relative to this file
    seed = 7                    # the root seed: the same seed gives the same trials
    replicates = 20             # runs per trial
    budget = 400                # runs of the search in all (trials = budget // replicates)
    confirm = 100               # optional: replicates on fresh seeds for the best and the reference

    [set]                       # fixed overrides (experiment factor names: recruit.count, ...)
    "recruit.count" = 6

    [parameters]                # searched: a range each (integer = true for whole numbers)
    "mechanism.params.lambda" = { low = 0.5, high = 8.0 }
    "mechanism.params.kappa" = { low = 0.0, high = 0.6 }

    [objective]
    minimize = "forage_robot_seconds"           # or maximize = "..."; an output (batch/outputs.py)
    constraints = [{ output = "survived", at_least = 0.95 }]   # or at_most

A trial's value of an output is its mean over the trial's replicates (for
``survived``: P(survive)). Common random numbers: replicate r of every trial
has the same seed (the seed key names the replicate only), so two trials
differ by their parameters, not their luck. Trial 0 is the *reference*: the
base scenario's own parameter values. Everything is checked before any run:
an unknown parameter or output, a range the base scenario refuses, a budget
smaller than two trials, more runs than
:data:`colony_abm.runtime.limits.RUNS` is one line naming the field.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from colony_abm.batch import design, factors, outputs, regimes, sampling
from colony_abm.batch.design import Interval
from colony_abm.config import Scenario, load
from colony_abm.errors import ScenarioError
from colony_abm.fields import REQUIRED, build_section, spec
from colony_abm.runtime import limits, safe_io

TRIAL = "trial"
ROLE = "role"  # "reference", "search", "confirm best", "confirm reference"


@dataclass(frozen=True)
class Range:
    """A searched parameter's range."""

    low: float
    high: float
    integer: bool = False

    def contains(self, value: Any) -> bool:
        return isinstance(value, int | float) and not isinstance(value, bool) and self.low <= value <= self.high


@dataclass(frozen=True)
class Constraint:
    """A trial's mean of ``output`` must be at least (or at most) ``bound``."""

    output: str
    bound: float
    at_least: bool = True

    def excess(self, value: float) -> float:
        """How far a trial's value is on the wrong side (<= 0: satisfied); Optuna's constraint value."""
        return self.bound - value if self.at_least else value - self.bound

    def text(self) -> str:
        return f"{outputs.label(self.output)} {'>=' if self.at_least else '<='} {self.bound:g}"


@dataclass(frozen=True)
class Tuning:
    """A validated tuning; it also serves as the experiment of its store (the record of trials)."""

    name: str
    base: Scenario
    parameters: dict[str, Range]
    objective: str
    minimize: bool
    constraints: tuple[Constraint, ...]
    replicates: int
    budget: int
    seed: int
    confirm: int = 0
    design_kind: str = "tune"
    common: tuple[str, ...] = ()
    plan: regimes.Plan = field(default_factory=regimes.Plan)
    sensitivity: sampling.Spec | None = None  # a tuning is no sensitivity design

    @property
    def trials(self) -> int:
        """Trials of the search (the reference included)."""
        return self.budget // self.replicates

    @property
    def factor_names(self) -> list[str]:
        """The searched parameters (each run's row also names its ``trial`` and ``role``)."""
        return list(self.parameters)

    def __len__(self) -> int:
        return self.trials * self.replicates + (2 * self.confirm if self.confirm else 0)

    def reference(self) -> dict[str, Any]:
        """The base scenario's values of the searched parameters."""
        return {name: _value(self.base, name) for name in self.parameters}

    def to_dict(self) -> dict[str, Any]:
        """The tuning's settings (for the store's manifest; the report reads them)."""
        return {"parameters": {n: vars(r) for n, r in self.parameters.items()}, "objective": self.objective,
                "minimize": self.minimize, "constraints": [vars(c) for c in self.constraints],
                "replicates": self.replicates, "budget": self.budget, "confirm": self.confirm,
                "reference": self.reference()}

    def fingerprint(self) -> str:
        """What decides the trials (the budget is not in it: a resume may extend the search)."""
        data = {"base": self.base.to_dict(), "settings": {**self.to_dict(), "budget": None, "confirm": None},
                "seed": self.seed}
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=repr).encode()).hexdigest()


def load_tuning(source: str | Path | Mapping[str, Any], base_dir: str | Path | None = None) -> Tuning:
    """A tuning from a TOML path or a mapping; raise ScenarioError (one line) on bad input."""
    if isinstance(source, Mapping):
        return _build(source, Path(base_dir or "."))
    path = Path(source)
    data = safe_io.read_toml(path, "tuning")
    data.setdefault("name", path.stem)
    try:
        return _build(data, path.parent)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


@dataclass(frozen=True)
class Bound:
    """A constraint's table: ``{output = "...", at_least = X}`` or ``at_most = X``."""

    output: str = spec(REQUIRED, doc="a summary output (batch/outputs.py)")
    at_least: float = spec(math.nan, doc="the trials' mean must be at least this")
    at_most: float = spec(math.nan, doc="the trials' mean must be at most this")


@dataclass(frozen=True)
class Objective:
    """The ``[objective]`` table: one output to minimize or maximize, and constraints on others."""

    minimize: str = spec("", doc="the output whose trial mean is minimized")
    maximize: str = spec("", doc="the output whose trial mean is maximized")
    constraints: list[Bound] = spec([], doc="bounds on other outputs' trial means")


@dataclass(frozen=True)
class TuningFile:
    """A tuning file's top level, as written (defaults as the module docstring gives them)."""

    objective: Objective = spec(REQUIRED, doc="minimize or maximize an output, with constraints")
    name: str = spec("tuning", doc="the tuning's name; default: the file's stem")
    scenario: str = spec("paper", doc="a preset, or a scenario TOML path relative to this file")
    seed: int = spec(0, ge=0, doc="the root seed: the same seed gives the same trials")
    replicates: int = spec(10, ge=1, doc="runs per trial")
    budget: int = spec(0, ge=0, doc="runs of the search in all; default 20 x replicates")
    confirm: int = spec(0, ge=0, doc="replicates on fresh seeds for the best and the reference")
    fixed: dict = spec({}, key="set", doc="fixed overrides, by experiment factor name")
    parameters: dict[str, Interval] = spec({}, doc="the searched ranges, {low, high} (integer = true)")


def _build(data: Mapping[str, Any], base_dir: Path) -> Tuning:
    top: TuningFile = build_section(TuningFile, data, "")
    budget = top.budget if "budget" in data else 20 * top.replicates
    if budget < 2 * top.replicates:
        raise ScenarioError(f"budget: must be an integer >= {2 * top.replicates} (two trials), got {budget}")
    limits.RUNS.check("runs (budget + 2 x confirm)", budget + 2 * top.confirm)
    candidate = base_dir / top.scenario
    base = load(candidate if top.scenario.endswith(".toml") and candidate.is_file() else top.scenario)
    base = base.replace(factors.overrides(base, top.fixed)) if top.fixed else base
    base = base.replace({"recording.snapshots": [], "recording.timeseries": False})
    parameters = _parameters(base, top.parameters)
    objective, minimize, constraints = _objective(base, top.objective)
    tuning = Tuning(top.name, base, parameters, objective, minimize, constraints, top.replicates, budget,
                    top.seed, top.confirm, common=(TRIAL, ROLE, *parameters))
    _value_all(tuning)
    return tuning


def _parameters(base: Scenario, ranges: Mapping[str, Interval]) -> dict[str, Range]:
    if not ranges:
        raise ScenarioError("parameters: name at least one parameter to search, e.g. "
                            "\"mechanism.params.lambda\" = { low = 0.5, high = 8.0 }")
    out = {}
    for name, given in ranges.items():
        where = f"parameters.{name}"
        checked = design.checked_interval(where, given)
        out[name] = Range(checked.low, checked.high, checked.integer)
        for value in (checked.low, checked.high):
            _scenario(base, {name: value}, where)
    return out


def _scenario(base: Scenario, values: Mapping[str, Any], where: str) -> Scenario:
    try:
        return base.replace(factors.overrides(base, values))
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _objective(base: Scenario, objective: Objective) -> tuple[str, bool, tuple[Constraint, ...]]:
    minimize = bool(objective.minimize)  # a name not given is "" (a given one is checked below)
    if minimize == bool(objective.maximize):
        raise ScenarioError("objective: give one of minimize = \"OUTPUT\" or maximize = \"OUTPUT\"")
    known = outputs.known(base)
    name = _output("objective." + ("minimize" if minimize else "maximize"),
                   objective.minimize if minimize else objective.maximize, known)
    constraints = []
    for i, bound in enumerate(objective.constraints):
        where = f"objective.constraints[{i}]"
        at_least = not math.isnan(bound.at_least)  # a bound not given is NaN (a given one is finite)
        if at_least == (not math.isnan(bound.at_most)):
            raise ScenarioError(f"{where}: give one of at_least = X or at_most = X")
        constraints.append(Constraint(_output(f"{where}.output", bound.output, known),
                                      bound.at_least if at_least else bound.at_most, at_least))
    return name, minimize, tuple(constraints)


def _output(where: str, name: Any, known: tuple[str, ...]) -> str:
    if name not in known:
        raise ScenarioError(f"{where}: unknown output {name!r} (known: {', '.join(known)})")
    return str(name)


def _value(base: Scenario, name: str) -> Any:
    """The base scenario's value of a dotted key (``recruit.*`` from its single recruitment)."""
    if name.startswith(factors.RECRUIT_PREFIX):
        events = base.human.recruitments
        return getattr(events[0], name.removeprefix(factors.RECRUIT_PREFIX)) if events else None
    value: Any = base.to_dict()
    for part in name.split("."):
        value = value.get(part) if isinstance(value, Mapping) else None
    return value


def _value_all(tuning: Tuning) -> None:
    """The reference's values must exist (a parameter the base scenario has)."""
    for name, value in tuning.reference().items():
        if value is None:
            raise ScenarioError(f"parameters.{name}: the base scenario has no value for it (set it in [set] "
                                f"or the scenario)")
