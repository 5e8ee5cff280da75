"""``colony-abm report RESULTS_DIR``: the statistical report of a batch result folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from colony_abm.errors import ScenarioError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``report`` subcommand."""
    p = sub.add_parser("report", help="write the HTML and Markdown report of a batch result folder")
    p.add_argument("results", type=Path, help="a folder written by colony-abm batch")
    p.add_argument("--out", type=Path, default=None, help="report folder (default RESULTS/report)")
    p.add_argument("--recipe", type=Path, default=None,
                   help="a report recipe TOML (see analysis/); default: every analysis that applies")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Build the report; print where it is."""
    from colony_abm.report import build_report, load_results
    from colony_abm.report.recipe import load_recipe

    if not args.results.is_dir():
        raise ScenarioError(f"RESULTS_DIR: no such folder {args.results}")
    recipe = load_recipe(args.recipe)
    data = load_results(args.results)
    if data.summary.empty:
        raise ScenarioError(f"RESULTS_DIR: {args.results} holds no finished run yet")
    page = build_report(data, args.out or args.results / "report", recipe)
    print(f"report: {page}")
    print(f"markdown: {page.with_suffix('.md')}")
    return 0
