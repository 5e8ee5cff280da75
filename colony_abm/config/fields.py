"""The field validation engine: frozen dataclasses built from plain data, every field checked.

A section is a frozen dataclass whose fields carry their own rules (:func:`spec`):
a range (``gt``, ``ge``, ``le``), a set of ``choices`` and a one-line ``doc``.
:func:`build_section` builds one from a mapping, rejecting unknown keys, wrong
types and out-of-range values with a :class:`~colony_abm.errors.ScenarioError`
whose one-line message names the field by its dotted path. A field typed
``list[Section]`` holds a list of sections, each built and checked the same way.
:func:`parse_override` and :func:`set_dotted` apply ``section.key=value`` strings,
whose values are TOML literals. Scenarios, experiments, recipes and mechanism
parameters all go through here.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import tomllib
import typing
from collections.abc import Callable, Mapping
from dataclasses import field
from typing import Any

from colony_abm.errors import ScenarioError
from colony_abm.runtime import limits


def spec(default: Any, *, gt: float | None = None, ge: float | None = None,
         le: float | None = None, choices: tuple[str, ...] | None = None,
         doc: str = "") -> Any:
    """A dataclass field carrying its own range rule and a one-line description."""
    meta = {"gt": gt, "ge": ge, "le": le, "choices": choices, "doc": doc}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def build_section(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    """Build dataclass ``cls`` from ``data``, naming bad fields as ``prefix + key``."""
    hints = _hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            where = f"{prefix}{key}"
            raise ScenarioError(f"{where}: unknown key (known here: {', '.join(known)})")
    values = {}
    for name, f in known.items():
        if name not in data:
            continue
        where = f"{prefix}{name}"
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            sub = data[name]
            if not isinstance(sub, Mapping):
                raise ScenarioError(f"{where}: must be a table, got {kind_of(sub)}")
            values[name] = build_section(typing.cast(type, hint), sub, where + ".")
        else:
            values[name] = check_value(where, data[name], hint, f.metadata)
    return cls(**values)


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved type hints of ``cls``, once per class (a mechanism is built every replicate)."""
    return typing.get_type_hints(cls)


def kind_of(value: Any) -> str:
    """The type name a message shows for a bad value."""
    return type(value).__name__


def check_value(where: str, value: Any, hint: Any, meta: Mapping[str, Any]) -> Any:
    value = check_type(where, value, hint)
    _check_numbers(where, value)
    if meta.get("gt") is not None and not value > meta["gt"]:
        raise ScenarioError(f"{where}: must be > {meta['gt']}, got {value}")
    if meta.get("ge") is not None and not value >= meta["ge"]:
        raise ScenarioError(f"{where}: must be >= {meta['ge']}, got {value}")
    if meta.get("le") is not None and not value <= meta["le"]:
        raise ScenarioError(f"{where}: must be <= {meta['le']}, got {value}")
    if meta.get("choices") and value not in meta["choices"]:
        raise ScenarioError(f"{where}: must be one of {', '.join(meta['choices'])}, got {value!r}")
    return value


def _check_numbers(where: str, value: Any) -> None:
    """Every float in ``value``, list elements and table values included, finite and of sane size."""
    if isinstance(value, float):
        limits.check_number(where, value)
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            _check_numbers(f"{where}[{i}]", item)
    elif isinstance(value, Mapping):
        for key, item in value.items():
            _check_numbers(f"{where}.{key}", item)


def check_type(where: str, value: Any, hint: Any) -> Any:
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: must be true or false, got {kind_of(value)} {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: must be an integer, got {kind_of(value)} {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{where}: must be a number, got {kind_of(value)} {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: must be a string, got {kind_of(value)} {value!r}")
        return value
    if hint is tuple:
        if not isinstance(value, list | tuple):
            raise ScenarioError(f"{where}: must be a list, got {kind_of(value)} {value!r}")
        return tuple(value)
    if hint is list or typing.get_origin(hint) is list:
        if not isinstance(value, list | tuple):
            raise ScenarioError(f"{where}: must be a list, got {kind_of(value)} {value!r}")
        return _list_items(where, list(value), typing.get_args(hint))
    if hint is dict:
        if not isinstance(value, Mapping):
            raise ScenarioError(f"{where}: must be a table, got {kind_of(value)} {value!r}")
        return dict(value)
    return value


def _list_items(where: str, items: list[Any], args: tuple[Any, ...]) -> list[Any]:
    """A ``list[Section]``'s items built as sections (a section given as itself is rebuilt and checked)."""
    if not args or not dataclasses.is_dataclass(args[0]):
        return items
    section: Any = args[0]
    out = []
    for i, item in enumerate(items):
        if isinstance(item, section):
            item = dataclasses.asdict(item)
        if not isinstance(item, Mapping):
            raise ScenarioError(f"{where}[{i}]: must be a table, got {kind_of(item)}")
        out.append(build_section(section, item, f"{where}[{i}]."))
    return out


def parse_override(item: str) -> tuple[str, Any]:
    """Split ``key=value``; the value is a TOML literal, or a bare string."""
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. arena.radius=40")
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return key, value


def set_dotted(data: dict[str, Any], key: str, value: Any,
               open_table: Callable[[list[str]], bool] = lambda parts: False) -> None:
    """Set ``data[a][b]...[z] = value`` for ``key = "a.b...z"``; only known keys, or keys of an open table."""
    parts = key.split(".")
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part) if isinstance(node, dict) else None
        if not isinstance(child, dict):
            raise ScenarioError(f"{'.'.join(parts[:depth + 1])}: unknown section in --set {key}")
        node = child
    if parts[-1] not in node and not open_table(parts):
        raise ScenarioError(f"{key}: unknown key")
    node[parts[-1]] = value


