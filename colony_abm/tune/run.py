"""Running a tuning: its store prepared (or reopened), the search, a progress line, the closing line."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from colony_abm.batch import outputs
from colony_abm.tune.search import Evaluate, Search, Trial, best
from colony_abm.tune.spec import Tuning, load_tuning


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
