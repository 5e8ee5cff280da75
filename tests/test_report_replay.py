"""The report's replay section: every design point and every failed run with the command that replays it."""

from __future__ import annotations

import shlex

import pytest
from small_store import build

from colony_abm.batch import open_store, replay
from colony_abm.report import load_results
from colony_abm.report.analyses import REGISTRY
from colony_abm.report.base import Context


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    folder = build(tmp_path_factory.mktemp("report-replay") / "store")
    return REGISTRY["replay"]().run(load_results(folder), Context()), open_store(folder)


def replayed(command: str, store) -> replay.StoredRun:
    """The run a command names, found as `colony-abm viz` finds it."""
    words = shlex.split(command)
    assert words[:2] == ["colony-abm", "viz"] and words[2] == str(store.folder) and words[3] == "--run"
    return replay.find(store, words[4])


def test_each_design_point_gives_the_command_replaying_its_first_failure(section):
    result, store = section
    points = dict(result.tables)["Design points: the command replays the point's first failed run, else its first run"]
    summary = store.summary()
    assert len(points) == 4 and points["runs"].sum() == len(summary)
    for _, row in points.iterrows():
        run = replayed(row["replay"], store)
        assert run.factors == {"recruit.count": row["recruit.count"], "regime": row["regime"]}
        same = summary[(summary["recruit.count"] == row["recruit.count"]) & (summary["regime"] == row["regime"])]
        dead = same[~same["survived"]]
        assert row["failed"] == len(dead)
        assert run.index == (dead["run"].min() if len(dead) else same["run"].min())


def test_each_failed_run_is_listed_with_its_time_kind_and_command(section):
    result, store = section
    failed = dict(result.tables)["Failed runs"]
    summary = store.summary()
    assert failed["run"].tolist() == summary.loc[~summary["survived"], "run"].tolist()
    for _, row in failed.iterrows():
        run = replayed(row["replay"], store)
        assert (run.index, run.failure_time, run.failure_kind) == (row["run"], row["failure_time"],
                                                                   row["failure_kind"])
