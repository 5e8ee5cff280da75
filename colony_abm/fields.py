"""The field validation engine: frozen dataclasses built from plain data, every field checked.

A section is a frozen dataclass whose fields carry their own rules (:func:`spec`):
a range (``gt``, ``ge``, ``le``), a set of ``choices``, a one-line ``doc``, and the
``key`` it is read from when that is not a Python name (``from``); a field whose
default is :data:`REQUIRED` must be given. :func:`build_section` builds one from a
mapping, rejecting unknown keys, missing ones, wrong types and out-of-range values
with a :class:`~colony_abm.errors.ScenarioError` whose one-line message names the
field by its dotted path. The types it checks: ``bool``, ``int``, ``float``,
:data:`Number` (an integer or a float, kept as given), ``str``, ``list[T]``,
``tuple[T, ...]`` and ``dict[str, T]`` (each item checked as a T; a section type
``T`` is built as a section), and a section itself (a table).
:func:`parse_override` and :func:`set_dotted` apply ``section.key=value`` strings,
whose values are TOML literals. Scenarios, experiments, recipes and mechanism
parameters all go through here.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import numbers
import tomllib
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import field
from typing import Any

from colony_abm.errors import ScenarioError
from colony_abm.runtime import limits

REQUIRED: Any = dataclasses.MISSING  # spec(REQUIRED): the key must be given
Number = int | float  # a number whose kind is kept: an integer stays an integer


def spec(default: Any, *, gt: float | None = None, ge: float | None = None,
         le: float | None = None, choices: tuple[str, ...] | None = None,
         doc: str = "", key: str | None = None) -> Any:
    """A dataclass field carrying its own range rule, a one-line description and the key it is read from."""
    meta = {"gt": gt, "ge": ge, "le": le, "choices": choices, "doc": doc, "key": key}
    if default is REQUIRED:
        return field(metadata=meta)
    if isinstance(default, list | dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def build_section(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    """Build dataclass ``cls`` from ``data``, naming bad fields as ``prefix + key``."""
    hints = _hints(cls)
    known = {f.metadata.get("key") or f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            where = f"{prefix}{key}"
            raise ScenarioError(f"{where}: unknown key (known here: {', '.join(known)})")
    values = {}
    for key, f in known.items():
        where = f"{prefix}{key}"
        if key not in data:
            if f.default is REQUIRED and f.default_factory is REQUIRED:
                raise ScenarioError(f"{where}: missing (known here: {', '.join(known)})")
            continue
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            values[f.name] = _section(where, data[key], hint)
        else:
            values[f.name] = check_value(where, data[key], hint, f.metadata)
    return cls(**values)


def _section(where: str, value: Any, section: Any) -> Any:
    """A sub-section from its table (a section given as itself is rebuilt and checked)."""
    if isinstance(value, section):
        value = dataclasses.asdict(value)
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{where}: must be a table, got {kind_of(value)}")
    return build_section(section, value, where + ".")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved type hints of ``cls``, once per class (a mechanism is built every replicate).

    A field whose type the engine cannot check is a mistake in the section, refused (TypeError).
    """
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not _checkable(hints[f.name]):
            raise TypeError(f"{cls.__name__}.{f.name}: the validation engine cannot check a {hints[f.name]!r}")
    return hints


def _checkable(hint: Any) -> bool:
    """Whether :func:`check_type` checks values of ``hint`` (the types of the module's docstring)."""
    if hint in (bool, int, float, str, list, tuple, dict, Any, type(None)) or hint == Number:
        return True
    if dataclasses.is_dataclass(hint) or hint is Callable or typing.get_origin(hint) is Callable:
        return True
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (types.UnionType, typing.Union):  # X | None only
        others = [a for a in args if a is not type(None)]
        return len(others) == 1 and _checkable(others[0])
    if origin in (list, tuple):
        return all(_checkable(a) for a in args if a is not Ellipsis)
    return origin is dict and args[0] is str and _checkable(args[1])


def kind_of(value: Any) -> str:
    """The type name a message shows for a bad value."""
    return type(value).__name__


def check_seed(value: Any, where: str = "seed") -> int:
    """A root seed: a non-negative integer (NumPy's too); a bool, a float (NaN included) or text is refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ScenarioError(f"{where}: must be a non-negative integer, got {kind_of(value)} {value!r:.60}")
    if value < 0:
        raise ScenarioError(f"{where}: must be a non-negative integer, got {value}")
    return int(value)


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
    if hint is float or hint == Number:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{where}: must be a number, got {kind_of(value)} {value!r}")
        return float(value) if hint is float else value
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: must be a string, got {kind_of(value)} {value!r}")
        return value
    if hint is Any:
        return value
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (types.UnionType, typing.Union):  # X | None (Number is checked above)
        if value is None and type(None) in args:
            return None
        (kind,) = [a for a in args if a is not type(None)]
        return check_type(where, value, kind)
    if hint is Callable or origin is Callable:
        if not callable(value):
            raise ScenarioError(f"{where}: must be a function, got {kind_of(value)} {value!r}")
        return value
    if hint in (list, tuple) or origin in (list, tuple):
        if not isinstance(value, list | tuple):
            raise ScenarioError(f"{where}: must be a list, got {kind_of(value)} {value!r}")
        items = _items(where, list(value), args[0] if args else None)
        return tuple(items) if tuple in (hint, origin) else items
    if hint is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ScenarioError(f"{where}: must be a table, got {kind_of(value)} {value!r}")
        if len(args) < 2:
            return dict(value)
        return {key: _item(f"{where}.{key}", item, args[1]) for key, item in value.items()}
    raise TypeError(f"{where}: the validation engine cannot check a {hint!r}")


def _items(where: str, items: list[Any], kind: Any) -> list[Any]:
    """A list's items, each checked as ``kind`` (none: as given)."""
    return items if kind is None else [_item(f"{where}[{i}]", item, kind) for i, item in enumerate(items)]


def _item(where: str, item: Any, kind: Any) -> Any:
    return _section(where, item, kind) if dataclasses.is_dataclass(kind) else check_type(where, item, kind)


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


