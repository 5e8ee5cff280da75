"""Report recipes: which analyses, in which order, with which options (TOML).

    title = "Cascading failure"
    analyses = ["provenance", "survival", "failure", "energy", "hysteresis", "effects", "factors", "claims", "notes"]
    seed = 0                       # seeds every bootstrap of the report

    [options.claims]
    survive = 0.8                  # claim 1: survival fraction that counts as surviving

The shipped recipes live in ``colony_abm/config/recipes/`` (linked from the top-level ``analysis/``
folder) and are named by their stem (``--recipe cascade``): copy one and edit it.
"""

from __future__ import annotations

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


def _check_types(data: dict[str, Any]) -> None:
    """The recipe's values of the right types: title text, analyses a list of names, options tables."""
    if not isinstance(data.get("title", ""), str):
        raise ScenarioError(f"recipe.title: must be a string, got {data['title']!r}")
    names = data.get("analyses", [])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"recipe.analyses: must be a list of analysis names, got {names!r}")
    options = data.get("options", {})
    if not isinstance(options, dict) or not all(isinstance(v, dict) for v in options.values()):
        raise ScenarioError(f"recipe.options: must be a table of tables ([options.NAME]), got {options!r}")


def load_recipe(path: str | Path | None) -> Recipe:
    """The recipe in ``path`` (or shipped under that name: ``cascade``), or the default (every analysis,
    in the registry's order)."""
    from colony_abm.report.analyses import DEFAULT_ORDER, REGISTRY

    if path is None:
        return Recipe(analyses=tuple(DEFAULT_ORDER))
    from colony_abm.config import shipped
    from colony_abm.runtime import safe_io

    data = safe_io.read_toml(shipped.resolve("recipes", path, "--recipe"), "--recipe")
    _check_types(data)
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
