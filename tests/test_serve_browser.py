"""``ptz3d serve`` end to end, in headless Chromium driven by Playwright: the page draws, a slider moves, Save saves.

Chromium is the Debian package (``tools/setup.sh`` installs it as root);
Playwright's own browser download does not work here, so it is driven through
``executable_path``. Without either, these tests skip and say why.
"""

from __future__ import annotations

import io
import re
import shutil
import time

import numpy as np
import pytest

from ptz3d.control import DEFAULT_METHOD
from ptz3d.files.scene_file import read_scene
from ptz3d.metrics import evaluate

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# Software WebGL: no GPU here.
CHROMIUM_ARGS = ["--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"]

playwright = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed (pip install -e '.[test]')")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (tools/setup.sh installs the Debian package as root)"),
]


def open_page(browser, app):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(60_000)  # software WebGL on a loaded 2-core machine: the page's waits get the load's minute
    page.goto(app.url)
    page.wait_for_selector("canvas", timeout=60_000)
    page.get_by_text("coverage").first.wait_for(timeout=60_000)
    page.app = app
    return page


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def page(browser, serve_app):
    return open_page(browser, serve_app)


def metrics_text(page) -> str:
    return page.get_by_text("coverage").first.locator("..").inner_text()


def shown_coverage(page) -> float:
    return float(re.search(r"coverage\s+([0-9.]+) %", metrics_text(page)).group(1))


def wait_for(predicate, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "the page did not change in time"
        time.sleep(0.1)


def number_input(page, index: int):
    """The visible number entries beside the sliders: 0 pan, 1 tilt, 2 zoom (after the camera list)."""
    return page.locator("input:visible").nth(1 + index)


def test_the_page_draws_the_scene(page):
    from PIL import Image

    time.sleep(2.0)  # the first frames with every node
    shot = np.asarray(Image.open(io.BytesIO(page.locator("canvas").first.screenshot())).convert("RGB"), dtype=float)
    # Not blank: many colours, and the green and orange of covered samples among them.
    assert shot.std() > 10.0 and len(np.unique(shot.reshape(-1, 3), axis=0)) > 100
    green = (np.abs(shot - (76, 175, 80)).max(axis=-1) < 40).mean()
    assert green > 0.005
    assert shown_coverage(page) == pytest.approx(100 * page.app.state.evaluation().coverage, abs=0.005)


def test_a_slider_entry_changes_the_metrics(page):
    app = page.app
    before = metrics_text(page)
    box = number_input(page, 1)  # tilt
    box.fill("60")
    box.press("Enter")
    wait_for(lambda: metrics_text(page) != before)
    assert np.degrees(app.state.camera(app.state.selected).tilt) == pytest.approx(60.0)
    assert shown_coverage(page) == pytest.approx(100 * app.state.evaluation().coverage, abs=0.005)


def test_solve_from_the_page_moves_the_cameras_and_updates_the_metrics(page):
    app = page.app
    before = app.state.cameras
    page.get_by_role("button", name="Solve").click()
    wait_for(lambda: f"{DEFAULT_METHOD}: coverage" in page.content(), timeout=120.0)
    assert app.state.cameras != before
    wait_for(lambda: abs(shown_coverage(page) - 100 * app.state.evaluation().coverage) < 0.005)


def test_save_writes_files_that_evaluate_to_the_numbers_shown(page):
    app = page.app
    page.get_by_role("button", name="Save").click()
    wait_for(lambda: (app.out / "result.json").is_file() and (app.out / "scene.toml").is_file())
    saved = evaluate(read_scene(app.out / "scene.toml"))
    assert 100 * saved.coverage == pytest.approx(shown_coverage(page), abs=0.005)


def test_two_clients_see_one_state(browser, page):
    """A second browser page shows what the first changed, and a change on it reaches the first."""
    other = open_page(browser, page.app)
    try:
        assert shown_coverage(other) == shown_coverage(page)
        before = metrics_text(page)
        box = number_input(other, 0)  # pan, on the second page
        box.fill("300")
        box.press("Enter")
        wait_for(lambda: metrics_text(page) != before)
        # Each page gets the server's update on its own connection: wait for the second one too.
        wait_for(lambda: shown_coverage(other) == shown_coverage(page))
        assert shown_coverage(page) == shown_coverage(other) == pytest.approx(100 * page.app.state.evaluation().coverage, abs=0.005)
    finally:
        other.close()
