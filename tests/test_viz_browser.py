"""End to end: `colony-abm viz` served on loopback, driven in Debian's headless chromium.

The test starts the server on a free port, waits for it, drives the page
with playwright (its Python package only; the browser is /usr/bin/chromium,
never one that playwright downloads), and stops the server. Screenshots are
kept under the test's tmp path; with COLONY_ABM_SCREENSHOTS=DIR they are also
copied to DIR (that is how docs/ gets the README's pictures).

Without chromium the test skips locally, and fails where
COLONY_ABM_REQUIRE_BROWSER is set (as .ci/run sets it).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytestmark = [pytest.mark.browser, pytest.mark.system]

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SERVER_START_S = 120
VIEWPORT = {"width": 1400, "height": 900}
WIDE = {"width": 1800, "height": 1000}  # the replay's arena and plots side by side


def _require_browser():
    reason = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        reason = "the playwright Python package is not installed (pip install -e '.[test]')"
    if reason is None and not CHROMIUM.exists():
        reason = f"{CHROMIUM} is missing (apt-get install -y chromium)"
    if reason is not None:
        if os.environ.get("COLONY_ABM_REQUIRE_BROWSER"):
            pytest.fail(f"browser test required but {reason}")
        pytest.skip(reason)
    return sync_playwright


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _serving(tmp_path: Path, *args: str):
    """`colony-abm viz ARGS` in ``tmp_path`` on a free loopback port; yields its URL, stops it afterwards."""
    port = _free_port()
    log = (tmp_path / "server.log").open("w")
    command = [sys.executable, "-m", "colony_abm.commands.main", "viz", *args, "--port", str(port)]
    proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp_path)
    url = f"http://127.0.0.1:{port}/"
    try:
        _wait_for(url, proc, tmp_path / "server.log")
        yield url
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()


@pytest.fixture
def server(tmp_path):
    """`colony-abm viz paper` with the scenario's own recruitment switched off, so that any robots
    that leave are those the test's button took."""
    with _serving(tmp_path, "paper", "--set", "human.recruitments=[]") as url:
        yield url


def _quiet(log: Path) -> None:
    """The server's terminal shows no upgrade prompt, no cookie or hooks warning."""
    text = log.read_text()
    for noise in ("Cookies with samesite", "UserWarning", "New version of Solara", "upgrade"):
        assert noise not in text, f"the server printed {noise!r}:\n{text}"


def _wait_for(url: str, proc: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + SERVER_START_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"the viz server exited with {proc.returncode}:\n{log.read_text()}")
        with contextlib.suppress(OSError), urllib.request.urlopen(url, timeout=5) as response:
            if response.status == 200:
                return
        time.sleep(0.5)
    pytest.fail(f"the viz server did not answer within {SERVER_START_S} s:\n{log.read_text()}")


def _status(page, prefix: str) -> str:
    """The status line starting with ``prefix``; "" while the page is re-rendering it.

    A wait on the page is bounded by its caller's own deadline, not by playwright's 30 s
    for one locator: the card is redrawn after a recruitment, and a busy machine may take long.
    """
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        return page.locator(".colony-status", has_text=prefix).first.inner_text(timeout=5_000)
    except PlaywrightTimeout:
        return ""


def _time(page) -> float:
    """The clock the page shows (-1 while it is re-rendering)."""
    shown = re.match(r"t = ([\d.]+) s", _status(page, "t ="))
    return float(shown.group(1)) if shown else -1.0


def _wait_until(page, condition, timeout_s: float, what: str, shot: Path) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.25)
    page.screenshot(path=str(shot))
    shown = page.locator(".colony-status").all_inner_texts()
    pytest.fail(f"timed out after {timeout_s} s waiting for {what}; the page shows {shown} ({shot})")


def _ended(page) -> bool:
    return page.locator(".colony-status", has_text="the colony").count() > 0


def _stop_playing(page, shot: Path) -> None:
    """Press pause, unless the colony has ended: then Mesa disables the button itself."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    pause = page.get_by_role("button", name="❚❚")

    def paused_or_ended() -> bool:
        if _ended(page) or not pause.is_enabled():
            return _ended(page)
        try:
            pause.click(timeout=2_000)
            page.get_by_role("button", name="▶").wait_for(timeout=30_000)
        except PlaywrightTimeout:  # the colony ended between the look and the click
            return False
        return True

    _wait_until(page, paused_or_ended, 60, "the page to pause or show the colony's end", shot)


def _pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _keep(path: Path) -> None:
    folder = os.environ.get("COLONY_ABM_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(folder) / path.name)


@contextlib.contextmanager
def _opened(p, url: str, profile: Path):
    """The page at ``url`` in a fresh chromium profile, once it shows its 12 robots; the browser closed after."""
    browser = p.chromium.launch_persistent_context(str(profile), executable_path=str(CHROMIUM), headless=True,
                                                   args=CHROMIUM_ARGS, viewport=VIEWPORT)
    try:
        page = browser.new_page()
        page.goto(url)
        page.locator(".colony-status", has_text="robots present: 12").wait_for(timeout=90_000)
        yield page
    finally:
        browser.close()


def test_play_moves_the_robots_and_recruit_takes_them_away(server, tmp_path):
    sync_playwright = _require_browser()
    with sync_playwright() as p, _opened(p, server, tmp_path / "profile") as page:
        arena = page.locator(".colony-arena img")
        arena.wait_for(timeout=30_000)
        before = arena.screenshot(path=str(tmp_path / "arena_t0.png"))
        assert _time(page) == 0.0

        page.get_by_role("button", name="▶").click()
        timeout_shot = tmp_path / "timed_out.png"
        _wait_until(page, lambda: _time(page) >= 15.0, 120, "the clock to pass t = 15 s while playing",
                    timeout_shot)
        after = arena.screenshot(path=str(tmp_path / "arena_playing.png"))
        changed = np.abs(_pixels(before) - _pixels(after)).sum(axis=2) > 0
        assert changed.mean() > 0.001, "the robots did not move between the two screenshots"

        _wait_until(page, lambda: _time(page) >= 120.0, 300, "the clock to pass t = 120 s", timeout_shot)
        page.screenshot(path=str(tmp_path / "viz_playing.png"))
        assert _status(page, "robots present") == "robots present: 12"
        # Recruit while playing: the click used to render on while the play thread marked a new pass
        # in each, until reacton gave up ("Too many renders"; issue 18, colony_abm.viz.pacing)
        clicked_at = _time(page)
        page.get_by_role("button", name="Recruit 6 now").click()
        # the browser may show the server's steps late, but once taken, 6 robots stay taken
        _wait_until(page, lambda: _status(page, "robots present") == "robots present: 6", 120,
                    "the robots present to drop from 12 to 6", timeout_shot)
        recruited_at = _time(page)
        # and time keeps moving, without a pause or a second press
        _wait_until(page, lambda: _time(page) >= max(clicked_at, recruited_at) + 20.0 or _ended(page), 60,
                    "the clock to move on 20 s after the recruitment, still playing", timeout_shot)
        # more history for the screenshot (the colony of 6 may also fail: then the clock stops)
        _wait_until(page, lambda: _time(page) >= recruited_at + 60.0 or _ended(page), 300,
                    "60 s more after the recruitment", timeout_shot)
        _stop_playing(page, timeout_shot)
        time.sleep(1.0)  # let the last picture arrive
        page.locator(".colony-status").first.scroll_into_view_if_needed()
        page.screenshot(path=str(tmp_path / "viz_recruited.png"))
    for name in ("viz_playing.png", "viz_recruited.png"):
        _keep(tmp_path / name)
    _quiet(tmp_path / "server.log")


def _purple(rgb: np.ndarray) -> int:
    """Pixels of the survey's purple (figures.STATE_COLOURS[SURVEY]), alone or blended with white."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(np.count_nonzero((r - g > 15) & (b - g > 25) & (b >= r)))


def test_a_two_task_page_shows_both_tasks_and_a_one_task_page_none(tmp_path):
    # issue 16: surveyors and the survey's cells in purple, each task's robots, n* and signal in words and plots
    sync_playwright = _require_browser()
    shot = tmp_path / "timed_out.png"
    seen = {}
    for name in ("paper_two_tasks", "paper"):
        folder = tmp_path / name
        folder.mkdir()
        with (_serving(folder, name, "--set", "human.recruitments=[]") as url, sync_playwright() as p,
              _opened(p, url, folder / "profile") as page):
            page.get_by_role("button", name="▶").click()
            _wait_until(page, lambda shown=page: _time(shown) >= 120.0, 300, "the clock to pass t = 120 s",
                        shot)
            _stop_playing(page, shot)
            time.sleep(1.0)  # the last picture
            lines = page.locator(".colony-status").all_inner_texts()
            arena = _pixels(page.locator(".colony-arena img").screenshot())
            plots = _pixels(page.locator(".colony-plots img").screenshot())
            if name == "paper_two_tasks":
                page.locator(".colony-status").first.scroll_into_view_if_needed()
                page.screenshot(path=str(tmp_path / "viz_two_tasks.png"))
        _quiet(folder / "server.log")
        seen[name] = (lines, _purple(arena), _purple(plots), plots.shape[0] / plots.shape[1])
    lines, arena, plots, aspect = seen["paper_two_tasks"]
    tasks = [line for line in lines if line.startswith("task ")]
    assert [line.split(":")[0] for line in tasks] == ["task forage", "task survey"], lines
    assert re.search(r"task survey: robots \d+, n\* = [\d.]+, θ = [\d.]+ \(mean coverage [\d.]+\)", tasks[1])
    assert arena > 20 and plots > 200, (arena, plots)  # surveyors and cells; the survey's n* and robots
    one_lines, one_arena, one_plots, one_aspect = seen["paper"]
    assert not [line for line in one_lines if line.startswith(("task ", "idle:"))]
    assert [line for line in one_lines if line.startswith("active: ")], one_lines
    assert one_arena == 0 and one_plots == 0
    assert aspect > 1.3 * one_aspect  # three panels (energy, forage, survey) against two
    _keep(tmp_path / "viz_two_tasks.png")


def _arena_shot(tmp_path: Path, name: str, *settings: str) -> np.ndarray:
    """The arena's picture at t = 0 as `colony-abm viz paper --set SETTINGS...` serves it."""
    sync_playwright = _require_browser()
    folder = tmp_path / name
    folder.mkdir()
    flags = [part for item in settings for part in ("--set", item)]
    with (_serving(folder, "paper", "--set", "human.recruitments=[]", *flags) as url, sync_playwright() as p,
          _opened(p, url, folder / "profile") as page):
        arena = page.locator(".colony-arena img")
        arena.wait_for(timeout=30_000)
        shot = arena.screenshot(path=str(folder / f"{name}.png"))
    _quiet(folder / "server.log")
    return _pixels(shot)


def _teal(rgb: np.ndarray) -> int:
    """Pixels of the links' teal (figures.LINK_COLOUR), alone or blended with white by antialiasing."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(np.count_nonzero((b - r > 40) & (g - r > 60) & (r < 170) & (b > 110)))


def test_a_local_model_s_communication_graph_is_drawn_in_the_arena(tmp_path):
    local = _arena_shot(tmp_path, "local", "information.model=local", "information.radius=8")
    broadcast = _arena_shot(tmp_path, "broadcast")
    assert _teal(local) > 100 and _teal(broadcast) < 10  # the ring in the nest, every robot linked


def test_a_failed_run_of_a_store_is_picked_and_replayed_to_its_stored_failure(tmp_path):
    sync_playwright = _require_browser()
    from small_store import build

    from colony_abm.batch import open_store

    store = open_store(build(tmp_path / "results" / "small-replay"))
    summary = store.summary()
    failed = int((~summary["survived"]).sum())
    chosen = summary[summary["failure_kind"] == "coordination"].iloc[0]
    shot = tmp_path / "timed_out.png"
    with _serving(tmp_path, "results/small-replay") as url, sync_playwright() as p:
        browser = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=str(CHROMIUM), headless=True,
            args=CHROMIUM_ARGS, viewport=WIDE)
        try:
            page = browser.new_page()
            start = time.monotonic()
            page.goto(url)
            page.locator(".colony-matches", has_text=f"{len(summary)} of {len(summary)} runs match").wait_for(
                timeout=90_000)
            page.get_by_role("button", name="failed", exact=True).click()
            page.locator(".colony-matches", has_text=f"{failed} of {len(summary)} runs match").wait_for(
                timeout=30_000)
            time.sleep(0.5)
            page.screenshot(path=str(tmp_path / "viz_picker.png"))
            page.get_by_role("button", name=f"run {chosen['run']}", exact=True).click()
            page.locator(".colony-stored", has_text="check: the replay's summary equals the stored row").wait_for(
                timeout=30_000)
            loaded = time.monotonic() - start
            page.get_by_role("button", name="▶").click()
            _wait_until(page, lambda: _status(page, "the colony failed") != "", 60,
                        "the replay to reach its failure", shot)
            shown = re.match(r"the colony failed at t = ([\d.]+) s", _status(page, "the colony failed"))
            assert shown and abs(float(shown.group(1)) - chosen["failure_time"]) < 0.005
            time.sleep(1.0)  # the last picture
            page.screenshot(path=str(tmp_path / "viz_replay_failure.png"))
            print(f"store page loaded and run checked in {loaded:.1f} s; failure read {shown.group(1)} s, "
                  f"stored {chosen['failure_time']!r} s")
        finally:
            browser.close()
    for name in ("viz_picker.png", "viz_replay_failure.png"):
        _keep(tmp_path / name)
    _quiet(tmp_path / "server.log")


def test_a_missing_browser_fails_where_it_is_required(monkeypatch, tmp_path):
    module = sys.modules[__name__]
    monkeypatch.setattr(module, "CHROMIUM", tmp_path / "no-chromium")
    monkeypatch.setenv("COLONY_ABM_REQUIRE_BROWSER", "1")
    with pytest.raises(pytest.fail.Exception, match="no-chromium is missing"):
        _require_browser()
    monkeypatch.delenv("COLONY_ABM_REQUIRE_BROWSER")
    with pytest.raises(pytest.skip.Exception, match="no-chromium is missing"):
        _require_browser()
