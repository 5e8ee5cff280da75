"""Loading scenarios: presets, TOML files, ``NAME@N`` and overrides.

:func:`load` is the one way in: a preset name (see :func:`presets`), a TOML
path, either followed by ``@N`` for the colony scaled to N robots, a mapping or
a :class:`~colony_abm.config.schema.Scenario`, plus dotted-key overrides
(``--set`` strings parsed by :func:`~colony_abm.fields.parse_override`).
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from colony_abm.config import scaling
from colony_abm.config.schema import Scenario, from_mapping
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io


def presets() -> list[str]:
    """Names of the scenario presets shipped with colony_abm."""
    folder = resources.files("colony_abm.config") / "presets"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def load(source: str | Path | Mapping[str, Any] | Scenario,
         overrides: Mapping[str, Any] | Iterable[tuple[str, Any]] | None = None) -> Scenario:
    """A scenario from a preset name, a TOML path (either ``@N`` for N robots), a mapping or a
    Scenario, plus overrides (see :func:`overrides_of`)."""
    overrides = overrides_of(overrides)
    if isinstance(source, Scenario):
        scenario = source
    elif isinstance(source, Mapping):
        scenario = from_mapping(source)
    else:
        scenario = _load_named(str(source))
    return scenario.replace(overrides) if overrides else scenario


def overrides_of(given: Any) -> dict[str, Any]:
    """Overrides as a dict of dotted keys: a mapping (``{"robots.count": 24}``) or (key, value) pairs
    (``[("robots.count", 24)]``); None is none. Anything else (a ``"key=value"`` string: that is
    ``--set``'s form, read by :func:`~colony_abm.fields.parse_override`) is one line naming
    ``overrides``."""
    if given is None:
        return {}
    if isinstance(given, Mapping):
        pairs = list(given.items())
    elif isinstance(given, str | bytes) or not isinstance(given, Iterable):
        raise ScenarioError(f"overrides: must be a mapping of dotted keys such as {{'robots.count': 24}} or "
                            f"(key, value) pairs, got {type(given).__name__} {given!r:.60}")
    else:
        pairs = list(given)
    out: dict[str, Any] = {}
    for i, pair in enumerate(pairs):
        if isinstance(given, Mapping) or (isinstance(pair, tuple | list) and len(pair) == 2):
            key = pair[0]
        else:
            raise ScenarioError(f"overrides[{i}]: must be a (key, value) pair such as ('robots.count', 24), "
                                f"got {type(pair).__name__} {pair!r:.60}")
        if not isinstance(key, str) or not key:
            raise ScenarioError(f"overrides: a key must be a dotted name such as 'robots.count', got {key!r:.60}")
        out[key] = pair[1]
    return out


def _load_named(text: str) -> Scenario:
    """A preset or TOML file, or ``BASE@N``: BASE scaled to N robots (:mod:`colony_abm.config.scaling`)."""

    if text not in presets() and not Path(text).exists():
        named = scaling.split_name(text)
        if named is not None:
            return scaling.scaled(_load_named(named[0]), named[1])
    return from_mapping(_read(text))


def _read(source: str | Path) -> dict[str, Any]:
    text = str(source)
    if text in presets():
        raw = (resources.files("colony_abm.config") / "presets" / f"{text}.toml").read_text()
        where = f"preset {text}"
    elif text.endswith(".toml") or Path(text).exists():
        raw = safe_io.read_text(text, "scenario")
        where = text
    else:
        raise ScenarioError(
            f"scenario: unknown preset {text!r} (presets: {', '.join(presets())}; or give a .toml path)")
    try:
        data = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario: {where} is not valid TOML: {exc}") from None
    data.setdefault("name", Path(text).stem if where == text else text)
    return data
