"""``ptz3d serve`` end to end, in headless Chromium driven by Playwright: the page draws, a slider moves, Save saves.

Chromium is the Debian package (``tools/setup.sh`` installs it as root);
Playwright's own browser download does not work here, so it is driven through
``executable_path``. Without either, these tests skip and say why.
"""

from __future__ import annotations

import io
import json
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from ptz3d.control import DEFAULT_METHOD, Problem
from ptz3d.files.scene_file import read_scene
from ptz3d.metrics import evaluate

REQUIREMENTS = Path(__file__).resolve().parents[1] / "assets" / "intersection_requirements.toml"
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


@pytest.fixture(scope="module")
def requirements_app(tmp_path_factory):
    """The page of the sample intersection with its operational requirements (four zones and the pedestrians)."""
    from ptz3d.serve.app import ServeApp, free_port
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    app = ServeApp(ServeState(Site.from_scene(read_scene(REQUIREMENTS))), tmp_path_factory.mktemp("serve") / "out",
                   port=free_port())
    yield app
    app.close()


def requirements_text(page) -> str:
    """The whole metrics panel: the score's paragraph and the tables after it (tab-separated rows)."""
    return page.get_by_text("requirement score").first.locator("xpath=../..").inner_text()


def shown_requirements(page) -> dict[str, tuple[float, str]]:
    """Each requirement row of the panel: its share (a fraction, from the page's percent) and its met mark."""
    rows = re.finditer(r"^(\S+)\s+\S+\s+([0-9.]+) %\s+[0-9.]+ %\s+([✓✗])\s*$", requirements_text(page), re.M)
    return {m.group(1): (float(m.group(2)) / 100, m.group(3)) for m in rows}


def assert_shown(page, report) -> None:
    shown = shown_requirements(page)
    assert list(shown) == [r.name for r in report.requirements]
    for r, share, met in zip(report.requirements, report.shares, report.met):
        assert shown[r.name][0] == pytest.approx(share, abs=5e-5), r.name  # the page writes 2 decimals of a percent
        assert shown[r.name][1] == ("✓" if met else "✗"), r.name
    assert f"requirement score {report.score:.4f}" in requirements_text(page)


def zone_pixels(page, colour) -> float:
    """The share of the 3D view's pixels in a zone's outline colour."""
    from PIL import Image

    shot = np.asarray(Image.open(io.BytesIO(page.locator("canvas").first.screenshot())).convert("RGB"), dtype=float)
    return float((np.abs(shot - colour).max(axis=-1) < 30).mean())


def test_the_requirements_show_in_the_panel_and_on_the_ground_and_follow_a_moved_camera(browser, requirements_app, capsys):
    """The five requirements' shares as ``evaluate --json`` gives them; a camera turned to the door from the page's
    entries: the shares become Problem.requirement_score's of the moved cameras, the door met."""
    from ptz3d.cli import main
    from ptz3d.serve.app import ZONE_MET, ZONE_UNMET

    app = requirements_app
    page = open_page(browser, app)
    try:
        capsys.readouterr()
        assert main(["evaluate", str(REQUIREMENTS), "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
        wait_for(lambda: len(shown_requirements(page)) == 5)
        shown = shown_requirements(page)
        assert list(shown) == [r["name"] for r in doc["requirements"]]
        for r in doc["requirements"]:
            assert shown[r["name"]] == (pytest.approx(r["share"], abs=5e-5), "✓" if r["met"] else "✗")
        assert f"requirement score {doc['requirement_score']:.4f} (0 of 5 met)" in requirements_text(page)
        time.sleep(2.0)  # the first frames with every node
        assert zone_pixels(page, ZONE_UNMET) > 5e-4  # the zones' outlines are on the ground

        # Pick C4 in the camera list, then turn it to the door with the entries beside the sliders.
        page.locator("input:visible").first.click()
        page.get_by_role("option", name="C4").click()
        wait_for(lambda: app.state.selected == "C4")
        for index, value in ((0, "84"), (1, "19"), (2, "3")):
            before = requirements_text(page)
            box = number_input(page, index)
            box.fill(value)
            box.press("Enter")
            wait_for(lambda: requirements_text(page) != before)
        cam = app.state.camera("C4")
        assert (np.degrees(cam.pan), np.degrees(cam.tilt), cam.zoom) == (pytest.approx(84.0), pytest.approx(19.0), 3.0)
        report = Problem(app.state.site).requirement_score(app.state.cameras)  # from scratch, not the page's counts
        assert report.met[1] and shown_requirements(page)["door"][1] == "✓"
        assert_shown(page, report)
        assert app.zone_colours()["door"] == ZONE_MET
    finally:
        page.close()
