"""Hash the tables of a fixed set of runs, to show that a change leaves runs bit-identical.

The set: seeds 0-5 of every registered mechanism, noisy observation,
heterogeneous robots, the grid path, and `paper@100` and `paper@400` (300 s).
Each run's timeseries and events tables are hashed (SHA-256 of their Parquet-free
bytes: column names, dtypes and values); one line per run, then the hash of all.
``--set KEY=VALUE`` applies to every run (e.g. ``safety.filter=overlap`` to compare a
setting across commits); ``--against FILE`` compares with an earlier ``--json`` output
and exits 1 naming the runs that differ.

    python experiments/run_hashes.py --json before.json
    python experiments/run_hashes.py --against before.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

import colony_abm
from colony_abm.config import parse_override
from colony_abm.mechanisms import registry

SEEDS = range(6)


def cases() -> list[tuple[str, str, dict]]:
    """(name, scenario, overrides) of every run in the set."""
    out = [(f"{m}/{s}", "paper", {"mechanism.name": m, "_seed": s}) for m in registry.names() for s in SEEDS]
    out += [(f"noisy/{s}", "paper", {"observation.theta_noise": 0.05, "observation.n_noise": 0.5, "_seed": s})
            for s in SEEDS]
    out += [(f"heterogeneous/{s}", "paper", {"robots.cost_spread": 0.2, "_seed": s}) for s in SEEDS]
    out += [(f"grid/{s}", "paper", {"safety.index": "grid", "_seed": s}) for s in SEEDS]
    out += [(f"paper@{n}", f"paper@{n}", {"time.horizon": 300.0, "time.steps": 300, "_seed": 0}) for n in (100, 400)]
    return out


def table_hash(frame: pd.DataFrame) -> str:
    """SHA-256 of a table's column names, dtypes and values."""
    h = hashlib.sha256()
    for name in frame.columns:
        column = frame[name]
        h.update(f"{name}:{column.dtype}".encode())
        values = column.astype(str).to_numpy() if column.dtype == object or str(column.dtype) == "category" \
            else column.to_numpy()
        h.update(np.ascontiguousarray(values).tobytes() if values.dtype != object else "|".join(values).encode())
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--json", type=Path, default=None, help="write the hashes here")
    parser.add_argument("--against", type=Path, default=None, help="compare with an earlier --json file")
    args = parser.parse_args(argv)
    common = dict(parse_override(item) for item in args.set)
    hashes = {}
    for name, scenario, overrides in tqdm(cases(), desc="runs", disable=None):
        overrides = dict(overrides)
        seed = overrides.pop("_seed")
        result = colony_abm.run(scenario, seed=seed, overrides={**overrides, **common})
        hashes[name] = table_hash(result.timeseries) + ":" + table_hash(result.events)
    total = hashlib.sha256("".join(hashes[k] for k in sorted(hashes)).encode()).hexdigest()
    print(f"{len(hashes)} runs, all: {total}")
    if args.json:
        args.json.write_text(json.dumps({"total": total, "runs": hashes}, indent=1))
    if args.against:
        before = json.loads(args.against.read_text())["runs"]
        differ = sorted(k for k in hashes if before.get(k) != hashes[k])
        if differ:
            print(f"{len(differ)} runs differ: {', '.join(differ)}")
            return 1
        print("identical to", args.against)
    return 0


if __name__ == "__main__":
    sys.exit(main())
