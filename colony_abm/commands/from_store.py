"""``colony-abm run --from-store RESULTS --run KEY``: one stored run of a batch, replayed and written.

The run is rebuilt by :mod:`colony_abm.batch.replay` (the worker's scenario
and seed) and written as ``colony-abm run`` writes a run (its tables, its
``run.json`` and figures), with every step's timeseries whatever the store
kept (what a run records changes none of its draws), plus:

- ``summary.parquet``: the run's summary row with the stored table's columns
  and types; when the replay is the stored run, it is the stored row, byte for byte;
- ``replay.json``: the store, the run's number and key, and the columns where
  the replay differs from the stored row (none, for a faithful replay).

A replay that differs from its stored row is still written, and the command
says so on one line and exits 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

EXIT_DIFFERS = 1


def run_from_store(args: argparse.Namespace) -> int:
    """Replay ``args.run`` of the store ``args.from_store`` into ``args.out``."""
    from colony_abm.batch import open_store, replay

    if args.scenario is not None or args.overrides or args.seed is not None:
        raise ScenarioError("--from-store: the store gives the scenario and the seed "
                            "(no SCENARIO, --seed or --set with it)")
    if args.run is None:
        raise ScenarioError("--from-store: give --run KEY (a run number or a key of the store's summary)")
    store = open_store(args.from_store, "--from-store")
    note = store.version_note()
    if note:
        print(note, file=sys.stderr)
    summary = store.summary()
    stored = replay.find(store, args.run, summary)
    out = args.out or Path("results") / f"run-{store.manifest.get('experiment', 'batch')}-run{stored.index}"
    safe_io.check_out_folder(out, "--out", force=args.force)
    scenario = stored.scenario.replace({"recording.timeseries": True})
    from colony_abm.commands.progress import with_progress
    from colony_abm.runs.simulation import run as simulate

    result = with_progress(lambda progress: simulate(scenario, seed=stored.seed, progress=progress), scenario)
    row = replay.summary_row(stored, result)
    differs = replay.differences(stored.row, row)
    provenance = {"store": str(args.from_store), "run": stored.index, "key": stored.key,
                  "differences": differs}
    with safe_io.staged_folder(out, force=args.force) as staging:
        result.write(staging, figures=not args.no_figures)
        replay.as_stored(row, summary).to_parquet(staging / "summary.parquet", index=False)
        (staging / "replay.json").write_text(json.dumps(provenance, indent=2) + "\n")
    s = result.summary
    verdict = "survived" if s["survived"] else f"failed at t = {s['failure_time']:.2f} s ({s['failure_kind']})"
    print(f"{args.from_store}, run {stored.index} {stored.key}: seed {stored.seed}; colony {verdict}")
    print(f"wrote {out}/")
    if differs:
        print(f"colony-abm: the replay differs from the stored row in {len(differs)} column(s): "
              f"{'; '.join(differs)}", file=sys.stderr)
        return EXIT_DIFFERS
    print("the replay's summary is the stored row, column for column")
    return 0
