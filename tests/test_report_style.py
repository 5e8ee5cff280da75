"""The report's figures: object-oriented Matplotlib under a local style, no global state touched.

No module of the package imports pyplot, chooses a backend or sets a global style; a report
draws plain ``matplotlib.figure.Figure`` objects inside ``matplotlib.rc_context``, so building
one leaves the caller's rcParams and pyplot's figures as they were.
"""

from __future__ import annotations

import ast
from pathlib import Path

import matplotlib
import matplotlib.colors
import matplotlib.pyplot as plt
from synthetic import result_set

from colony_abm.report.build import STYLE, sections
from colony_abm.report.recipe import Recipe
from colony_abm.report.render import render_all

PACKAGE = Path(__file__).resolve().parents[1] / "colony_abm"
GLOBAL_STYLE = {("matplotlib", "use"), ("sns", "set"), ("sns", "set_theme"), ("sns", "set_style"),
                ("sns", "set_context"), ("sns", "set_palette"), ("plt", "style")}


def global_state_uses(path: Path) -> list[str]:
    """What ``path`` does that reaches matplotlib's global state: pyplot imported, a backend or a style set."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("matplotlib.pyplot")]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [f"{node.module}.{a.name}" for a in node.names]
            found += [n for n in names if n.startswith("matplotlib.pyplot")]
        elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
              and (node.value.id, node.attr) in GLOBAL_STYLE):
            found.append(f"{node.value.id}.{node.attr}")
    return found


def test_no_module_of_the_package_imports_pyplot_or_sets_a_global_style():
    offenders = {str(p.relative_to(PACKAGE)): uses for p in sorted(PACKAGE.rglob("*.py"))
                 if (uses := global_state_uses(p))}
    assert offenders == {}


def test_the_check_sees_every_form_of_a_pyplot_import(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("import matplotlib.pyplot as plt\nfrom matplotlib import pyplot\n"
                      "from matplotlib.pyplot import subplots\nimport seaborn as sns\nsns.set_theme()\n"
                      "import matplotlib.figure\nmatplotlib.figure.Figure()\n")
    assert global_state_uses(source) == ["matplotlib.pyplot", "matplotlib.pyplot",
                                         "matplotlib.pyplot.subplots", "sns.set_theme"]


def test_building_a_report_leaves_rcparams_and_pyplots_figures_as_they_were(tmp_path):
    data = result_set(runs=8, with_timeseries=True)
    recipe = Recipe(analyses=("hysteresis", "factors", "phase"))  # once drawn through pyplot
    mine = plt.figure()  # the caller's own pyplot figure, current
    before, figures = matplotlib.rcParams.copy(), plt.get_fignums()
    try:
        built = sections(data, recipe)
        render_all("style", built, tmp_path)  # what build_report does, keeping the sections
        assert matplotlib.rcParams == before
        assert plt.get_fignums() == figures and plt.gcf() is mine
    finally:
        plt.close(mine)
    drawn = [f.figure for s in built for f in s.figures]
    assert len(drawn) >= 5 and (tmp_path / "report.html").is_file()
    spine = matplotlib.colors.to_rgba(STYLE["axes.edgecolor"])  # seaborn's whitegrid: light grey spines
    assert spine != matplotlib.colors.to_rgba(before["axes.edgecolor"])
    assert all(ax.spines["left"].get_edgecolor() == spine for fig in drawn for ax in fig.axes if ax.axison)
