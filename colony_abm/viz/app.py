"""The module ``solara run`` serves: the page for the scenario named in the environment.

``colony-abm viz`` validates its arguments, then starts solara on this module
with ``COLONY_ABM_VIZ`` set to JSON ``{"scenario": ..., "overrides": {...},
"seed": ...}``, or ``{"store": FOLDER, "run": KEY or null}`` for a batch
store (:mod:`colony_abm.viz.replay_page`); without it the page shows the
``paper`` preset.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import solara

from colony_abm.config import load
from colony_abm.viz.page import ColonyPage

ENV_VAR = "COLONY_ABM_VIZ"


def _settings() -> dict:
    return json.loads(os.environ.get(ENV_VAR) or "{}")


@solara.component
def Page():
    """Solara's entry point."""
    settings = _settings()
    if settings.get("store"):
        from colony_abm.viz.replay_page import ReplayPage

        return ReplayPage(Path(settings["store"]), settings.get("run"))
    scenario = load(settings.get("scenario", "paper"), settings.get("overrides") or None)
    return ColonyPage(scenario, int(settings.get("seed", 0)))
