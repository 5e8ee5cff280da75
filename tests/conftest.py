"""Shared fixtures: the paper scenario and short variants of it."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

from colony_abm import load
from colony_abm.core.clock.processes import SAMPLE, At
from colony_abm.core.model import ColonyModel

CHECKOUT = pytest.StashKey[set[str] | None]()
# Measurements cached on disk (colony_abm.runtime.cache) go to a folder of this test run's own, never the
# user's cache: each run measures afresh, and its workers and subprocesses share the folder (inherited).
if "COLONY_ABM_CACHE" not in os.environ:
    os.environ["COLONY_ABM_CACHE"] = tempfile.mkdtemp(prefix="colony-abm-test-cache-")
    OWN_CACHE: str | None = os.environ["COLONY_ABM_CACHE"]
else:
    OWN_CACHE = None
WORKERS = 2  # the default run's processes: the 2 cores it is sized for

# Under CI (CI=true) hypothesis draws the same examples every run, so a submission's CI is the run
# a developer can repeat with CI=true; elsewhere it explores new examples each time.
settings.register_profile("ci", derandomize=True, database=None)
if os.environ.get("CI") == "true":
    settings.load_profile("ci")


def checkout_changes(root: Path) -> set[str] | None:
    """``git status --porcelain`` lines of the checkout at ``root``; None outside a git checkout."""
    if not (root / ".git").exists():
        return None
    try:
        done = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=all"],
                              capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError):
        return None
    return set(done.stdout.splitlines()) if done.returncode == 0 else None


def _is_the_default_run(config: pytest.Config) -> bool:
    """Whether pytest was asked for the default selection: no test paths, no -m, -k or -n of its own."""
    args = [str(a) for a in config.invocation_params.args]
    chosen = any(a in ("-m", "-k", "-n", "--numprocesses") or a.startswith(("-m", "-k", "-n", "--numprocesses="))
                 for a in args)
    return not chosen and not any(not a.startswith("-") for a in args)


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """The default run takes two worker processes (pytest-xdist, one per core of the machine it is sized
    for), each test file on one worker so that its module fixtures are built once; a run of chosen
    tests, or of a marker's (system, slow), stays in one process. Without pytest-xdist: one process."""
    if hasattr(config, "workerinput") or not config.pluginmanager.has_plugin("xdist"):
        return
    if _is_the_default_run(config):
        config.option.numprocesses, config.option.dist = WORKERS, "loadfile"


def pytest_sessionstart(session: pytest.Session) -> None:
    """Note the checkout's state; before workers start (pytest-xdist starts them after this hook), build
    the compiled kernels (or load them) once, so that workers load them from Numba's on-disk cache
    instead of each compiling them (about a minute on a fresh clone)."""
    config = session.config
    config.stash[CHECKOUT] = checkout_changes(Path(config.rootpath))
    workers = getattr(config.option, "numprocesses", None)
    if workers and not hasattr(config, "workerinput") and not config.option.collectonly:
        from colony_abm.core.warm import kernels

        kernels()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """A test run that leaves files in the checkout fails: tests write under ``tmp_path`` only."""
    if OWN_CACHE is not None and not hasattr(session.config, "workerinput"):
        shutil.rmtree(OWN_CACHE, ignore_errors=True)
    before = session.config.stash.get(CHECKOUT, None)
    after = checkout_changes(Path(session.config.rootpath)) if before is not None else None
    left = sorted(after - before) if after is not None and before is not None else []
    if left:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        lines = "\n".join(f"  {line}" for line in left[:20])
        message = f"the tests changed the checkout (a test must write under tmp_path):\n{lines}"
        if reporter is not None:
            reporter.write_line(message, red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session")
def paper():
    """The `paper` preset."""
    return load("paper")


@pytest.fixture(scope="session")
def short(paper):
    """The paper colony over 300 s with dt = 1 s and the human at t = 150 s."""
    return paper.replace({
        "time.horizon": 300.0, "time.steps": 301,
        "human.recruitments": [{"time": 150.0, "count": 6, "choice": "random"}],
        "recording.snapshots": [100.0, 151.0],
    })


@pytest.fixture
def watch():
    """``watch(model, f)`` calls ``f(model, k)`` after each step's events (beside the sampler)."""

    def attach(model: ColonyModel, every_step) -> None:
        def process():
            for k in range(model.n_steps):
                yield At(model.env, model.time_of(k), SAMPLE)
                every_step(model, k)

        model.env.process(process())

    return attach
