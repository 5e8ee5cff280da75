"""Where a ``colony-abm compare`` spends its wall time: its stages, the workers' busy share, the parent's CPU.

Runs the command given after ``--`` (any colony-abm invocation) and samples, every ``--every``
seconds, the state and CPU time of the command and all its descendants from /proc (Linux). A
process in state R (running or runnable) counts as busy whatever the machine's load, so the
workers' busy share measures the job's structure, not the contention. Stages are told apart by
the labels of the progress lines on stderr (``NAME: viability``, ``NAME: calibration``, ``NAME``;
the report from the runs' last line, all done). Busy workers counts every process under the
command but itself (the pool's workers, and during the report its forked copy). For each stage:
wall seconds, the mean number of busy workers, the workers' and the parent's CPU seconds.

    nice -n 5 .venv/bin/python experiments/trace_compare.py -- compare --replicates 8 --out /tmp/c8

The arguments after ``--`` are colony-abm's; it runs under this interpreter (``PYTHONPATH`` picks the
tree: an old copy's for old against new), with progress lines every ``--lines`` seconds.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

TICK = os.sysconf("SC_CLK_TCK")


@dataclass
class Stage:
    name: str
    start: float
    end: float = 0.0
    samples: int = 0
    busy_workers: float = 0.0  # summed over samples
    parent_cpu: float = 0.0
    worker_cpu: float = 0.0
    lines: list[str] = field(default_factory=list)


def _children() -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as f:
                text = f.read()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2:].split()
        out.setdefault(int(fields[1]), []).append(int(name))
    return out


def _stat(pid: int) -> tuple[str, float] | None:
    try:
        with open(f"/proc/{pid}/stat") as f:
            text = f.read()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], (int(fields[11]) + int(fields[12])) / TICK


def _descendants(root: int) -> list[int]:
    tree = _children()
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        for child in tree.get(pid, []):
            out.append(child)
            todo.append(child)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=float, default=0.05, help="seconds between samples")
    parser.add_argument("--lines", type=float, default=0.5, help="seconds between progress lines")
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    argv = args.command[1:] if args.command[:1] == ["--"] else args.command
    wrapper = ("import sys; import colony_abm.batch.progress as p; p.EVERY = float(sys.argv[1]); "
               "from colony_abm.commands.main import main; sys.argv[1:2] = []; sys.exit(main())")
    command = [sys.executable, "-c", wrapper, str(args.lines), *argv]
    t0 = time.monotonic()
    proc = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    stages = [Stage("start", 0.0)]
    lock = threading.Lock()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            sys.stderr.write(line)
            label: str | None
            if ": viability" in line:
                label = "viability"
            elif ": calibration" in line:
                label = "calibration"
            elif "runs/s" in line:
                done, _, total = line.split(": ", 1)[1].split(" ", 1)[0].partition("/")
                label = "report" if done == total else "runs"
            else:
                label = None
            with lock:
                if label and stages[-1].name != label:
                    stages[-1].end = time.monotonic() - t0
                    stages.append(Stage(label, stages[-1].end))
                stages[-1].lines.append(line.strip())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    cpu: dict[int, float] = {}
    while proc.poll() is None:
        now = time.monotonic() - t0
        parent = _stat(proc.pid)
        kids = _descendants(proc.pid)
        states = {pid: s for pid in kids if (s := _stat(pid)) is not None}
        with lock:
            stage = stages[-1]
            stage.samples += 1
            # the workers: children of the forkserver (grandchildren of the command) or direct pool children
            busy = sum(1 for pid, (state, _) in states.items() if state == "R")
            stage.busy_workers += busy
            if parent is not None:
                stage.parent_cpu += parent[1] - cpu.get(proc.pid, parent[1])
                cpu[proc.pid] = parent[1]
            for pid, (_, seconds) in states.items():
                stage.worker_cpu += seconds - cpu.get(pid, 0.0)
                cpu[pid] = seconds
        time.sleep(max(0.0, args.every - (time.monotonic() - t0 - now)))
    reader.join()
    stages[-1].end = time.monotonic() - t0
    print(f"{'stage':<12} {'wall s':>8} {'busy workers':>13} {'worker cpu s':>13} {'parent cpu s':>13}")
    for stage in stages:
        mean = stage.busy_workers / stage.samples if stage.samples else float("nan")
        print(f"{stage.name:<12} {stage.end - stage.start:8.1f} {mean:13.2f} {stage.worker_cpu:13.1f} "
              f"{stage.parent_cpu:13.1f}")
    print(f"total wall {stages[-1].end:.1f} s, exit {proc.returncode}")


if __name__ == "__main__":
    main()
