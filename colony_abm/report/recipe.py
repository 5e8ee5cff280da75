"""Report recipes: which analyses, in which order, with which options (TOML).

    title = "Cascading failure"
    analyses = ["provenance", "survival", "failure", "energy", "hysteresis", "effects", "factors", "claims", "notes"]
    seed = 0                       # seeds every bootstrap of the report

    [options.claims]
    survive = 0.8                  # claim 1: survival fraction that counts as surviving

The project's recipes live in the top-level ``analysis/`` folder: copy one and edit it.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from colony_abm.errors import ScenarioError


@dataclass(frozen=True)
class Recipe:
    """A report recipe."""

    title: str = "colony_abm report"
    analyses: tuple[str, ...] = ()
    seed: int = 0
    options: dict[str, dict[str, Any]] = field(default_factory=dict)


def load_recipe(path: str | Path | None) -> Recipe:
    """The recipe in ``path``, or the default (every analysis, in the registry's order)."""
    from colony_abm.report.analyses import DEFAULT_ORDER, REGISTRY

    if path is None:
        return Recipe(analyses=tuple(DEFAULT_ORDER))
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"--recipe: no such file {p}")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"--recipe: {p} is not valid TOML: {exc}") from None
    unknown = set(data) - {"title", "analyses", "seed", "options"}
    if unknown:
        raise ScenarioError(f"recipe.{sorted(unknown)[0]}: unknown key (known: title, analyses, seed, options)")
    names = data.get("analyses", DEFAULT_ORDER)
    for name in names:
        if name not in REGISTRY:
            raise ScenarioError(f"recipe.analyses: unknown analysis {name!r} (known: {', '.join(REGISTRY)})")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ScenarioError(f"recipe.seed: must be an integer, got {seed!r}")
    return Recipe(data.get("title", Recipe.title), tuple(names), seed, dict(data.get("options", {})))
