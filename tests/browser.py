"""A real headless Chromium (Debian's ``chromium``) for page tests, driven by Playwright.

Never ``playwright install``: that downloads a browser, which this project's
machines cannot. Where Chromium is missing the test is skipped, unless
``COLONY_ABM_REQUIRE_BROWSER`` is set (CI sets it), when it fails.
"""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ARTIFACTS = Path(os.environ.get("COLONY_ABM_ARTIFACTS", Path(__file__).resolve().parent.parent / "test-artifacts"))


def require_chromium() -> None:
    """Skip (or, in CI, fail) when no Chromium is installed."""
    if not Path(CHROMIUM).exists():
        message = "Debian's chromium is not installed (apt-get install chromium)"
        if os.environ.get("COLONY_ABM_REQUIRE_BROWSER"):
            pytest.fail(message)
        pytest.skip(message)


@contextmanager
def page(tmp_path: Path):
    """A Playwright page in a fresh headless Chromium profile."""
    require_chromium()
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        try:
            yield browser.new_page(viewport={"width": 1280, "height": 900})
        finally:
            browser.close()
