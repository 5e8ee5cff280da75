"""Where Numba keeps the compiled kernels (colony_abm.runtime.compiled_cache): a folder per version of the code."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from colony_abm.runtime import compiled_cache


def _package(tmp_path: Path) -> Path:
    root = tmp_path / "pkg"
    for name, text in {"core/kernel.py": "from numba import njit\n", "core/codes.py": "IDLE = 0\n",
                       "report/text.py": "TITLE = 'x'\n", "runs/fast.py": "import numba\n"}.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_any_change_to_compiled_code_or_what_it_reads_gives_a_new_fingerprint(tmp_path) -> None:
    root = _package(tmp_path)
    first = compiled_cache.fingerprint(root)
    (root / "core" / "codes.py").write_text("IDLE = 1\n")  # a constant a kernel freezes when compiled
    second = compiled_cache.fingerprint(root)
    (root / "runs" / "fast.py").write_text("import numba  # edited\n")
    assert len({first, second, compiled_cache.fingerprint(root)}) == 3


def test_a_change_elsewhere_keeps_the_compiled_kernels(tmp_path) -> None:
    root = _package(tmp_path)
    first = compiled_cache.fingerprint(root)
    (root / "report" / "text.py").write_text("TITLE = 'y'\n")
    assert compiled_cache.fingerprint(root) == first


def _numba_cache_dir(env: dict[str, str]) -> str:
    code = "import colony_abm, numba; print(numba.config.CACHE_DIR)"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_importing_the_package_points_numba_at_this_codes_folder(tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"XDG_CACHE_HOME": str(tmp_path)}
    expected = tmp_path / "colony_abm" / "numba" / compiled_cache.fingerprint()
    assert _numba_cache_dir(env) == str(expected) and expected.is_dir()


def test_a_users_numba_cache_dir_is_left_alone(tmp_path) -> None:
    env = dict(os.environ) | {"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "XDG_CACHE_HOME": str(tmp_path)}
    assert _numba_cache_dir(env) == str(tmp_path / "mine")
    assert not (tmp_path / "colony_abm").exists()


def test_only_the_newest_folders_are_kept(tmp_path) -> None:
    parent = tmp_path / "numba"
    for k in range(compiled_cache.KEEP + 2):
        (parent / f"f{k}").mkdir(parents=True)
        os.utime(parent / f"f{k}", (k, k))
    compiled_cache._prune(parent)
    assert sorted(p.name for p in parent.iterdir()) == [f"f{k}" for k in range(2, compiled_cache.KEEP + 2)]


def test_a_folder_a_live_process_uses_is_kept_however_old(tmp_path) -> None:
    import socket

    parent = tmp_path / "numba"
    for k in range(compiled_cache.KEEP + 2):
        (parent / f"f{k}").mkdir(parents=True)
    host = socket.gethostname()
    (parent / "f0" / f"{compiled_cache.MARK}{host}-{os.getpid()}").touch()        # this test: alive
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (parent / "f1" / f"{compiled_cache.MARK}{host}-{ended.stdout.strip()}").touch()  # a process that ended
    for k in range(compiled_cache.KEEP + 2):
        os.utime(parent / f"f{k}", (k, k))
    compiled_cache._prune(parent)
    assert sorted(p.name for p in parent.iterdir()) == ["f0", *[f"f{k}" for k in range(2, compiled_cache.KEEP + 2)]]


def test_a_process_marks_its_folder_and_forgets_the_marks_of_ended_ones(tmp_path) -> None:
    import socket

    where = tmp_path / "f"
    where.mkdir()
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = where / f"{compiled_cache.MARK}{socket.gethostname()}-{ended.stdout.strip()}"
    stale.touch()
    compiled_cache._mark(where)
    assert [p.name for p in where.iterdir()] == [f"{compiled_cache.MARK}{socket.gethostname()}-{os.getpid()}"]


def test_without_a_writable_cache_folder_numba_keeps_its_own_rule(tmp_path) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"XDG_CACHE_HOME": str(blocked)}
    assert _numba_cache_dir(env) == ""  # the import works; Numba caches beside the sources, as it does by itself
