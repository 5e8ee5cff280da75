"""How long `colony-abm meanfield SCENARIO` takes, start to finish, as a user runs it.

Each repeat is a fresh interpreter (imports included) writing to a fresh
folder, with the capacity measurement already in the on-disk cache (the
first, unmeasured run fills it). Reports the median wall and CPU seconds;
with ``--against DIR`` (another checkout of the package) the two are run
interleaved, so that a busy machine slows both alike.

    python experiments/bench_meanfield.py --repeats 9
    python experiments/bench_meanfield.py --against /tmp/old-checkout --repeats 9
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def once(source: Path, scenario: str, extra: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of one command run from ``source``'s package (run from an empty folder: ``-m``
    puts the working folder first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(source)}
    with tempfile.TemporaryDirectory() as folder:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "colony_abm.commands.main", "meanfield", scenario,
                        "--out", str(Path(folder) / "out"), *extra], env=env, check=True, cwd=folder,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="paper")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--against", type=Path, default=None, help="another checkout, run interleaved")
    parser.add_argument("extra", nargs=argparse.REMAINDER, help="more arguments for the command")
    args = parser.parse_args(argv)
    sources = {"this": HERE, **({"against": args.against.resolve()} if args.against else {})}
    for source in sources.values():
        once(source, args.scenario, args.extra)  # fills the capacity cache and Python's bytecode caches
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in sources}
    for _ in range(args.repeats):
        for name, source in sources.items():
            times[name].append(once(source, args.scenario, args.extra))
    for name, rows in times.items():
        walls, cpus = [w for w, _ in rows], [c for _, c in rows]
        print(f"{name} ({sources[name]}): median wall {statistics.median(walls):.2f} s "
              f"(min {min(walls):.2f}, max {max(walls):.2f}), median CPU {statistics.median(cpus):.2f} s "
              f"over {len(rows)} runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
