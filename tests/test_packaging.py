"""The package as a user installs it: its licence, how to cite it, its types, and a command that answers at once."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml

import colony_abm

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())

# What `colony-abm --help` must not load: the simulation and the libraries it stands on.
HEAVY = ("colony_abm.core", "colony_abm.config.schema", "colony_abm.runs", "numba", "pandas", "mesa", "scipy",
         "matplotlib")


def test_help_loads_neither_the_simulation_nor_its_libraries():
    probe = ("import sys\nfrom colony_abm.commands.main import main\nstatus = main(['--help'])\n"
             f"print(status, [m for m in {HEAVY!r} if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "0 []"


def test_the_api_names_are_there_when_first_used():
    from colony_abm import RunResult, check_mechanism, load, run
    from colony_abm.config.schema import Scenario
    from colony_abm.runs.simulation import run as simulation_run

    assert run is simulation_run and colony_abm.Scenario is Scenario
    assert callable(load) and callable(check_mechanism) and RunResult.__name__ == "RunResult"
    assert set(colony_abm.__all__) <= set(dir(colony_abm))
    with pytest.raises(AttributeError, match="no attribute 'simulate'"):
        _ = colony_abm.simulate  # type: ignore[attr-defined]


def test_the_licence_field_has_the_setuptools_that_reads_it():
    assert PYPROJECT["project"]["license"] == "MIT"  # an SPDX expression: setuptools 77 on (PEP 639)
    assert "setuptools>=77" in PYPROJECT["build-system"]["requires"]
    licence = (ROOT / "LICENSE").read_text()
    assert licence.startswith("MIT License") and "colony_abm developers" in licence


def test_the_package_says_it_is_typed():
    assert (ROOT / "colony_abm" / "py.typed").is_file()
    assert "py.typed" in PYPROJECT["tool"]["setuptools"]["package-data"]["colony_abm"]


def test_the_citation_names_the_software_and_the_paper_it_reproduces():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == PYPROJECT["project"]["version"] and cff["license"] == "MIT"
    (paper,) = cff["references"]
    assert paper["type"] == "conference-paper" and paper["year"] == 2025
    assert paper["title"].startswith("Multi-Robot Task Allocation using Global Games with Negative Feedback")
    assert [(a["family-names"], a["given-names"]) for a in paper["authors"]] == [("Beaver", "Logan E.")]


def test_the_changelog_covers_this_version():
    assert f"## {PYPROJECT['project']['version']}" in (ROOT / "CHANGELOG.md").read_text()
