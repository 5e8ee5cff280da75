"""The ``colony-abm fit`` subcommand: a mechanism's parameters, and its feedback, learnt from records (docs/fit.md)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

if TYPE_CHECKING:
    import pandas as pd

    from colony_abm.fit.estimate import Fit
    from colony_abm.fit.observations import Observations


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fit`` to the command's subparsers."""
    parser = sub.add_parser("fit", help="fit a mechanism to run folders or CSV tables of decisions; "
                                        "compare the mechanisms and their feedback")
    parser.add_argument("records", nargs="+", type=Path, metavar="RUN_OR_TABLE",
                        help="run folders (timeseries, events, run.json) or CSV tables (docs/fit.md); "
                             "several are pooled")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--mechanism", default=None, metavar="NAME",
                       help="fit this mechanism only (default: --compare, every mechanism with a likelihood)")
    which.add_argument("--compare", action="store_true", help="fit every mechanism and compare (the default)")
    parser.add_argument("--out", type=Path, default=Path("results/fit"),
                        help="folder for estimates.csv, comparison.csv, observations.csv, fit.png "
                             "(default results/fit)")
    parser.set_defaults(handler=_fit)


def _fit(args: argparse.Namespace) -> int:
    from colony_abm.fit import compare, likelihood, observations

    names = likelihood.NAMES if args.mechanism is None else (args.mechanism,)
    if args.mechanism is not None:
        likelihood.rule(args.mechanism)  # a mechanism without a likelihood: one line, before any work
    safe_io.check_creatable(args.out, "--out")
    if args.out.exists() and not args.out.is_dir():
        raise ScenarioError(f"--out: {args.out} exists and is not a folder")
    obs = observations.pooled([observations.load(p) for p in args.records])
    for note in obs.notes:
        print(f"note: {note}")
    print(f"{len(args.records)} record(s): {int(obs.deciders.sum())} robot decisions, {int(obs.drafts.sum())} "
          "started foraging")
    fits = compare.compare(obs, names)
    test = compare.feedback_test(fits, obs)
    print(_estimates_text(fits))
    print(_comparison_frame(fits).to_string(index=False))
    print(f"named: {compare.best(fits)} (smallest AIC)")
    if test is not None:
        print(test.line())
    _write(args.out, obs, fits)
    return 0


def _estimates_frame(fits: list[Fit]) -> pd.DataFrame:
    import pandas as pd

    rows = [{"mechanism": f.rule.name, "parameter": p, "estimate": f.values[j], "low": f.low[j], "high": f.high[j]}
            for f in fits for j, p in enumerate(f.rule.parameters)]
    return pd.DataFrame(rows, columns=["mechanism", "parameter", "estimate", "low", "high"])


def _comparison_frame(fits: list[Fit]) -> pd.DataFrame:
    import pandas as pd

    return pd.DataFrame([{"mechanism": f.rule.name, "loglik": f.loglik, "parameters": f.k, "aic": f.aic,
                          "bic": f.bic} for f in fits], columns=["mechanism", "loglik", "parameters", "aic", "bic"])


def _estimates_text(fits: list[Fit]) -> str:
    lines = []
    for f in fits:
        if not math.isfinite(f.loglik):
            lines.append(f"{f.rule.name}: the record is impossible under it (log L = -inf)")
            continue
        parts = [f"{p} = {f.values[j]:.4g} [{f.low[j]:.4g}, {f.high[j]:.4g}]" for j, p in enumerate(f.rule.parameters)]
        lines.append(f"{f.rule.name}: " + ", ".join(parts) + f"  (identifiable: {f.rule.identifiable})")
    return "\n".join(lines)


def _write(out: Path, obs: Observations, fits: list[Fit]) -> None:
    from colony_abm.fit import figure
    from colony_abm.runs import figures

    out.mkdir(parents=True, exist_ok=True)
    estimates = _estimates_frame(fits)
    safe_io.atomic_write(out / "estimates.csv", lambda tmp: estimates.to_csv(tmp, index=False))
    comparison = _comparison_frame(fits)
    safe_io.atomic_write(out / "comparison.csv", lambda tmp: comparison.to_csv(tmp, index=False))
    table = obs.frame()
    safe_io.atomic_write(out / "observations.csv", lambda tmp: table.to_csv(tmp, index=False))
    shown = next((f for f in fits if math.isfinite(f.loglik)), fits[0])
    safe_io.atomic_write(out / "fit.png", lambda tmp: figures.save(figure.draw(obs, shown), tmp))
    print(f"wrote {out}/estimates.csv, comparison.csv, observations.csv, fit.png ({shown.rule.name})")
