"""Every bad input refused cleanly: exit 2, one line naming the file or field, no traceback, nothing written.

One case per class of defect found in issue 14 (the fuzz suite generates
many more of each class: tests/test_fuzz_contract.py).
"""

from __future__ import annotations

import shutil
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from contract import refused

from colony_abm.batch import run_experiment

TINY = 'seed = 1\nreplicates = 2\n[set]\n"time.horizon" = 30.0\n"time.steps" = 31\n'
FILES = {
    "binary.toml": b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\xff\xfe",
    "utf16.toml": 'name = "x"\n[arena]\nradius = 40.0\n'.encode("utf-16"),
    "latin1.toml": 'name = "caf\xe9"\n'.encode("latin-1"),
    "invalid.toml": b"[arena\nradius = = 3\n",
    "exp.toml": TINY.encode(),
    "exp_wide.toml": (TINY + "[factors]\n" + "".join(
        f'"mechanism.params.p{i}" = {list(range(100))}\n' for i in range(5))).encode(),
    "exp_range.toml": (TINY + '[factors]\n"robots.count" = {from = 0, to = 1e9}\n').encode(),
    "exp_both.toml": (TINY + '"arena.radius" = 40.0\n[factors]\n"arena.radius" = [20.0, 30.0]\n').encode(),
    "recipe_types.toml": b'title = 3\nanalyses = "failure"\n',
    "recipe_options.toml": b'options = {failure = 3}\n',
    "a_file": b"not a folder",
}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A small finished store to corrupt."""
    folder = tmp_path_factory.mktemp("store") / "store"
    path = folder.parent / "exp.toml"
    path.write_text(TINY)
    run_experiment(path, folder, executor="serial")
    return folder


@pytest.fixture
def here(tmp_path, monkeypatch, store):
    """A working folder holding the bad files and broken copies of the store."""
    monkeypatch.chdir(tmp_path)
    for name, data in FILES.items():
        (tmp_path / name).write_bytes(data)
    part = "summary/part-000001.parquet"
    for name, corrupt in BROKEN.items():
        copy = tmp_path / name
        shutil.copytree(store, copy)
        corrupt(copy, copy / part)
    return tmp_path


def _truncate(folder, part):
    part.write_bytes(part.read_bytes()[:200])


def _empty(folder, part):
    part.write_bytes(b"")


def _foreign(folder, part):
    pq.write_table(pa.table({"x": [1, 2]}), part)


def _manifest(folder, part):
    (folder / "manifest.json").write_text("{not json")


def _manifest_kind(folder, part):
    (folder / "manifest.json").write_text('["a list"]')


def _linked_errors(folder, part):
    outside = folder.parent / f"{folder.name}-outside"
    outside.mkdir()
    (outside / "precious.txt").write_text("keep me")
    shutil.rmtree(folder / "errors")
    (folder / "errors").symlink_to(outside, target_is_directory=True)


def _linked_report(folder, part):
    (folder / "report").mkdir()
    (folder / "report" / "report.html").symlink_to(folder.parent / "victim.html")


BROKEN = {"truncated": _truncate, "empty": _empty, "foreign": _foreign, "bad_manifest": _manifest,
          "list_manifest": _manifest_kind, "linked": _linked_errors, "report_link": _linked_report}

CASES = {
    # files that are not UTF-8 TOML, through every command that reads one
    "run binary": (["run", "binary.toml"], "binary.toml is not a text file"),
    "run utf-16": (["run", "utf16.toml"], "utf16.toml is not a text file"),
    "run latin-1": (["run", "latin1.toml"], "latin1.toml is not UTF-8 text"),
    "run invalid toml": (["run", "invalid.toml"], "invalid.toml is not valid TOML"),
    "batch binary": (["batch", "binary.toml", "--out", "o"], "binary.toml is not a text file"),
    "compare invalid toml": (["compare", "--experiment", "invalid.toml", "--out", "o"], "invalid.toml"),
    "compare utf-16": (["compare", "--experiment", "utf16.toml", "--out", "o"], "utf16.toml"),
    "viz binary": (["viz", "binary.toml"], "binary.toml"),
    "animate utf-16": (["animate", "utf16.toml", "--out", "a.gif"], "utf16.toml"),
    # recipes
    "report recipe types": (["report", "truncated", "--recipe", "recipe_types.toml"], "recipe.title"),
    "report recipe options": (["report", "truncated", "--recipe", "recipe_options.toml"], "recipe.options"),
    "report recipe missing": (["report", "truncated", "--recipe", "missing.toml"], "no such file"),
    "report recipe binary": (["report", "truncated", "--recipe", "binary.toml"], "binary.toml"),
    "compare recipe missing": (["compare", "--recipe", "missing.toml"], "--recipe: no such file"),
    # stores: manifests and Parquet parts
    "report bad manifest": (["report", "bad_manifest"], "manifest.json is not valid JSON"),
    "report list manifest": (["report", "list_manifest"], "must hold a JSON object"),
    "report truncated part": (["report", "truncated"], "is not a readable Parquet part"),
    "report empty part": (["report", "empty"], "is not a readable Parquet part"),
    "report foreign part": (["report", "foreign"], "is not a part of this store"),
    "resume truncated part": (["batch", "exp.toml", "--out", "truncated", "--resume"], "Parquet part"),
    "resume bad manifest": (["batch", "exp.toml", "--out", "bad_manifest", "--resume"], "manifest.json"),
    "resume linked errors": (["batch", "exp.toml", "--out", "linked", "--resume"], "is a symlink"),
    "report linked errors": (["report", "linked"], "is a symlink"),
    "compare linked report page": (["compare", "--experiment", "exp.toml", "--out", "report_link"], "is a symlink"),
    # numbers: non-finite or absurd, scalars and list elements
    "snapshots nan": (["run", "paper", "--set", "recording.snapshots=[nan]"], "recording.snapshots[0]"),
    "costs nan": (["run", "paper", "--set", f"robots.costs=[{'1.0, ' * 11}nan]"], "robots.costs[11]"),
    "speeds inf": (["run", "paper", "--set", f"robots.speeds=[{'1.0, ' * 11}inf]"], "robots.speeds[11]"),
    "thresholds nan": (["run", "paper", "--set", "mechanism.name=response_threshold", "--set",
                        f"mechanism.params.thresholds=[{'0.5, ' * 11}nan]"], "thresholds[11]"),
    "capacity 1e308": (["run", "paper", "--set", "energy.capacity=1e308"], "energy.capacity"),
    "radius -inf": (["run", "paper", "--set", "arena.radius=-inf"], "arena.radius"),
    # sizes, before anything is allocated
    "steps 1e12": (["run", "paper", "--set", "time.steps=1000000000000"], "COLONY_ABM_MAX_STEPS"),
    "paper@1e9": (["run", "paper@1000000000"], "COLONY_ABM_MAX_ROBOTS"),
    "paper@1e7": (["run", "paper@10000000"], "COLONY_ABM_MAX_ROBOTS"),
    "game robots 1e9": (["game", "negative_feedback", "--robots", "1000000000"], "COLONY_ABM_MAX_GAME_ROBOTS"),
    "grid 5 x 100": (["batch", "exp_wide.toml", "--out", "o"], "COLONY_ABM_MAX_POINTS"),
    "range to 1e9": (["batch", "exp_range.toml", "--out", "o"], "COLONY_ABM_MAX_LEVELS"),
    "factor also in set": (["batch", "exp_both.toml", "--out", "o"], "set.arena.radius: also a factor"),
    # --out, checked before any work
    "run out is a file": (["run", "paper", "--out", "a_file"], "not a folder"),
    "run out uncreatable": (["run", "paper", "--out", "a_file/sub"], "a_file is not a folder"),
    "run out not empty": (["run", "paper", "--out", "truncated"], "--force"),
    "batch out is a file": (["batch", "exp.toml", "--out", "a_file"], "not a folder"),
    "batch out uncreatable": (["batch", "exp.toml", "--out", "a_file/sub"], "a_file is not a folder"),
    "animate out uncreatable": (["animate", "paper", "--out", "a_file/x.gif"], "--out"),
    "game out is a file": (["game", "negative_feedback", "--out", "a_file"], "not a folder"),
    "report out is a file": (["report", "truncated", "--out", "a_file"], "not a folder"),
    "name escapes": (["run", "paper", "--set", 'name="x/../../../escape"'], "name: must be one path component"),
    # flags
    "compare replicates 0": (["compare", "--replicates", "0"], "--replicates"),
    "compare workers 0": (["compare", "--workers", "0"], "--workers"),
    "compare workers -1": (["compare", "--workers", "-1"], "--workers"),
    "compare scheduler empty": (["compare", "--scheduler", ""], "--scheduler"),
    "batch workers 0": (["batch", "exp.toml", "--out", "o", "--workers", "0"], "--workers"),
    "batch timeout nan": (["batch", "exp.toml", "--out", "o", "--scheduler", "tcp://127.0.0.1:1",
                           "--connect-timeout", "nan"], "--connect-timeout"),
    "batch scheme": (["batch", "exp.toml", "--out", "o", "--scheduler", "foo://127.0.0.1:1"], "unknown scheme"),
    "batch scheduler empty": (["batch", "exp.toml", "--out", "o", "--scheduler", ""], "--scheduler"),
    "animate fps nan": (["animate", "paper", "--out", "a.gif", "--fps", "nan"], "--fps"),
    "animate dpi 100000": (["animate", "paper", "--out", "a.gif", "--dpi", "100000"], "--dpi"),
    "animate frames 1e9": (["animate", "paper", "--out", "a.gif", "--frames", "1000000000"], "--frames"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_refused_cleanly(case, here, capsys):
    argv, says = CASES[case]
    start = time.monotonic()
    err = refused(argv, capsys, here)
    assert says in err, err
    assert time.monotonic() - start < 20, "refused only after working"


def test_a_refused_resume_leaves_the_linked_folder_alone(here, capsys):
    refused(["batch", "exp.toml", "--out", "linked", "--resume"], capsys, here)
    assert (here / "linked-outside" / "precious.txt").read_text() == "keep me"


def test_a_non_dask_listener_is_exit_2_within_the_deadline(here, capsys):
    import socket

    with socket.socket() as silent:  # accepts (the kernel's backlog) and never answers
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        start = time.monotonic()
        err = refused(["batch", "exp.toml", "--out", "o", "--scheduler", address, "--connect-timeout", "1"],
                      capsys, here)
    assert time.monotonic() - start < 5 and "no Dask scheduler answered" in err
