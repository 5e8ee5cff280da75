"""A deferred module runs its code at the first read of one of its attributes, and is then the plain module."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from colony_abm.runtime import deferred


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A package ``pkg`` whose ``__init__`` imports its subpackage ``heavy`` (which logs its execution)."""
    root = tmp_path / "pkg"
    (root / "heavy").mkdir(parents=True)
    (root / "__init__.py").write_text("import pkg.heavy as heavy\nfrom pkg.light import VALUE\n")
    (root / "light.py").write_text("VALUE = 1\n")
    (root / "log.py").write_text("RAN = []\n")
    (root / "heavy" / "__init__.py").write_text(textwrap.dedent("""
        from pkg import log
        log.RAN.append("heavy")
        ANSWER = 42
        """))
    (root / "heavy" / "part.py").write_text("from pkg import log\nlog.RAN.append('part')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield
    for name in [m for m in sys.modules if m == "pkg" or m.startswith("pkg.")]:
        del sys.modules[name]


def test_importing_the_package_binds_the_stand_in_without_running_it(package):
    assert deferred.defer("pkg", ["heavy"]) == ["pkg.heavy"]
    assert "pkg" not in sys.modules  # the package was found, not imported
    import pkg
    from pkg import log

    assert pkg.VALUE == 1 and log.RAN == []


def test_the_first_attribute_read_runs_it_once_and_it_becomes_a_plain_module(package):
    deferred.defer("pkg", ["heavy"])
    import pkg
    from pkg import log

    assert pkg.heavy.ANSWER == 42
    assert pkg.heavy.ANSWER == 42
    assert log.RAN == ["heavy"]
    assert type(pkg.heavy) is type(sys) and sys.modules["pkg.heavy"] is pkg.heavy


def test_importing_a_submodule_runs_the_package_first(package):
    deferred.defer("pkg", ["heavy"])
    import pkg.heavy.part
    from pkg import log

    assert log.RAN == ["heavy", "part"]
    assert pkg.heavy.part is sys.modules["pkg.heavy.part"]


def test_a_module_already_imported_or_missing_is_left_alone(package):
    import pkg.heavy

    assert deferred.defer("pkg", ["heavy", "absent"]) == []
    assert sys.modules["pkg.heavy"] is pkg.heavy
    assert deferred.defer("no_such_package_here", ["x"]) == []


def test_alone_a_deferred_package_s_submodule_imports_without_it(package):
    assert deferred.defer("pkg", ["heavy"], alone=True) == ["pkg.heavy"]
    import pkg.heavy.part
    from pkg import log

    assert log.RAN == ["part"]
    assert pkg.heavy.ANSWER == 42 and log.RAN == ["part", "heavy"]


def test_a_top_level_package_is_deferred_until_an_attribute_or_a_submodule_is_read(package):
    assert deferred.defer_package("pkg")
    import pkg

    assert type(pkg) is not type(sys)  # bound, not run: pkg/__init__ would have imported pkg.light
    assert "pkg.light" not in sys.modules
    import pkg.heavy.part  # reads pkg.__path__: the package runs first, then its submodules
    from pkg import log

    assert pkg.VALUE == 1 and log.RAN == ["heavy", "part"] and type(pkg) is type(sys)


def test_a_top_level_package_already_imported_missing_or_dotted_is_left_alone(package):
    import pkg

    assert not deferred.defer_package("pkg") and sys.modules["pkg"] is pkg
    assert not deferred.defer_package("no_such_package_here")
    assert not deferred.defer_package("pkg.heavy")


def test_a_deferred_package_s_submodule_that_its_own_code_imports_runs_once():
    # pandas' __init__ imports pandas.core.frame: importing that first must not make a second DataFrame
    found = subprocess.run([sys.executable, "-c", textwrap.dedent("""
        from colony_abm.runtime import deferred
        assert deferred.defer_package("pandas")
        import pandas.core.frame as frame
        import pandas
        print(pandas.DataFrame is frame.DataFrame, pandas.core.frame is frame, frame.__spec__.name)
        """)], capture_output=True, text=True, timeout=60)
    assert found.returncode == 0, found.stderr
    assert found.stdout.split() == ["True", "True", "pandas.core.frame"]
