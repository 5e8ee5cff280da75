"""Factor names: scenario keys, plus two shorthands for values that are not plain fields.

A factor (or a fixed ``[set]`` value of an experiment) is named by any dotted
scenario key (``arena.radius``, ``robots.count``, ``mechanism.params.lambda``,
``human.recruitments``), or by one of these shorthands:

- ``recruit.count``, ``recruit.choice``, ``recruit.time``, ``recruit.ids``:
  the fields of a *single* recruitment event. They start from the base
  scenario's one recruitment (or, if it has none, from the defaults: t = 900 s,
  6 robots, random) and replace ``human.recruitments`` with that one event.
  ``recruit.count = 0`` is a recruitment that takes no one, so every run of an
  experiment has the same ``recruitment0_*`` summary columns.
- ``mechanism``: a level is a mechanism name, which runs that mechanism with
  its own default parameters, or a table ``{name = "...", params = {...}}``.

Values are checked by the scenario's own validation (``Scenario.replace``), so
a bad name or value is reported with the scenario's one-line message.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from colony_abm.config import Recruitment, Scenario
from colony_abm.errors import ScenarioError

RECRUIT_PREFIX = "recruit."
RECRUIT_FIELDS = tuple(f.name for f in dataclasses.fields(Recruitment))
MECHANISM = "mechanism"


def overrides(base: Scenario, values: Mapping[str, Any]) -> dict[str, Any]:
    """Scenario overrides (dotted keys) for factor or ``[set]`` values."""
    out: dict[str, Any] = {}
    event: dict[str, Any] = {}
    for name, value in values.items():
        if name.startswith(RECRUIT_PREFIX):
            event[_recruit_field(name)] = value
        elif name == MECHANISM:
            out.update(_mechanism(value))
        else:
            out[name] = value
    if event:
        out["human.recruitments"] = [_recruitment(base, event)]
    return out


def _recruit_field(name: str) -> str:
    field = name.removeprefix(RECRUIT_PREFIX)
    if field not in RECRUIT_FIELDS:
        known = ", ".join(RECRUIT_PREFIX + f for f in RECRUIT_FIELDS)
        raise ScenarioError(f"{name}: unknown key (known: {known})")
    return field


def _recruitment(base: Scenario, event: Mapping[str, Any]) -> dict[str, Any]:
    existing = base.human.recruitments
    if len(existing) > 1:
        raise ScenarioError(
            f"recruit.{next(iter(event))}: builds a single recruitment, but the base scenario has "
            f"{len(existing)}; vary human.recruitments instead")
    start = dataclasses.asdict(existing[0] if existing else Recruitment())
    start.update(event)
    return start


def _mechanism(value: Any) -> dict[str, Any]:
    if isinstance(value, str):
        return {"mechanism.name": value, "mechanism.params": {}}
    if isinstance(value, Mapping) and set(value) <= {"name", "params"} and "name" in value:
        return {"mechanism.name": value["name"], "mechanism.params": dict(value.get("params", {}))}
    raise ScenarioError(f"mechanism: a level must be a name or a table {{name, params}}, got {value!r}")
