"""Regimes and tuning: two factors whose levels are named sets of overrides.

``regime``: its levels are names declared in the experiment file, each a
table of overrides (factor or scenario keys)::

    [regimes.paper]                          # no overrides: the base scenario
    [regimes.unreachable]
    "mechanism.params.kappa" = 0.0           # c_a - kappa = 1: forage dominance out of reach

The rule for mechanism parameters: a ``mechanism.params.X`` override applies
to each mechanism that declares parameter X and is skipped for the others
(response_threshold has no kappa, so ``kappa = 0`` leaves it as it is). A
regime's override wins over the mechanism level's own ``params``. Which
mechanisms each override reached is written to the store's manifest
(``regimes``), so nothing is skipped silently. A regime may not set a key
that is also a factor of the design.

``tuning``: levels ``"default"`` (the mechanism's parameters as given) and
``"calibrated"`` (its calibration parameter set to the value found by
:mod:`colony_abm.batch.calibration` for the run's regime, read from the
store's manifest ``calibration``), and ``"viable"`` (the parameters found by
:mod:`colony_abm.batch.viability`: the least effort whose intact colony
survives, read from the manifest ``viability``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from colony_abm.batch import factors
from colony_abm.config import Scenario
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import registry

REGIME = "regime"
TUNING = "tuning"
TUNINGS = ("default", "calibrated", "viable")
NO_REGIME = "none"  # the calibration's regime name when the design has no regime factor
PARAMS = "mechanism.params."


@dataclass(frozen=True)
class Plan:
    """How a design point's ``regime`` and ``tuning`` become scenario overrides.

    ``calibration`` is None until the values are known (loading validates the
    calibrated points with the default parameters); then
    {regime: {mechanism: {"parameter", "value", ...}}}.
    """

    regimes: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    calibration: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None
    viability: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None

    def overrides(self, base: Scenario, point: Mapping[str, Any]) -> dict[str, Any]:
        """The scenario overrides of ``point`` (factors, then its regime, then its tuning)."""
        regime = point.get(REGIME)
        extra = self.regimes[regime] if regime is not None else {}
        plain = {k: v for k, v in point.items() if k not in (REGIME, TUNING)}
        others = {k: v for k, v in extra.items() if not k.startswith(PARAMS)}
        out = factors.overrides(base, {**others, **plain})
        name = out.get("mechanism.name", base.mechanism.name)
        params = dict(out.get("mechanism.params", base.mechanism.params))
        params.update(reached(extra, name))
        if point.get(TUNING, "default") == "calibrated" and self.calibration is not None:
            record = self._record(regime, name)
            params[record["parameter"]] = record["value"]
            params.update(record.get("params") or {})  # the reference, when it is its viable self
        if point.get(TUNING) == "viable" and self.viability is not None:
            params.update(self._tuned(self.viability, "viability", regime, name)["params"])
        if params != dict(base.mechanism.params) or name != base.mechanism.name:
            out["mechanism.name"], out["mechanism.params"] = name, params
        return out

    def _record(self, regime: str | None, mechanism: str) -> Mapping[str, Any]:
        if self.calibration is None:
            raise ScenarioError(f"tuning: {mechanism} is calibrated, but no calibration was run")
        return self._tuned(self.calibration, "calibrated", regime, mechanism)

    @staticmethod
    def _tuned(table: Mapping[str, Mapping[str, Mapping[str, Any]]], what: str, regime: str | None,
               mechanism: str) -> Mapping[str, Any]:
        key = NO_REGIME if regime is None else regime
        try:
            return table[key][mechanism]
        except KeyError:
            raise ScenarioError(f"tuning: no {what} value for {mechanism} in regime {key!r}") from None


def reached(overrides: Mapping[str, Any], mechanism: str) -> dict[str, Any]:
    """The ``mechanism.params.X`` overrides that mechanism ``mechanism`` declares, as params."""
    declared = set(registry.parameters(mechanism))
    params = {k.removeprefix(PARAMS): v for k, v in overrides.items() if k.startswith(PARAMS)}
    return {k: v for k, v in params.items() if k in declared}


def parse(table: Any, factor_names: Iterable[str]) -> dict[str, dict[str, Any]]:
    """The ``[regimes]`` table as {name: {dotted key: value}}; raise ScenarioError on bad input."""
    if not isinstance(table, Mapping):
        raise ScenarioError(f"regimes: must be a table of named tables, got {table!r}")
    names = set(factor_names)
    out: dict[str, dict[str, Any]] = {}
    for name, spec in table.items():
        if not isinstance(spec, Mapping):
            raise ScenarioError(f"regimes.{name}: must be a table of overrides, got {spec!r}")
        out[name] = _dotted(spec)
        clash = sorted(set(out[name]) & names)
        if clash:
            raise ScenarioError(f"regimes.{name}.{clash[0]}: is also a factor of the design")
        if any(k in (REGIME, TUNING) for k in out[name]):
            raise ScenarioError(f"regimes.{name}: may not set regime or tuning")
    return out


def check_levels(regimes: Mapping[str, Any], levels: Iterable[Any], tunings: Iterable[Any]) -> None:
    """Every ``regime`` level is a declared regime, every ``tuning`` level a known one."""
    for level in levels:
        if level not in regimes:
            known = ", ".join(regimes) or "none declared"
            raise ScenarioError(f"factors.regime: unknown regime {level!r} (declared in [regimes]: {known})")
    for level in tunings:
        if level not in TUNINGS:
            raise ScenarioError(f"factors.tuning: must be one of {', '.join(TUNINGS)}, got {level!r}")


def provenance(regimes: Mapping[str, Mapping[str, Any]], mechanisms: Iterable[str]) -> dict[str, Any]:
    """For the manifest: each regime's overrides and, for each mechanism override, who it reached."""
    mechanisms = list(dict.fromkeys(mechanisms))
    out: dict[str, Any] = {}
    for name, overrides in regimes.items():
        reach = {}
        for key in overrides:
            if key.startswith(PARAMS):
                hit = [m for m in mechanisms if key.removeprefix(PARAMS) in registry.parameters(m)]
                reach[key] = {"reached": hit, "skipped": [m for m in mechanisms if m not in hit]}
        out[name] = {"overrides": dict(overrides), "mechanism_params": reach}
    return out


def _dotted(spec: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in spec.items():
        if isinstance(value, Mapping):
            out.update(_dotted(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out
