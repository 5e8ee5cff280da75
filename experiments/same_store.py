"""Whether two result folders of one experiment hold the same results: the summary and time series
(whatever the order of their rows), the manifest's tuning stages, and the report's tables.

    .venv/bin/python experiments/same_store.py OLD NEW

Prints what differs and exits 1, or prints "identical". Timings (the manifest's ``*_seconds``,
``wall_seconds``), the report's figures (PNG) and its line of run time are not compared; in the
report's files each folder's own name is replaced.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd


def _table(folder: Path) -> pd.DataFrame:
    parts = sorted(folder.glob("*.parquet"))
    if not parts:
        return pd.DataFrame()
    table = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
    order = [c for c in ("run", "t") if c in table.columns]
    return table.sort_values(order, kind="stable").reset_index(drop=True) if order else table


def _text(path: Path, folder: Path) -> list[str]:
    """A report file's lines, the result folder's name replaced and the run time left out."""
    lines = path.read_text().replace(str(folder), "RESULTS").splitlines()
    return [line for line in lines if not line.startswith("- run time:")]


def main() -> int:
    old, new = (Path(a) for a in sys.argv[1:3])
    differ = []
    for name in ("summary", "timeseries", "errors"):
        a, b = _table(old / name), _table(new / name)
        try:
            pd.testing.assert_frame_equal(a, b, check_exact=True)
        except AssertionError as exc:
            differ.append(f"{name}: {str(exc).splitlines()[0]}")
        else:
            print(f"{name}: {len(a)} rows, identical")
    ma, mb = (json.loads((f / "manifest.json").read_text()) for f in (old, new))
    for key in ("viability", "calibration", "runs", "done", "failed", "fingerprint"):
        if ma.get(key) != mb.get(key):
            differ.append(f"manifest[{key}] differs")
    for path in sorted((old / "report").rglob("*")):
        if path.suffix in (".md", ".csv", ".json"):
            other = new / "report" / path.relative_to(old / "report")
            if not other.is_file() or _text(path, old) != _text(other, new):
                differ.append(f"report: {path.relative_to(old)} differs")
            else:
                print(f"report: {path.relative_to(old)} identical")
    for line in differ:
        print(line)
    print("identical" if not differ else "DIFFERENT")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
