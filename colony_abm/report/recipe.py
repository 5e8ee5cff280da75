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

from dataclasses import dataclass, replace
from pathlib import Path

from colony_abm.errors import ScenarioError
from colony_abm.fields import build_section, check_type, spec
from colony_abm.runtime import limits

# The options read as numbers, by analysis: each must be a finite number (``survive = "x"`` is one line).
NUMBER_OPTIONS = {"claims": ("survive", "cascade_effect"),
                  "information": ("margin",), "tasks": ("margin",), "replay": ("max_failed",),
                  "regions": ("boxes", "alpha", "mass_min", "min_coverage"), "sensitivity": ("resamples",)}
# Options no analysis reads any more: a recipe naming one is refused rather than silently ignored.
REMOVED_OPTIONS = {"claims": ("survival_effect", "robots_effect", "rho_effect")}


@dataclass(frozen=True)
class Recipe:
    """A report recipe: its keys checked by the validation engine (:mod:`colony_abm.fields`)."""

    title: str = spec("colony_abm report", doc="the report's title")
    analyses: tuple[str, ...] = spec((), doc="the analyses, in order (default: every one, in the registry's order)")
    seed: int = spec(0, doc="seeds every bootstrap of the report")
    options: dict[str, dict] = spec({}, doc="[options.NAME]: one analysis's options")
    appendices: tuple[str, ...] = spec((), doc="analyses rendered after the main body, as appendices")


def load_recipe(path: str | Path | None) -> Recipe:
    """The recipe in ``path`` (or shipped under that name: ``cascade``), or the default (every analysis,
    in the registry's order)."""
    from colony_abm.report.analyses import DEFAULT_ORDER, REGISTRY

    if path is None:
        return Recipe(analyses=tuple(DEFAULT_ORDER))
    from colony_abm.config import shipped
    from colony_abm.runtime import safe_io

    data = safe_io.read_toml(shipped.resolve("recipes", path, "--recipe"), "--recipe")
    recipe: Recipe = build_section(Recipe, data, "recipe.")
    if "analyses" not in data:
        recipe = replace(recipe, analyses=tuple(DEFAULT_ORDER))
    for analysis, removed in REMOVED_OPTIONS.items():
        if named := sorted(set(removed) & set(recipe.options.get(analysis, {}))):
            raise ScenarioError(f"recipe.options.{analysis}.{named[0]}: no longer an option (no analysis reads "
                                "it); remove it")
    for analysis, names in NUMBER_OPTIONS.items():
        given = recipe.options.get(analysis, {})
        for key in names:
            if key in given:
                where = f"recipe.options.{analysis}.{key}"
                limits.check_number(where, check_type(where, given[key], float))
    for name in (*recipe.analyses, *recipe.appendices):
        if name not in REGISTRY:
            raise ScenarioError(f"recipe.analyses: unknown analysis {name!r} (known: {', '.join(REGISTRY)})")
    return recipe
