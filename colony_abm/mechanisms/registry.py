"""The registry of allocation mechanisms: by name, or as a plug-in ``"package.module:Class"``.

A registered name is looked up here; a name with a colon is a plug-in, imported on
demand by whichever process asks (a pool or Dask worker imports it the same way, so
a user's mechanism runs everywhere its module is importable). :func:`build` makes an
instance from scenario parameters, once per (class, parameters): a frozen mechanism
is immutable, so validation, the model, the theory and the command's notes share it.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
from collections.abc import Mapping
from typing import Any

from colony_abm.errors import ScenarioError
from colony_abm.fields import build_section
from colony_abm.mechanisms.contract import Mechanism

_M = "colony_abm.mechanisms."
BUILTIN = {  # name -> "module:Class": imported when first looked up (a run needs one, not all nine)
    "negative_feedback": _M + "negative_feedback:NegativeFeedback",
    "monotone_utility": _M + "utilities:MonotoneUtility",
    "positive_feedback": _M + "positive_feedback:PositiveFeedback",
    "positive_feedback_best_response": _M + "positive_feedback:PositiveFeedbackBestResponse",
    "no_feedback": _M + "no_feedback:NoFeedback",
    "response_threshold": _M + "response_threshold:ResponseThreshold",
    "centralised": _M + "centralised:CentralisedMILP",
}
BUILTIN_TASKS = {
    "tasks_negative_feedback": _M + "multitask.negative_feedback:TasksNegativeFeedback",
    "tasks_response_threshold": _M + "multitask.response_threshold:TasksResponseThreshold",
    "tasks_positive_feedback": _M + "multitask.positive_feedback:TasksPositiveFeedback",
    "tasks_centralised": _M + "multitask.centralised:TasksCentralised",
}

_REGISTRY: dict[str, Any] = {}  # name -> mechanism class
_TASKS: dict[str, Any] = {}  # name -> multi-task mechanism class (a registry of its own: one task can not run them)
KINDS = ("decentralised", "centralised")
HIDDEN = frozenset({"function"})  # fields set from Python only, never from a scenario


def register(cls: Any) -> Any:
    """Register a mechanism class under its ``name`` (usable as a decorator)."""
    taken = cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls
    if taken or (cls.name in BUILTIN and BUILTIN[cls.name] != f"{cls.__module__}:{cls.__qualname__}"):
        raise ValueError(f"a mechanism named {cls.name!r} is already registered")
    _REGISTRY[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove the mechanism registered as ``name`` (for tests that register their own; a built-in
    name comes back, imported again, when next looked up)."""
    _REGISTRY.pop(name, None)


def names() -> list[str]:
    """The registered mechanism names (the built-in ones whether imported yet or not), sorted."""
    return sorted(set(_REGISTRY) | set(BUILTIN))


def build(name: str, params: Mapping[str, Any], **switches: Any) -> Mechanism:
    """An instance of mechanism ``name`` from its scenario parameters, built once per (class, parameters).

    ``switches`` are framework-level settings (such as the published
    simulation's slips) passed to mechanisms that declare them as fields.
    """
    cls = _lookup(name)
    data = _data(cls, name, params, switches)
    key = _frozen(data)
    if key is None or not _is_frozen(cls):  # unhashable data, or a mutable mechanism: its own instance
        return build_section(cls, data, "mechanism.params.")
    return _built(cls, key)


def get(name: str) -> Any:
    """The mechanism class registered as ``name``, or the plug-in class ``name`` names."""
    return _lookup(name)


def spec_of(mechanism: Any) -> str:
    """The name a scenario gives ``mechanism``'s class: its registered name, else ``module:Class``."""
    cls = type(mechanism)
    known = cls.name in _REGISTRY or cls.name in BUILTIN
    return cls.name if known and _lookup(cls.name) is cls else f"{cls.__module__}:{cls.__qualname__}"


def settings(mechanism: Any, leave_out: tuple[str, ...] = ()) -> dict[str, Any]:
    """Every parameter an instance runs with, by the names a scenario gives them (aliases applied)."""
    cls: Any = type(mechanism)
    reverse = {v: k for k, v in getattr(cls, "aliases", {}).items()}
    return {reverse.get(f.name, f.name): getattr(mechanism, f.name) for f in _fields(cls)
            if f.name not in leave_out}


def parameters(name: str) -> tuple[str, ...]:
    """The parameter names mechanism ``name`` (one task or several) accepts in ``mechanism.params`` (aliases too)."""
    cls = _task(name) if name in task_names() else _lookup(name)
    aliases: Mapping[str, str] = getattr(cls, "aliases", {})
    reverse = {v: k for k, v in aliases.items()}
    fields = [f.name for f in _fields(cls)]
    return tuple(dict.fromkeys([reverse.get(f, f) for f in fields] + fields))


def describe() -> list[tuple[str, str, str]]:
    """(name, kind of feedback, one-line description) for every registered mechanism."""
    out = []
    for name in names():
        cls = _lookup(name)
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        out.append((name, cls.feedback, doc))
    return out


def register_tasks(cls: Any) -> Any:
    """Register a multi-task mechanism class under its ``name`` (usable as a decorator)."""
    if cls.name in _TASKS and _TASKS[cls.name] is not cls:
        raise ValueError(f"a multi-task mechanism named {cls.name!r} is already registered")
    _TASKS[cls.name] = cls
    return cls


def task_names() -> list[str]:
    """The registered multi-task mechanism names (built-in ones whether imported yet or not), sorted."""
    return sorted(set(_TASKS) | set(BUILTIN_TASKS))


def build_tasks(name: str, params: Mapping[str, Any]) -> Any:
    """An instance of multi-task mechanism ``name`` from its parameters (validated, built once per parameters)."""
    if name not in task_names():
        raise ScenarioError(f"mechanism.name: unknown multi-task mechanism {name!r} (known: {', '.join(task_names())})")
    cls = _task(name)
    data = _data(cls, name, params, {})
    key = _frozen(data)
    return build_section(cls, data, "mechanism.params.") if key is None else _built(cls, key)


# ---------------------------------------------------------------- lookup and building


def _lookup(name: str) -> Any:
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in BUILTIN:
        return register(_class(BUILTIN[name]))
    if ":" in name:
        return _imported(name)
    raise ScenarioError(f"mechanism.name: unknown mechanism {name!r} (known: {', '.join(names())}; "
                        "or a plug-in as package.module:Class)")


def _task(name: str) -> Any:
    if name not in _TASKS:
        register_tasks(_class(BUILTIN_TASKS[name]))
    return _TASKS[name]


def _class(spec: str) -> Any:
    """A built-in class by its "module:Class"."""
    module, _, attribute = spec.partition(":")
    return getattr(importlib.import_module(module), attribute)


def _imported(spec: str) -> Any:
    """The class ``"package.module:Class"`` names, imported now; it must be a mechanism dataclass."""
    module_name, _, attribute = spec.partition(":")
    try:
        found: Any = importlib.import_module(module_name)
    except ImportError as exc:
        raise ScenarioError(f"mechanism.name: cannot import {module_name!r} for {spec!r} ({exc}); "
                            "is its folder on PYTHONPATH?") from None
    for part in attribute.split("."):
        found = getattr(found, part, None)
        if found is None:
            raise ScenarioError(f"mechanism.name: module {module_name!r} has no {attribute!r}")
    if not (isinstance(found, type) and dataclasses.is_dataclass(found) and getattr(found, "kind", None) in KINDS):
        raise ScenarioError(f"mechanism.name: {spec!r} is not a mechanism (a dataclass deriving from "
                            "Decentralised or Centralised)")
    return found


@functools.cache
def _fields(cls: Any) -> tuple[dataclasses.Field, ...]:
    """The fields a scenario may set, once per class (every run builds, or finds, its mechanism)."""
    hidden = HIDDEN | set(getattr(cls, "hidden", ()))
    return tuple(f for f in dataclasses.fields(cls) if f.name not in hidden)


def _data(cls: Any, name: str, params: Mapping[str, Any], switches: Mapping[str, Any]) -> dict[str, Any]:
    """The fields to build ``cls`` with: parameters by field name, then the switches it declares."""
    aliases: Mapping[str, str] = getattr(cls, "aliases", {})
    reverse = {v: k for k, v in aliases.items()}
    data = {aliases.get(k, k): v for k, v in params.items()}
    fields = [f.name for f in _fields(cls)]
    for key in data:
        if key in switches or key not in fields:
            shown = reverse.get(key, key)
            known = ", ".join(reverse.get(f, f) for f in fields if f not in switches)
            raise ScenarioError(f"mechanism.params.{shown}: unknown parameter of {name} (known: {known})")
    data.update({k: v for k, v in switches.items() if k in fields})
    return data


def _is_frozen(cls: Any) -> bool:
    params = getattr(cls, "__dataclass_params__", None)
    return bool(params is not None and params.frozen)


def _frozen(value: Any) -> Any:
    """A hashable key for plain data, telling 1, 1.0 and True apart; None when it has no such key."""
    if isinstance(value, Mapping):
        items = [(k, _frozen(v)) for k, v in sorted(value.items())]
        return None if any(v is None for _, v in items) else ("table", tuple(items))
    if isinstance(value, list | tuple):
        parts = [_frozen(v) for v in value]
        return None if any(p is None for p in parts) else ("list", tuple(parts))
    if isinstance(value, bool | int | float | str):
        return (type(value).__name__, value)
    return None


@functools.lru_cache(maxsize=512)
def _built(cls: Any, key: Any) -> Any:
    return build_section(cls, _thawed(key), "mechanism.params.")


def _thawed(key: Any) -> Any:
    """Plain data back from :func:`_frozen`'s key."""
    kind, value = key
    if kind == "table":
        return {k: _thawed(v) for k, v in value}
    if kind == "list":
        return [_thawed(v) for v in value]
    return value
