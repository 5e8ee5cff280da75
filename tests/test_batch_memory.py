"""Memory: a 20,000-run experiment without timeseries keeps the parent under 500 MB."""

from __future__ import annotations

import subprocess
import sys

import pytest

LIMIT_MB = 500
EXPERIMENT = """
name = "many"
seed = 3
replicates = 5000
[set]
"time.horizon" = 10.0
"time.steps" = 11
"recruit.time" = 5.0
"recruit.count" = 2
[factors]
"robots.count" = [4, 6, 8, 12]
"""

MEASURE = """
import resource, sys
from colony_abm.batch import execute
outcome = execute(sys.argv[1], sys.argv[2], executor="pool", workers=2)
table = outcome.store.summary()
assert len(table) == 20_000 and table["key"].is_unique and outcome.failed == 0
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


@pytest.mark.slow
def test_twenty_thousand_runs_keep_the_parents_peak_memory_under_500_mb(tmp_path):
    path = tmp_path / "many.toml"
    path.write_text(EXPERIMENT)
    proc = subprocess.run([sys.executable, "-c", MEASURE, str(path), str(tmp_path / "out")],
                          capture_output=True, text=True, check=False, timeout=900)
    assert proc.returncode == 0, proc.stderr
    peak_mb = float(proc.stdout.split()[-1])
    print(f"parent peak RSS over 20,000 runs: {peak_mb:.0f} MB")
    assert peak_mb < LIMIT_MB
