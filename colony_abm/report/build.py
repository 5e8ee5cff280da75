"""Building a report: run the recipe's analyses that apply, then render."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import seaborn as sns

from colony_abm.report.base import Context, Section
from colony_abm.report.data import ResultSet
from colony_abm.report.recipe import Recipe, load_recipe
from colony_abm.report.render import render_all

STYLE = {**sns.axes_style("whitegrid"), **sns.plotting_context("notebook")}
ALL_MECHANISMS = ("negative_feedback", "monotone_utility", "positive_feedback",
                  "positive_feedback_best_response", "no_feedback", "response_threshold", "centralised")


def palette(mechanisms: list[str]) -> dict[str, tuple]:
    """One colour per mechanism, the same in every report (colour-blind safe); ``tasks_X`` has X's."""
    colours = sns.color_palette("colorblind", len(ALL_MECHANISMS) + 3)
    extra = iter(colours[len(ALL_MECHANISMS):])
    known = dict(zip(ALL_MECHANISMS, colours, strict=False))
    # a multi-task mechanism (tasks_negative_feedback) takes its one-task counterpart's colour
    return {m: known.get(m) or known.get(m.removeprefix("tasks_")) or next(extra, (0.4, 0.4, 0.4))
            for m in mechanisms}


def sections(data: ResultSet, recipe: Recipe) -> list[Section]:
    """The sections of the recipe whose analyses apply to ``data``.

    Figures are plain ``matplotlib.figure.Figure`` objects drawn under the report's style in a local
    ``rc_context``: no pyplot, no backend chosen, the caller's rcParams untouched. A
    recipe that names its analyses (not every one, in the registry's order) also gets, for a named
    analysis that does not apply and can say why (``declined``), a section holding that one line.
    """
    from colony_abm.report.analyses import DEFAULT_ORDER, REGISTRY

    context = Context(options=recipe.options, palette=palette(data.mechanisms), seed=recipe.seed)
    chosen = recipe.analyses != tuple(DEFAULT_ORDER)  # a recipe that names its sections, not "every one"
    out = []
    appendix = set(recipe.appendices) - set(recipe.analyses)
    for name in (*recipe.analyses, *recipe.appendices):
        analysis = REGISTRY[name]()
        if analysis.applies(data):
            with matplotlib.rc_context(STYLE):  # the report's look, local: no global state changed
                produced = analysis.run(data, context)
            produced = produced if isinstance(produced, list) else [produced]
            for section in produced:
                section.appendix = section.appendix or name in appendix
            context.earlier[name] = produced[0]
            out.extend(produced)
        elif chosen and hasattr(analysis, "declined"):
            out.append(Section(analysis.title, analysis.declined(data), appendix=name in appendix))
    return out


def build_report(data: ResultSet, out: str | Path, recipe: Recipe | str | Path | None = None) -> Path:
    """Write ``report.html`` and ``report.md`` for ``data`` into ``out``; return the HTML path."""
    if not isinstance(recipe, Recipe):
        recipe = load_recipe(recipe)
    page, _ = render_all(recipe.title, sections(data, recipe), Path(out))
    return page
