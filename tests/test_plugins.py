"""Plug-ins: a mechanism named ``package.module:Class`` runs everywhere; an instance runs as given; built once."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import plugin_mechanism
import pytest
from plugin_mechanism import Quota

import colony_abm
from colony_abm.batch import open_store
from colony_abm.commands.main import main
from colony_abm.core.model import ColonyModel
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.utilities import MonotoneUtility

HERE = Path(__file__).parent
SHORT = {"time.horizon": 120.0, "time.steps": 121, "human.recruitments": [{"time": 60.0, "count": 6}]}
PLUGIN = "plugin_mechanism:Quota"
EXPERIMENT = f"""name = "plugin"
seed = 3
replicates = 2
[set]
"time.horizon" = 120.0
"time.steps" = 121
"recruit.time" = 60.0
[factors]
mechanism = [{{name = "{PLUGIN}", params = {{rate = 0.3}}}}, "{PLUGIN}", "negative_feedback"]
"""


def test_a_scenario_names_a_mechanism_of_its_own_by_module_and_class():
    result = colony_abm.run("paper", seed=1, overrides={**SHORT, "mechanism.name": PLUGIN,
                                                          "mechanism.params": {"quota": 2.0}})
    assert result.scenario.mechanism.name == PLUGIN
    drafts = result.events[result.events["kind"] == "draft"]
    assert len(drafts) > 0
    assert result.timeseries["n_star"].max() == 2.0  # the plug-in's own equilibrium, quota = 2


@pytest.mark.parametrize(("name", "message"), [
    ("no_such_module:Quota", "mechanism.name: cannot import 'no_such_module' for 'no_such_module:Quota'"),
    ("plugin_mechanism:Missing", "mechanism.name: module 'plugin_mechanism' has no 'Missing'"),
    ("plugin_mechanism:not_a_mechanism", "mechanism.name: 'plugin_mechanism:not_a_mechanism' is not a mechanism"),
])
def test_a_plugin_that_cannot_be_used_is_one_line_naming_the_field(name, message):
    with pytest.raises(ScenarioError, match="^" + message.replace("(", r"\(")):
        colony_abm.load("paper", {"mechanism.name": name})


def test_a_plugins_unknown_parameter_is_named_with_the_known_ones():
    with pytest.raises(ScenarioError, match=r"^mechanism.params.speed: unknown parameter of plugin_mechanism:Quota "
                                            r"\(known: quota, rate, alarm\)"):
        colony_abm.load("paper", {"mechanism.name": PLUGIN, "mechanism.params": {"speed": 1.0}})


def test_a_run_builds_its_mechanism_once_from_the_api_and_from_the_command(tmp_path, capsys):
    fresh = {"mechanism.name": PLUGIN, "mechanism.params": {"rate": 0.2718}}  # parameters no test built before
    plugin_mechanism.BUILT.clear()
    colony_abm.run("paper", seed=1, overrides={**SHORT, **fresh})
    assert [m.rate for m in plugin_mechanism.BUILT] == [0.2718]
    plugin_mechanism.BUILT.clear()
    assert main(["run", "paper", "--no-figures", "--out", str(tmp_path / "run"), "--set", "time.horizon=120",
                 "--set", "time.steps=121", "--set", f"mechanism.name={PLUGIN}",
                 "--set", "mechanism.params.rate=0.3141"]) == 0
    assert [m.rate for m in plugin_mechanism.BUILT] == [0.3141]


def test_a_mechanism_instance_runs_with_the_users_own_function():
    exponential = MonotoneUtility(function=lambda n: math.exp(-(n + 1.0)), f_infinity=0.0)
    linear = MonotoneUtility(function=lambda n: -0.1 * n)
    by_name = colony_abm.run("paper", seed=4, overrides={"mechanism.name": "monotone_utility"})
    same = colony_abm.run("paper", seed=4, mechanism=exponential)
    other = colony_abm.run("paper", seed=4, mechanism=linear)
    pd.testing.assert_frame_equal(same.timeseries, by_name.timeseries)
    pd.testing.assert_frame_equal(same.events, by_name.events)
    assert not other.timeseries["n_active"].equals(by_name.timeseries["n_active"])
    assert same.scenario.mechanism.name == "monotone_utility"
    assert same.scenario.mechanism.params == {"f_infinity": 0.0}  # what a scenario can hold of it


def test_the_model_takes_an_instance_or_a_name_and_the_scenario_describes_it():
    model = ColonyModel("paper", seed=0, mechanism=Quota(quota=3.0))
    assert model.mechanism == Quota(quota=3.0)
    assert (model.scenario.mechanism.name, model.scenario.mechanism.params) == (PLUGIN, {"quota": 3.0})
    named = ColonyModel("paper", seed=0, mechanism="positive_feedback")
    assert named.scenario.mechanism.name == "positive_feedback" and named.mechanism.name == "positive_feedback"


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    path = tmp_path_factory.mktemp("plugin") / "plugin.toml"
    path.write_text(EXPERIMENT)
    return path


@pytest.fixture(scope="module")
def serial_table(experiment, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "out"
    assert main(["batch", str(experiment), "--out", str(out), "--workers", "1"]) == 0
    table = open_store(out).summary()
    levels = {'{"name": "plugin_mechanism:Quota", "params": {"rate": 0.3}}', PLUGIN, "negative_feedback"}
    assert len(table) == 6 and set(table["mechanism"]) == levels
    return table


@pytest.mark.system  # the command in its own process
def test_the_command_runs_a_plugin_on_the_local_pool_as_in_one_process(experiment, serial_table, tmp_path):
    """As a user runs it: the module found through PYTHONPATH, in every pool worker."""
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    command = Path(sys.executable).with_name("colony-abm")
    done = subprocess.run([str(command), "batch", str(experiment), "--out", str(out), "--workers", "2"],
                          env=env, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    pd.testing.assert_frame_equal(open_store(out).summary(), serial_table)


@pytest.mark.system  # the command in its own process
def test_the_command_runs_a_plugin_on_a_dask_local_cluster_as_in_one_process(experiment, serial_table, tmp_path):
    out = tmp_path / "out"
    assert main(["batch", str(experiment), "--out", str(out), "--dask-local", "2"]) == 0
    pd.testing.assert_frame_equal(open_store(out).summary(), serial_table)
