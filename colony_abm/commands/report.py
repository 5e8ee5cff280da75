"""``colony-abm report RESULTS_DIR``: the statistical report of a batch result folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

REPORT_PAGE = "report.html"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``report`` subcommand."""
    p = sub.add_parser("report", help="write the HTML and Markdown report of a batch result folder")
    p.add_argument("results", type=Path, help="a folder written by colony-abm batch")
    p.add_argument("--out", type=Path, default=None, help="report folder (default RESULTS/report)")
    p.add_argument("--recipe", default=None,
                   help="a report recipe TOML, or a shipped recipe's name (cascade, default, attribution); "
                        "default: every analysis that applies")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Build the report; print where it is."""
    from colony_abm.report import load_results
    from colony_abm.report.recipe import load_recipe

    if not args.results.is_dir():
        raise ScenarioError(f"RESULTS_DIR: no such folder {args.results}")
    out = args.out or args.results / "report"
    _check_out(out)
    recipe = load_recipe(args.recipe)
    data = load_results(args.results)
    if data.summary.empty:
        raise ScenarioError(f"RESULTS_DIR: {args.results} holds no finished run yet")
    page = write_report(data, out, recipe)
    print(f"report: {page}")
    print(f"markdown: {page.with_suffix('.md')}")
    return 0


def _check_out(out: Path) -> None:
    """The report folder: new, empty, or an earlier report (which is replaced whole); nothing else."""
    safe_io.check_out_folder(out, "--out", force=True)
    if out.is_dir() and any(out.iterdir()) and not (out / REPORT_PAGE).is_file():
        raise ScenarioError(f"--out: {out} is not empty and holds no report ({REPORT_PAGE})")


def write_report(data, out: Path, recipe) -> Path:
    """Build the report in a temporary folder and rename it to ``out`` (replacing an older one whole)."""
    from colony_abm.report import build_report

    with safe_io.staged_folder(out, force=True) as staging:
        page = build_report(data, staging, recipe)
    return out / page.relative_to(staging)
