"""Statistical reports from batch results: one module per analysis, rendered to HTML and Markdown.

An analysis is an object with a ``name``, a ``title``, ``applies(data)``
(does the experiment have the data for it?) and ``run(data, context)``
returning a :class:`~colony_abm.report.base.Section`. A report recipe
(TOML, see ``analysis/``) lists the analyses to run, in order, and their options.
"""

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.build import build_report
from colony_abm.report.data import ResultSet, load_results

__all__ = ["Context", "Figure", "ResultSet", "Section", "build_report", "load_results"]
