"""A large store made from a small real one, to measure what a report over many runs costs.

Every run of ``SOURCE`` (a store of a grid experiment, such as ``colony-abm compare
--replicates 4``) is copied ``--copies`` times as new replicates of its own design point:
copy k of replicate r is replicate k R + r (R the source's replicates), with the key and
the seed that replicate has under the experiment's seed rule, its summary row and its kept
time series rows unchanged otherwise. The result is a valid store of the same experiment
with R x copies replicates a cell, written in parts of ``--part-size`` runs in run order,
as a batch writes them: ``colony-abm report OUT`` reads it like any other (a replay of a
copied run would differ from its row: the rows are copies, not runs).

    python experiments/synthetic_store.py results/compare-4 /tmp/big --runs 1000000
    /usr/bin/time -v colony-abm report /tmp/big --recipe cascade --out /tmp/big-report
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from colony_abm.batch import seeds
from colony_abm.batch.store import MANIFEST, TABLES, open_store
from colony_abm.runtime import safe_io


def copied_identity(key: str, replicate: int, root: int, common: list[str]) -> tuple[str, int]:
    """The key and the seed of replicate ``replicate`` of the design point of ``key``."""
    named = json.loads(key)
    named.pop(seeds.REPLICATE)
    return seeds.run_key(named, replicate), seeds.run_seed(root, seeds.seed_key(named, replicate, common))


def write(source: Path, out: Path, copies: int, part_size: int) -> dict:
    """Write the store of ``copies`` copies of every run of ``source`` into ``out``; return its manifest."""
    store = open_store(source)
    manifest = dict(store.manifest)
    summary, ts = store.summary(), store.timeseries()
    replicates = int(manifest["replicates"])
    if not (summary["run"] // replicates * replicates + summary["replicate"] == summary["run"]).all():
        raise SystemExit(f"{source}: not a grid store whose runs are point x replicates + replicate")
    by_run = summary.set_index("run")
    ts = ts.sort_values(["run", "t"], kind="stable").reset_index(drop=True)
    starts = ts["run"].searchsorted(by_run.index.to_numpy(), side="left")
    ends = ts["run"].searchsorted(by_run.index.to_numpy(), side="right")
    span = dict(zip(by_run.index.to_numpy().tolist(), zip(starts.tolist(), ends.tolist(), strict=True),
                    strict=True))
    root, common = int(manifest["seed"]), list(manifest.get("common_random_numbers", []))
    points = int(summary["run"].max()) // replicates + 1
    wide = copies * replicates
    total = points * wide
    for table in TABLES:
        (out / table).mkdir(parents=True, exist_ok=True)
    parts = []
    for number, first in enumerate(range(0, total, part_size), start=1):
        new = np.arange(first, min(total, first + part_size))
        point, new_replicate = new // wide, new % wide
        original = point * replicates + new_replicate % replicates
        kept = np.isin(original, by_run.index.to_numpy())
        new, new_replicate, original = new[kept], new_replicate[kept], original[kept]
        rows = by_run.loc[original].reset_index()
        identity = [copied_identity(k, int(r), root, common) for k, r in zip(rows["key"], new_replicate, strict=True)]
        rows["run"], rows["replicate"] = new, new_replicate
        rows["key"] = [k for k, _ in identity]
        rows["seed"] = np.array([s for _, s in identity], dtype=np.int64)
        take = np.concatenate([np.arange(*span[int(o)]) for o in original]) if len(original) else np.array([], int)
        lengths = np.array([span[int(o)][1] - span[int(o)][0] for o in original], dtype=np.int64)
        series = ts.iloc[take].reset_index(drop=True)
        series["run"] = np.repeat(new, lengths)
        series["key"] = np.repeat(rows["key"].to_numpy(dtype=object), lengths)
        name = f"part-{number:06d}.parquet"
        series.to_parquet(out / "timeseries" / name, index=False)
        rows.to_parquet(out / "summary" / name, index=False)
        parts.append({"part": name, "runs": len(rows), "failed": 0, "timeseries_rows": len(series)})
    manifest.update({"runs": total, "replicates": wide, "parts": parts, "done": sum(p["runs"] for p in parts),
                     "failed": 0})
    text = json.dumps(manifest, indent=1) + "\n"
    safe_io.atomic_write(out / MANIFEST, lambda tmp: tmp.write_text(text))
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="a grid experiment's store")
    parser.add_argument("out", type=Path, help="the new store (must not exist, or --force)")
    size = parser.add_mutually_exclusive_group(required=True)
    size.add_argument("--copies", type=int, help="copies of every run")
    size.add_argument("--runs", type=int, help="about this many runs (copies = runs / the source's runs)")
    parser.add_argument("--part-size", type=int, default=500, help="runs per part (a batch's default: 500)")
    parser.add_argument("--force", action="store_true", help="replace OUT")
    args = parser.parse_args(argv)
    if args.out.exists():
        if not args.force:
            parser.error(f"{args.out} exists (add --force to replace it)")
        shutil.rmtree(args.out)
    copies = args.copies or max(1, math.ceil(args.runs / int(open_store(args.source).manifest["done"])))
    t = time.perf_counter()
    manifest = write(args.source, args.out, copies, args.part_size)
    rows = sum(p["timeseries_rows"] for p in manifest["parts"])
    print(f"{args.out}: {manifest['done']:,} runs ({copies} copies of {args.source}), {rows:,} time series "
          f"rows, {len(manifest['parts'])} parts, in {time.perf_counter() - t:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
