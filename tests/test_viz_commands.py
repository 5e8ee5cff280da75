"""`colony-abm viz`: bad input is one line and exit 2, before any server starts."""

from __future__ import annotations

import pytest

from colony_abm.commands.main import main


@pytest.mark.parametrize(("args", "field"), [
    (["no_such_preset"], "scenario: unknown preset"),
    (["paper", "--port", "0"], "--port"),
    (["paper", "--port", "70000"], "--port"),
    (["paper", "--seed", "-1"], "--seed"),
    (["paper", "--set", "arena.radius=-3"], "arena.radius"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, field):
    assert main(["viz", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("colony-abm: error: ") and field in err and err.count("\n") == 1


def test_the_viz_settings_reach_the_page(monkeypatch):
    import json

    from colony_abm.commands import viz as commands
    from colony_abm.viz import app

    for name in (app.ENV_VAR, "PYTHONWARNINGS", "SOLARA_CHECK_HOOKS"):  # restored after the test; run_viz sets them
        monkeypatch.setenv(name, "")
    launched = {}
    monkeypatch.setattr("colony_abm.viz.serving.serve", lambda argv: launched.update(argv=argv) or 0)
    assert main(["viz", "paper", "--port", "8899", "--seed", "3", "--set", "robots.count=20"]) == 0
    argv = launched["argv"]
    assert argv[1:4] == ["-m", "solara", "run"] and argv[4] == "colony_abm.viz.app"
    assert argv[argv.index("--port") + 1] == "8899" and argv[argv.index("--host") + 1] == "127.0.0.1"
    settings = json.loads(commands.os.environ[app.ENV_VAR])
    assert settings == {"scenario": "paper", "overrides": {"robots.count": 20}, "seed": 3}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    from small_store import build

    return build(tmp_path_factory.mktemp("viz-store") / "store")


@pytest.mark.parametrize(("args", "field"), [
    (["STORE", "--run", "99"], "--run: "),
    (["STORE", "--run", "ninety"], "--run: "),
    (["STORE", "--set", "robots.count=3"], "viz RESULTS_DIR: the store gives each run's scenario and seed"),
    (["STORE", "--seed", "3"], "viz RESULTS_DIR: the store gives each run's scenario and seed"),
    (["paper", "--run", "3"], "--run: only with a RESULTS_DIR"),
    (["EMPTY"], "holds no experiment"),
])
def test_bad_store_input_is_one_line_and_exit_2(capsys, store, tmp_path, args, field):
    (tmp_path / "empty").mkdir()
    args = [str(store) if a == "STORE" else str(tmp_path / "empty") if a == "EMPTY" else a for a in args]
    assert main(["viz", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("colony-abm: error: ") and field in err and err.count("\n") == 1


def test_a_store_and_its_run_reach_the_page(monkeypatch, store):
    import json

    from colony_abm.commands import viz as commands
    from colony_abm.viz import app

    for name in (app.ENV_VAR, "PYTHONWARNINGS", "SOLARA_CHECK_HOOKS"):
        monkeypatch.setenv(name, "")
    monkeypatch.setattr("colony_abm.viz.serving.serve", lambda argv: 0)
    key = '{"recruit.count":6,"regime":"unreachable","replicate":1}'
    assert main(["viz", str(store), "--run", key, "--port", "8898"]) == 0
    assert json.loads(commands.os.environ[app.ENV_VAR]) == {"store": str(store), "run": 4}
    assert main(["viz", str(store), "--port", "8898"]) == 0
    assert json.loads(commands.os.environ[app.ENV_VAR]) == {"store": str(store), "run": None}


def test_the_served_page_for_a_store_is_the_replay_page(monkeypatch, store):
    import ipyvuetify as v
    import solara

    from colony_abm.viz import app

    monkeypatch.setenv(app.ENV_VAR, f'{{"store": "{store}", "run": 4}}')

    @solara.component
    def App():
        with solara.AppLayout():
            app.Page()

    _, rc = solara.render(App(), handle_error=False)
    stored = [w.widget.children[0] for w in rc.find(v.Html, class_="colony-stored")]
    assert stored[0].startswith("run 4 of small-replay: recruit.count = 6, regime = unreachable, replicate 1")
    rc.close()
