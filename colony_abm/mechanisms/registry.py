"""The registry of allocation mechanisms, by name."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from colony_abm.config.fields import build_section
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.centralised import CentralisedMILP
from colony_abm.mechanisms.contract import Mechanism
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.no_feedback import NoFeedback
from colony_abm.mechanisms.positive_feedback import PositiveFeedback, PositiveFeedbackBestResponse
from colony_abm.mechanisms.response_threshold import ResponseThreshold
from colony_abm.mechanisms.utilities import MonotoneUtility

_REGISTRY: dict[str, Any] = {}  # name -> mechanism class


def register(cls: Any) -> Any:
    """Register a mechanism class under its ``name`` (usable as a decorator)."""
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"a mechanism named {cls.name!r} is already registered")
    _REGISTRY[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove the mechanism registered as ``name`` (for tests that register their own)."""
    _REGISTRY.pop(name, None)


def names() -> list[str]:
    """The registered mechanism names, sorted."""
    return sorted(_REGISTRY)


def build(name: str, params: Mapping[str, Any], **switches: Any) -> Mechanism:
    """An instance of mechanism ``name`` from its scenario parameters.

    ``switches`` are framework-level settings (such as the published
    simulation's slips) passed to mechanisms that declare them as fields.
    """
    cls = _lookup(name)
    aliases: Mapping[str, str] = getattr(cls, "aliases", {})
    reverse = {v: k for k, v in aliases.items()}
    data = {aliases.get(k, k): v for k, v in params.items()}
    hidden = set(getattr(cls, "hidden", ())) | {"solve_log", "function"}
    fields = {k: f for k, f in getattr(cls, "__dataclass_fields__", {}).items() if k not in hidden}
    for key in data:
        if key in switches or key not in fields:
            shown = reverse.get(key, key)
            known = ", ".join(reverse.get(f, f) for f in fields if f not in switches)
            raise ScenarioError(f"mechanism.params.{shown}: unknown parameter of {name} (known: {known})")
    data.update({k: v for k, v in switches.items() if k in fields})
    return build_section(cls, data, "mechanism.params.")


def validate(name: str, params: Mapping[str, Any]) -> None:
    """Raise ScenarioError if ``name`` with ``params`` cannot be built."""
    build(name, params)


def _lookup(name: str) -> Any:
    if name not in _REGISTRY:
        raise ScenarioError(f"mechanism.name: unknown mechanism {name!r} (known: {', '.join(names())})")
    return _REGISTRY[name]


def get(name: str) -> Any:
    """The mechanism class registered as ``name``."""
    return _lookup(name)


def describe() -> list[tuple[str, str, str]]:
    """(name, kind of feedback, one-line description) for every registered mechanism."""
    out = []
    for name in names():
        cls = _REGISTRY[name]
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        out.append((name, cls.feedback, doc))
    return out


for _cls in (NegativeFeedback, MonotoneUtility, PositiveFeedback, PositiveFeedbackBestResponse,
             NoFeedback, ResponseThreshold, CentralisedMILP):
    register(_cls)


def parameters(name: str) -> tuple[str, ...]:
    """The parameter names mechanism ``name`` accepts in ``mechanism.params`` (aliases included)."""
    cls = _lookup(name)
    aliases: Mapping[str, str] = getattr(cls, "aliases", {})
    reverse = {v: k for k, v in aliases.items()}
    hidden = set(getattr(cls, "hidden", ())) | {"solve_log", "function"}
    fields = [f.name for f in dataclasses.fields(cls) if f.name not in hidden]
    return tuple(dict.fromkeys([reverse.get(f, f) for f in fields] + fields))
