"""Building a report: run the recipe's analyses that apply, then render."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import matplotlib.figure
import seaborn as sns

from colony_abm.report import parallel
from colony_abm.report.base import Context, Section
from colony_abm.report.data import ResultSet
from colony_abm.report.recipe import Recipe, load_recipe
from colony_abm.report.render import png, render_all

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
    context = _context(data, recipe)
    applying = _applying(data, recipe)
    return _assemble(data, recipe, context, lambda name: _produce(name, data, context) if name in applying else None)


def _context(data: ResultSet, recipe: Recipe) -> Context:
    return Context(options=recipe.options, palette=palette(data.mechanisms), seed=recipe.seed)


def _applying(data: ResultSet, recipe: Recipe) -> list[str]:
    """The recipe's analyses (and appendices) that apply to ``data``, in order."""
    from colony_abm.report.analyses import REGISTRY

    return [name for name in (*recipe.analyses, *recipe.appendices) if REGISTRY[name]().applies(data)]


def _produce(name: str, data: ResultSet, context: Context) -> list[Section]:
    """The sections of one analysis, under the report's style."""
    from colony_abm.report.analyses import REGISTRY

    with matplotlib.rc_context(STYLE):  # the report's look, local: no global state changed
        produced = REGISTRY[name]().run(data, context)
    return produced if isinstance(produced, list) else [produced]


def _assemble(data: ResultSet, recipe: Recipe, context: Context,
              make: Callable[[str], list[Section] | None]) -> list[Section]:
    """The report's sections in the recipe's order: ``make(name)`` gives an analysis's sections, or None
    where it does not apply; each is called after the earlier ones' sections are in ``context.earlier``."""
    from colony_abm.report.analyses import DEFAULT_ORDER, REGISTRY

    chosen = recipe.analyses != tuple(DEFAULT_ORDER)  # a recipe that names its sections, not "every one"
    out = []
    appendix = set(recipe.appendices) - set(recipe.analyses)
    for name in (*recipe.analyses, *recipe.appendices):
        if (produced := make(name)) is not None:
            for section in produced:
                section.appendix = section.appendix or name in appendix
            context.earlier[name] = produced[0]
            out.extend(produced)
        elif chosen and hasattr(analysis := REGISTRY[name](), "declined"):
            out.append(Section(analysis.title, analysis.declined(data), appendix=name in appendix))
    return out


def build_report(data: ResultSet, out: str | Path, recipe: Recipe | str | Path | None = None) -> Path:
    """Write ``report.html`` and ``report.md`` for ``data`` into ``out``; return the HTML path.

    Where no analysis of the recipe reads an earlier one's section (``reads_earlier``), the
    analyses and their figures' PNGs are shared between this process and a forked copy
    (:func:`colony_abm.report.parallel.share`): the same report, on two cores.
    """
    if not isinstance(recipe, Recipe):
        recipe = load_recipe(recipe)
    from colony_abm.report.analyses import REGISTRY

    names = _applying(data, recipe)
    if any(getattr(REGISTRY[name], "reads_earlier", False) for name in names):
        page, _ = render_all(recipe.title, sections(data, recipe), Path(out))
        return page
    context = _context(data, recipe)
    done = parallel.share(names, lambda name: _rendered(name, data, context))
    images = {fig: png for _, pngs in done for fig, png in pngs.items()}
    made = {name: produced for name, (produced, _) in zip(names, done, strict=True)}
    page, _ = render_all(recipe.title, _assemble(data, recipe, context, made.get), Path(out), images)
    return page


def _rendered(name: str, data: ResultSet, context: Context) -> tuple[list[Section], dict[str, bytes]]:
    """One analysis's sections, their figures drawn into PNGs (returned) and let go (an empty figure left)."""
    produced = _produce(name, data, context)
    images = {}
    for section in produced:
        for fig in section.figures:
            images[fig.name] = png(fig)
            fig.figure = matplotlib.figure.Figure()  # drawn: the PNG is what is kept, and what is pickled
    return produced, images
