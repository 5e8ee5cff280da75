"""The contract of an analysis, and what it returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import matplotlib.figure
import pandas as pd

from colony_abm.report.data import ResultSet


@dataclass
class Figure:
    """A figure of a section: saved as ``name``.png, captioned."""

    name: str
    figure: matplotlib.figure.Figure
    caption: str


@dataclass
class Section:
    """One section of a report: prose (Markdown), tables and figures, in that order."""

    title: str
    text: str = ""
    tables: list[tuple[str, pd.DataFrame]] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    results: dict[str, Any] = field(default_factory=dict)  # numbers later sections may reuse
    files: dict[str, pd.DataFrame] = field(default_factory=dict)  # name.csv written beside the report
    appendix: bool = False  # rendered after the main body, under "Appendices"


@dataclass
class Context:
    """What every analysis may use: options from the recipe, colours, the seed for resampling."""

    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    palette: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    level: float = 0.95
    earlier: dict[str, Section] = field(default_factory=dict)

    def option(self, analysis: str, key: str, default: Any) -> Any:
        """The recipe's ``[options.ANALYSIS] key``, or ``default``."""
        return self.options.get(analysis, {}).get(key, default)


class Analysis(Protocol):
    """What an analysis provides."""

    name: ClassVar[str]
    title: ClassVar[str]

    def applies(self, data: ResultSet) -> bool:
        """Whether the experiment has the data this analysis needs."""
        ...

    def run(self, data: ResultSet, context: Context) -> Section | list[Section]:
        """Compute the section (or sections: one per factor, say)."""
        ...
