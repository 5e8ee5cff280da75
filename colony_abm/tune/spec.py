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
smaller than two trials is one line naming the field.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from colony_abm.batch import factors, outputs, regimes, sampling
from colony_abm.config import Scenario, load
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

TOP_KEYS = ("name", "scenario", "seed", "replicates", "budget", "confirm", "set", "parameters", "objective")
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


def _build(data: Mapping[str, Any], base_dir: Path) -> Tuning:
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise ScenarioError(f"{unknown[0]}: unknown key (known: {', '.join(TOP_KEYS)})")
    seed = _integer("seed", data.get("seed", 0), 0)
    replicates = _integer("replicates", data.get("replicates", 10), 1)
    budget = _integer("budget", data.get("budget", 20 * replicates), 2 * replicates)
    confirm = _integer("confirm", data.get("confirm", 0), 0)
    source = data.get("scenario", "paper")
    if not isinstance(source, str):
        raise ScenarioError(f"scenario: must be a preset name or a TOML path, got {source!r}")
    candidate = base_dir / source
    base = load(candidate if source.endswith(".toml") and candidate.is_file() else source)
    fixed = _table("set", data.get("set", {}))
    base = base.replace(factors.overrides(base, fixed)) if fixed else base
    base = base.replace({"recording.snapshots": [], "recording.timeseries": False})
    parameters = _parameters(base, _table("parameters", data.get("parameters", {})))
    objective, minimize, constraints = _objective(base, _table("objective", data.get("objective", {})))
    tuning = Tuning(str(data.get("name", "tuning")), base, parameters, objective, minimize, constraints,
                    replicates, budget, seed, confirm, common=(TRIAL, ROLE, *parameters))
    _value_all(tuning)
    return tuning


def _integer(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ScenarioError(f"{name}: must be an integer >= {low}, got {value!r}")
    return value


def _table(name: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{name}: must be a table, got {value!r}")
    return dict(value)


def _parameters(base: Scenario, specs: Mapping[str, Any]) -> dict[str, Range]:
    if not specs:
        raise ScenarioError("parameters: name at least one parameter to search, e.g. "
                            "\"mechanism.params.lambda\" = { low = 0.5, high = 8.0 }")
    out = {}
    for name, spec in specs.items():
        where = f"parameters.{name}"
        if not isinstance(spec, Mapping) or set(spec) - {"low", "high", "integer"} or not {"low", "high"} <= set(spec):
            raise ScenarioError(f"{where}: must be {{low = A, high = B}} (optional integer = true), got {spec!r}")
        low, high, integer = spec["low"], spec["high"], spec.get("integer", False)
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in (low, high)) or not high > low:
            raise ScenarioError(f"{where}: low and high must be numbers with high > low, got {low!r}, {high!r}")
        if not isinstance(integer, bool) or (integer and not (isinstance(low, int) and isinstance(high, int))):
            raise ScenarioError(f"{where}.integer: true needs integer low and high")
        out[name] = Range(low, high, integer)
        for value in (low, high):
            _scenario(base, {name: value}, where)
    return out


def _scenario(base: Scenario, values: Mapping[str, Any], where: str) -> Scenario:
    try:
        return base.replace(factors.overrides(base, values))
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _objective(base: Scenario, spec: Mapping[str, Any]) -> tuple[str, bool, tuple[Constraint, ...]]:
    bad = [k for k in spec if k not in ("minimize", "maximize", "constraints")]
    if bad:
        raise ScenarioError(f"objective.{bad[0]}: unknown key (known: minimize, maximize, constraints)")
    if ("minimize" in spec) == ("maximize" in spec):
        raise ScenarioError("objective: give one of minimize = \"OUTPUT\" or maximize = \"OUTPUT\"")
    minimize = "minimize" in spec
    known = outputs.known(base)
    name = _output("objective." + ("minimize" if minimize else "maximize"), spec.get("minimize", spec.get("maximize")),
                   known)
    items = spec.get("constraints", [])
    if not isinstance(items, list):
        raise ScenarioError(f"objective.constraints: must be a list of tables, got {items!r}")
    constraints = []
    for i, item in enumerate(items):
        where = f"objective.constraints[{i}]"
        if not isinstance(item, Mapping) or set(item) - {"output", "at_least", "at_most"} or len(item) != 2:
            raise ScenarioError(f"{where}: must be {{output = \"...\", at_least = X}} (or at_most), got {item!r}")
        bound = item.get("at_least", item.get("at_most"))
        if isinstance(bound, bool) or not isinstance(bound, int | float):
            raise ScenarioError(f"{where}: the bound must be a number, got {bound!r}")
        constraints.append(Constraint(_output(f"{where}.output", item.get("output"), known), float(bound),
                                      "at_least" in item))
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
