"""One explicit generator per run: same seed, same tables; another seed, another run."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from colony_abm import run

# One replicate per safety filter, its tables and summary written where argv[1] says.
REPLICATE = """
import json, sys
from pathlib import Path
import colony_abm
out = Path(sys.argv[1])
for safety in ("cbf", "overlap"):
    scenario = colony_abm.load(json.loads(Path(sys.argv[2]).read_text()))
    result = colony_abm.run(scenario, seed=42, overrides={"safety.filter": safety})
    result.timeseries.to_parquet(out / f"{safety}_timeseries.parquet")
    result.events.to_parquet(out / f"{safety}_events.parquet")
    (out / f"{safety}_summary.json").write_text(json.dumps(result.summary))
"""


@pytest.mark.system  # two processes
def test_same_seed_gives_identical_tables_in_two_processes(short, tmp_path):
    """Two fresh interpreters: nothing a first run leaves in a process (a cache, a generator) can make them agree."""
    scenario = tmp_path / "short.json"
    scenario.write_text(json.dumps(short.to_dict()))
    folders = [tmp_path / "a", tmp_path / "b"]
    for folder in folders:
        folder.mkdir()
    running = [subprocess.Popen([sys.executable, "-c", REPLICATE, str(f), str(scenario)]) for f in folders]
    assert [p.wait(timeout=300) for p in running] == [0, 0]
    a, b = folders
    for safety in ("cbf", "overlap"):
        for table in ("timeseries", "events"):
            pd.testing.assert_frame_equal(pd.read_parquet(a / f"{safety}_{table}.parquet"),
                                          pd.read_parquet(b / f"{safety}_{table}.parquet"))
        assert (a / f"{safety}_summary.json").read_text() == (b / f"{safety}_summary.json").read_text()
    here = run(short, seed=42, overrides={"safety.filter": "overlap"})  # and this process agrees with both
    pd.testing.assert_frame_equal(here.events, pd.read_parquet(a / "overlap_events.parquet"))


def test_another_seed_differs(short):
    a, b = run(short, seed=42), run(short, seed=43)
    assert not a.timeseries.equals(b.timeseries)


def test_no_global_random_state_is_used(short):
    import random

    import numpy as np

    random.seed(1)
    np.random.seed(1)
    a = run(short, seed=7)
    random.seed(2)
    np.random.seed(2)
    b = run(short, seed=7)
    pd.testing.assert_frame_equal(a.timeseries, b.timeseries)
