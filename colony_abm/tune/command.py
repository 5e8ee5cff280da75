"""``colony-abm tune FILE --out STORE``: search a mechanism's parameters for the file's objective.

Exit status: 0 when the search (and confirmation) ran to its budget; 2 for
bad input, before any run (an unknown parameter or output, a bad range, a
store holding something else); 130 or 143 when stopped by SIGINT or SIGTERM:
the trials finished are recorded and ``--resume`` continues the search
exactly as if it had not stopped. A line per trial goes to stderr when it is
a terminal (the bar: runs done, the best value so far).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from colony_abm import interrupts
from colony_abm.batch import outputs
from colony_abm.tune.search import Evaluate, Search, Trial, best
from colony_abm.tune.spec import Tuning, load_tuning


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``tune`` to the command's subparsers."""
    p = sub.add_parser("tune", help="search a mechanism's parameters for an objective (a tuning TOML file)")
    p.add_argument("tuning", type=Path, help="a tuning TOML file (see experiments/tune_negative_feedback.toml)")
    p.add_argument("--out", type=Path, required=True, help="the store folder: the record of every trial")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 1 runs in this process)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted search in --out")
    p.set_defaults(handler=execute)


def execute(args: argparse.Namespace) -> int:
    """Run the tuning the arguments describe; return the exit status."""
    _check_workers(args.workers)
    tuning = load_tuning(args.tuning)
    try:
        with interrupts.trapped():
            trials = tune(tuning, args.out, workers=args.workers, resume=args.resume)
    except KeyboardInterrupt as exc:
        name = interrupts.Interrupted(interrupts.signum_of(exc)).name
        print(f"colony-abm: tune interrupted ({name}); the trials finished are in {args.out}/, "
              f"--resume continues the search", file=sys.stderr)
        return interrupts.exit_status(exc)
    print(summary_line(tuning, trials))
    print(f"wrote {args.out}/ (colony-abm report {args.out} draws its section)")
    return 0


def _check_workers(workers: int | None) -> None:
    from colony_abm.errors import ScenarioError

    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers: must be a positive integer, got {workers}")


def tune(tuning: Tuning | str | Path | Mapping[str, Any], out: str | Path, evaluate: Evaluate | None = None, *,
         workers: int | None = 1, resume: bool = False, show_progress: bool | None = None) -> list[Trial]:
    """Search (or, with ``resume``, continue searching) into the store ``out``; return every trial.

    ``evaluate`` answers a trial's runs; by default the colony is simulated, in
    this process (``workers = 1``) or on a pool of ``workers`` processes (None: all cores).
    """
    from colony_abm.batch import progress
    from colony_abm.batch.store import Store

    tuning = tuning if isinstance(tuning, Tuning) else load_tuning(tuning)
    if evaluate is None:
        from colony_abm.batch import executors
        from colony_abm.tune.evaluate import ColonyEvaluator

        with executors.backend("serial" if workers == 1 else "pool", workers) as found:
            return tune(tuning, out, ColonyEvaluator(tuning.base, found.executor, found.workers), resume=resume,
                        show_progress=show_progress)
    store = Store.prepare(out, tuning, resume)
    try:
        if "tuning" not in store.manifest:
            store.record("tuning", tuning.to_dict())
        with progress.bar(len(tuning), 0, tuning.name, show_progress) as bar:  # replayed trials count in
            search = Search(tuning, store, evaluate, _reporter(bar, tuning))
            return search.run()
    finally:
        store.close()


def _reporter(bar, tuning: Tuning) -> Callable[[Trial, Trial | None], None]:
    def report(trial: Trial, found: Trial | None) -> None:
        bar.update(trial.runs)
        shown = "none feasible yet" if found is None else f"best {found.value:.4g} (trial {found.number})"
        bar.set_postfix_str(f"trial {trial.number}: {trial.value:.4g}; {shown}", refresh=False)

    return report


def summary_line(tuning: Tuning, trials: list[Trial]) -> str:
    """One line: the best parameters and their value against the reference's (and the confirmation's)."""
    found = best(trials, tuning.minimize)
    what = outputs.label(tuning.objective)
    searched = trials[: tuning.trials]
    if found is None:
        return (f"{tuning.name}: no trial of {len(searched)} met "
                f"{', '.join(c.text() for c in tuning.constraints)}")
    params = ", ".join(f"{k} = {v:.4g}" for k, v in found.params.items())
    line = (f"{tuning.name}: best of {len(searched)} trials is trial {found.number}: {params}; {what} "
            f"{found.value:.4g} (reference {searched[0].value:.4g})")
    confirmed = trials[tuning.trials:]
    if len(confirmed) == 2:
        line += (f"; on {tuning.confirm} fresh replicates {confirmed[0].value:.4g} against the reference's "
                 f"{confirmed[1].value:.4g}")
    return line
