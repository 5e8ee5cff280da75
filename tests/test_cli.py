"""The command line: `colony-abm run` writes a run; bad input is one line and exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from colony_abm.commands.main import main

SHORT = ["--set", "time.horizon=120", "--set", "time.steps=121", "--set", "recording.snapshots=[50, 61]",
         "--set", 'human.recruitments=[{time = 60.0, count = 6, choice = "random"}]']


def test_run_writes_the_tables_the_manifest_and_the_figures(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper", "--seed", "3", "--out", str(out), *SHORT]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"timeseries.parquet", "events.parquet", "run.json", "energy.png", "robots.png",
            "switching_system.png", "snapshot_t50.png", "snapshot_t61.png"} <= names
    ts = pd.read_parquet(out / "timeseries.parquet")
    assert list(ts.columns[:10]) == ["t", "colony_energy", "robot_deficit", "system_energy", "theta",
                                     "n_present", "n_active", "n_idle", "n_forage", "n_return"]
    assert {"n_star", "p"} <= set(ts.columns) and len(ts) == 121
    ev = pd.read_parquet(out / "events.parquet")
    assert list(ev.columns) == ["t", "robot", "kind", "from_state", "to_state", "amount"]
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["seed"] == 3 and manifest["scenario"]["time"]["horizon"] == 120.0
    assert {"mesa", "simpy", "numpy", "networkx", "seaborn", "colony_abm"} <= set(manifest["versions"])
    assert {"survived", "t_end", "deliveries"} <= set(manifest["outcome"])
    assert "survived" in capsys.readouterr().out


def test_the_user_is_told_when_the_parameters_break_an_assumption(tmp_path, capsys):
    main(["run", "paper", "--out", str(tmp_path / "r"), "--no-figures", *SHORT])
    assert "note: Assumption 2 fails" in capsys.readouterr().err


@pytest.mark.system  # the command in its own process
@pytest.mark.parametrize(("args", "field"), [
    (["paper", "--set", "arena.radus=3"], "arena.radus: unknown key"),
    (["paper", "--set", "arena.radius=wide"], "arena.radius: must be a number"),
    (["paper", "--set", "arena.radius=-3"], "arena.radius: must be > 0"),
    (["paper", "--set", 'human.recruitments=[{time = 9.0, count = 20}]'], "human.recruitments[0].count"),
    (["nosuchpreset"], "unknown preset 'nosuchpreset'"),
    (["paper", "--set", "arena"], "expected KEY=VALUE"),
])
def test_bad_input_is_one_line_exit_2_no_traceback_no_output_folder(tmp_path, args, field):
    out = tmp_path / "never"
    proc = subprocess.run([sys.executable, "-m", "colony_abm.commands.main", "run", *args, "--out", str(out)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and lines[0].startswith("colony-abm: error:")
    assert "Traceback" not in proc.stderr
    assert not out.exists()


@pytest.mark.system  # the command in its own process
def test_a_reader_that_stops_early_ends_the_command_quietly_with_sigpipes_status():
    child = subprocess.Popen([sys.executable, "-m", "colony_abm.commands.main", "mechanisms"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    child.stdout.close()  # `colony-abm mechanisms | head -0`: nobody reads
    err = child.stderr.read().decode()
    assert child.wait(timeout=60) == 128 + 13
    assert err == ""
