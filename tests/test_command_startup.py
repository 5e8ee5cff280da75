"""A command's fixed cost: what a batch imports before its pool starts, what a worker imports, how it ends.

The pool's forkserver loads the simulation while the parent reads the experiment, so the parent
starts it before importing anything heavy; a worker imports only what a run calls (SciPy's
statistics, optimisers and quadrature at first use); the pool's workers start together; and the
command's process ends once its atexit handlers have run, without the interpreter's teardown.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import psutil
import pytest

from colony_abm.batch import executors


def _probe(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], capture_output=True,
                          text=True, timeout=120)


def test_the_batch_command_starts_the_forkserver_before_it_imports_the_experiment(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text('scenario = "paper"\nseed = 1\nreplicates = 2\n')
    found = _probe("""
        import sys
        from colony_abm.batch import executors

        class Started(Exception):
            pass

        def start_forkserver():  # what the parent has imported when it starts the server
            print(sorted(m for m in ("colony_abm.batch.experiment", "numpy", "pandas", "scipy", "mesa")
                         if m in sys.modules))
            raise Started

        executors.start_forkserver = start_forkserver
        from colony_abm.commands.main import main
        try:
            main(["batch", sys.argv[1], "--out", sys.argv[2], "--workers", "2"])
        except Started:
            pass
        """, str(spec), str(tmp_path / "out"))
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip() == "[]"


def test_a_worker_running_paper_never_imports_scipy_stats_optimize_or_integrate():
    # the forkserver's preloads, then a run as a worker does it (summary row included)
    found = _probe(f"""
        import sys
        for name in {list(executors.FORKSERVER_PRELOAD)!r}:
            __import__(name)
        from colony_abm.batch.worker import flat
        from colony_abm.runs.simulation import run
        flat(run("paper", seed=3, overrides={{"time.horizon": 60.0, "time.steps": 61}}).summary)
        print(sorted(m for m in ("scipy.stats", "scipy.optimize", "scipy.integrate") if m in sys.modules))
        """)
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip().splitlines()[-1] == "[]"


def test_the_forkserver_preloads_leave_mesa_spaces_and_scipy_linalg_unloaded_the_collector_on_and_objects_frozen():
    found = _probe(f"""
        import gc, sys
        for name in {list(executors.FORKSERVER_PRELOAD)!r}:
            __import__(name)
        print(gc.isenabled(), gc.get_freeze_count() > 100_000, "scipy.spatial" in sys.modules,
              "scipy.linalg.cython_blas" in sys.modules, "scipy.linalg._decomp" in sys.modules)
        import mesa
        from colony_abm.runs.simulation import run
        run("paper", seed=3, overrides={{"time.horizon": 60.0, "time.steps": 61}})
        print("scipy.spatial" in sys.modules)
        space = mesa.experimental.continuous_space.ContinuousSpace  # at first use: SciPy's spatial module
        print(space.__name__, "scipy.spatial" in sys.modules)
        """)
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip().splitlines()[-3:] == ["True True False True False", "False", "ContinuousSpace True"]


def test_after_the_forkserver_preloads_a_run_never_imports_networkx_until_a_graph_is_read():
    found = _probe(f"""
        import sys
        for name in {list(executors.FORKSERVER_PRELOAD)!r}:
            __import__(name)
        from colony_abm.batch.worker import flat
        from colony_abm.runs.simulation import run
        flat(run("paper", seed=3, overrides={{"time.horizon": 60.0, "time.steps": 61}}).summary)
        print("networkx" in sys.modules)
        from colony_abm.core.world import switching
        print(switching.GRAPH.number_of_edges(), "networkx" in sys.modules)
        """)
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip().splitlines()[-2:] == ["False", "7 True"]


def test_after_the_forkserver_preloads_a_run_and_its_summary_leave_pandas_unloaded_until_a_table_is_read():
    found = _probe(f"""
        import sys, types
        for name in {list(executors.FORKSERVER_PRELOAD)!r}:
            __import__(name)
        from colony_abm.batch.worker import flat
        from colony_abm.runs.simulation import run
        result = run("paper", seed=3, overrides={{"time.horizon": 60.0, "time.steps": 61}})
        flat(result.summary)
        print(type(sys.modules["pandas"]) is types.ModuleType, "pyarrow" in sys.modules)
        tables = type(result.timeseries).__name__, type(result.events).__name__
        print(*tables, type(sys.modules["pandas"]) is types.ModuleType)
        """)
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip().splitlines()[-2:] == ["False False", "DataFrame DataFrame True"]


def _environment(names: tuple[str, ...]) -> dict[str, str | None]:
    return {name: os.environ.get(name) for name in names}


def test_a_local_pool_runs_one_thread_libraries_and_leaves_the_parent_environment_alone():
    before = _environment(executors.THREAD_VARIABLES)
    with executors.backend("pool", 1) as found:
        seen = found.executor.submit(_environment, executors.THREAD_VARIABLES).result()
    assert seen == {name: value or "1" for name, value in before.items()}  # the user's setting kept
    assert _environment(executors.THREAD_VARIABLES) == before


def test_start_workers_starts_every_worker_of_a_local_pool_at_once():
    with executors.backend("pool", 2) as found:
        executors.start_workers(found.executor, found.workers)
        me = os.getpid()
        workers = [p for p in psutil.Process(me).children(recursive=True) if p.ppid() != me]
        assert len(workers) == 2  # forked by the forkserver, before any chunk was sent


def test_start_workers_leaves_other_executors_alone():
    serial = executors.SerialExecutor()
    executors.start_workers(serial, 4)  # nothing to start: returns at once


EXITING = """
import atexit
import sys

from colony_abm.commands import main as command


class TornDown:
    def __del__(self):  # runs only in the interpreter's teardown of this module
        print("torn down", flush=True)


KEEP = TornDown()
real = command._dispatch


def dispatch(args):
    atexit.register(print, "atexit ran", flush=True)  # as the pool and temporary folders register theirs
    return real(args)


command._dispatch = dispatch
sys.argv = ["colony-abm", *sys.argv[1:]]
sys.exit(command.main())
"""


@pytest.mark.system
@pytest.mark.parametrize(("argv", "status"), [(["presets"], 0), (["run", "no-such-preset"], 2)])
def test_the_command_ends_with_its_status_after_its_atexit_handlers_without_the_teardown(argv, status):
    ended = _probe(EXITING, *argv)
    assert ended.returncode == status, ended.stderr
    lines = ended.stdout.splitlines()
    assert lines[-1] == "atexit ran" and "torn down" not in lines
    if status == 0:
        assert "paper" in lines  # the command's whole output, flushed
    else:
        assert ended.stderr.count("\n") == 1 and "no-such-preset" in ended.stderr
