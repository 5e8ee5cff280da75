"""`colony-abm viz`: bad input is one line and exit 2, before any server starts."""

from __future__ import annotations

import pytest

from colony_abm.cli import main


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

    from colony_abm.viz import app, commands

    for name in (app.ENV_VAR, "PYTHONWARNINGS", "SOLARA_CHECK_HOOKS"):  # restored after the test; run_viz sets them
        monkeypatch.setenv(name, "")
    launched = {}
    monkeypatch.setattr(commands.os, "execv", lambda path, argv: launched.update(argv=argv))
    assert main(["viz", "paper", "--port", "8899", "--seed", "3", "--set", "robots.count=20"]) == 0
    argv = launched["argv"]
    assert argv[1:4] == ["-m", "solara", "run"] and argv[4] == "colony_abm.viz.app"
    assert argv[argv.index("--port") + 1] == "8899" and argv[argv.index("--host") + 1] == "127.0.0.1"
    settings = json.loads(commands.os.environ[app.ENV_VAR])
    assert settings == {"scenario": "paper", "overrides": {"robots.count": 20}, "seed": 3}
