"""``ptz3d serve --tours``: the clock runs the preset tours. The state steps to each tour's pose (a moving camera keeps
the stop it left and sees nothing), from stop footprints computed once; the page redraws what moved; in a browser,
Play changes the cameras."""

from __future__ import annotations

import io
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import assert_bad_input, run_main
from ptz3d.control import Problem
from ptz3d.files.scene_file import read_scene
from ptz3d.files.tours import read_tours, tours_json
from ptz3d.metrics import evaluate
from ptz3d.patrol import Stop, Tour, cameras_at, cycle_score, events, file_tours
from ptz3d.serve.state import ServeState, tour_places
from ptz3d.site import Site

ASSETS = Path(__file__).resolve().parents[1] / "assets"
SCENE = ASSETS / "intersection_requirements.toml"
R = math.radians
CYCLE = 10.0


def hand_tours(scene) -> list[Tour]:
    """C1 and C2 of the intersection on tours of a 10 s cycle (pan 120 deg/s, tilt 90 deg/s); C3 and C4 hold still.

    C1: north [0, 4), moves 0.75 s, east [4.75, 9.25), moves back [9.25, 10).
    C2: north [0, 2), west [2.75, 4.75), south-west and lower [5.125, 9.625), back [9.625, 10).
    """
    c1, c2 = scene.cameras[0], scene.cameras[1]
    tilt = c1.tilt
    return [Tour(c1, (Stop(R(90), tilt, 1.0, 4.0), Stop(0.0, tilt, 1.0, 4.5))),
            Tour(c2, (Stop(R(90), tilt, 1.0, 2.0), Stop(R(180), tilt, 1.0, 2.0), Stop(R(135), R(30), 2.0, 4.5)))]


def write_tours(folder: Path, scene) -> Path:
    tours = hand_tours(scene)
    assert [t.length_s() for t in tours] == [pytest.approx(CYCLE)] * 2
    path = folder / "tours.json"
    path.write_text(tours_json(file_tours(tours, CYCLE, scene_file=str(SCENE))), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def site():
    return Site.from_scene(read_scene(SCENE))


@pytest.fixture(scope="module")
def tours_path(site, tmp_path_factory) -> Path:
    return write_tours(tmp_path_factory.mktemp("tours"), site.scene)


@pytest.fixture
def state(site, tours_path) -> ServeState:
    return ServeState(site, tours=read_tours(tours_path, site.scene))


def seeing(state: ServeState) -> list:
    return [c for c in state.cameras if c.name not in state.moving]


def test_the_tours_are_read_as_the_scenes_cameras_each_stop_computed_once(state, site):
    assert [t.camera.name for t in state.tours] == ["C1", "C2"] and state.cycle == CYCLE
    assert state.cameras == tuple(site.scene.cameras)                 # the installed pointing until the clock runs
    assert state.recomputed == 5 + 4                                   # the 5 stops, once, then the 4 cameras shown
    for tour, made in zip(state.tours, hand_tours(site.scene)):
        assert np.ravel(tour.windows()) == pytest.approx(np.ravel(made.windows()))


@pytest.mark.parametrize("t", [0.0, 1.0, 3.9, 4.2, 5.0, 9.3, 9.7, 10.0, 13.0, 25.0])
def test_stepping_the_clock_gives_each_tours_pose(state, site, t):
    expected = cameras_at(state.tours, t, CYCLE)
    state.set_time(t)
    by_name = {c.name: c for c in state.cameras}
    for tour, cam in zip(state.tours, expected):
        name = tour.camera.name
        if cam is None:                                                # moving: the stop it left, seeing nothing
            assert name in state.moving
            (place,) = [p for p in state.tour_places() if p.name == name]
            assert place.stop is None and by_name[name] == tour.camera_at(place.last)
            assert len(state.coverage().indices[state.names.index(name)]) == 0
        else:
            assert name not in state.moving and by_name[name] == cam
    # The cameras without a tour hold still.
    assert by_name["C3"] == site.scene.cameras[2] and by_name["C4"] == site.scene.cameras[3]


def test_by_hand_where_each_camera_is(state):
    state.set_time(4.2)    # C1 moving from north to east; C2 at west (stop 2 of 3)
    assert [(p.name, p.stop, p.last) for p in state.tour_places()] == [("C1", None, 0), ("C2", 1, 1)]
    assert state.moving == {"C1"}
    state.set_time(9.7)    # C1 moving back from east; C2 moving back from its third stop
    assert [(p.name, p.stop, p.last) for p in state.tour_places()] == [("C1", None, 1), ("C2", None, 2)]
    assert np.degrees(state.camera("C2").tilt) == pytest.approx(30.0) and state.camera("C2").zoom == 2.0
    assert tour_places(state.tours, 10.5, CYCLE)[0].stop == 0        # round the cycle again


def test_the_panels_numbers_are_those_of_the_cameras_that_see(state, site):
    """Coverage and requirements after a step are the one coverage function's and requirement score's, from
    scratch, of the cameras at their stops (the moving ones left out); no step recomputes a camera."""
    before = state.recomputed
    problem = Problem(site)
    for t in (0.5, 4.3, 6.0, 9.8):
        changed = state.set_time(t)
        assert changed                                                 # every one of these times moves a camera
        cams = seeing(state)
        assert np.array_equal(state.coverage().counts, problem.coverage(cams).counts), t
        assert state.requirement_report().score == pytest.approx(problem.requirement_score(cams).score, abs=1e-9), t
    assert state.recomputed == before
    state.set_time(0.5)
    assert state.set_time(0.6) == ()                                   # nothing moved since 0.5


def test_a_cycle_of_the_clock_averages_to_the_tours_time_shares(state, site):
    """The shares the panel shows, weighted by how long each lasts over one cycle, are cycle_score's time shares:
    the page and the patrol count a moving camera alike."""
    problem = Problem(site, state.cameras)
    still = [Tour(c, (Stop(c.pan, c.tilt, c.zoom, CYCLE),)) for c in state.cameras[2:]]      # C3, C4: one stop
    score = cycle_score(problem, list(state.tours) + still, CYCLE)
    cuts = sorted({0.0, CYCLE} | {e[0] for e in events(state.tours, CYCLE)})
    total = np.zeros(len(score.requirements))
    for a, b in zip(cuts[:-1], cuts[1:]):
        state.set_time((a + b) / 2)
        report = state.requirement_report()
        total += (b - a) * np.array(report.shares)
    assert total / CYCLE == pytest.approx([r.time_share for r in score.requirements], abs=1e-6)


def test_a_moving_camera_pointed_by_hand_sees_again_and_save_writes_what_evaluate_reads(state, site, tmp_path):
    state.set_time(4.2)
    assert "C1" in state.moving
    scene_path, result_path = state.save(tmp_path / "out")           # C1 saved at the stop it left, seeing
    saved = evaluate(read_scene(scene_path))
    assert json.loads(result_path.read_text())["coverage"] == pytest.approx(saved.coverage, abs=1e-12)
    state.move("C1", pan=200.0)
    assert "C1" not in state.moving
    assert np.array_equal(state.coverage().counts, Problem(site).coverage(seeing(state)).counts)


def test_the_page_redraws_the_moving_camera_grey_and_says_where_each_is(site, tours_path, free_port, tmp_path):
    from ptz3d.serve.app import MOVING, RED, YELLOW, ServeApp
    from ptz3d.serve.samples import sample_colours

    app = ServeApp(ServeState(site, tours=read_tours(tours_path, site.scene)), tmp_path / "out", port=free_port,
                   views=False)
    try:
        app.select("C2")
        app.walk(4.2)
        colour = {n: tuple(int(v) for v in np.ravel(h.color)[:3]) for n, h in app._frustums.items()}
        assert colour == {"C1": MOVING, "C2": RED, "C3": YELLOW, "C4": YELLOW}
        assert "C1" not in app._footprints and "C2" in app._footprints
        assert app._clock.content.startswith("t = 4.2 s, 4.2 s into the 10 s cycle")
        assert "C1 moving, C2 stop 2/3" in app._clock.content
        assert "| C1 (moving) |" in app._metrics.content
        assert np.array_equal(app.shown_colours(), sample_colours(app.state.coverage().counts))
        # The sliders follow the selected camera's tour.
        assert app._pan.value == pytest.approx(180.0)
        app.walk(1.0)                                                  # 5.2 s: C1 holds east, C2 its third stop
        assert "C1" in app._footprints and app._clock.content.endswith("C1 stop 2/2, C2 stop 3/3")
    finally:
        app.close()


def test_serve_refuses_tours_of_another_scene_in_one_line(capsys, site, tours_path, tmp_path):
    doc = json.loads(tours_path.read_text())
    doc["cameras"][0]["name"] = "C9"
    bad = tmp_path / "tours.json"
    bad.write_text(json.dumps(doc))
    rc, _, err = run_main(capsys, "serve", SCENE, "--tours", bad, "--port", "1")   # refused before the port
    assert_bad_input(rc, err, "--tours", "cameras[0].name", "C9")
    bad.write_text("[]")
    rc, _, err = run_main(capsys, "serve", SCENE, "--tours", bad, "--port", "1")
    assert_bad_input(rc, err, "--tours", "not an object")


# --------------------------------------------------------------------------
# in a browser
# --------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = ["--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"]   # software WebGL


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (tools/setup.sh installs the Debian package as root)")
def test_play_in_a_browser_runs_the_tours(site, tours_path, tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed")
    from PIL import Image

    from ptz3d.serve.app import ServeApp, free_port

    app = ServeApp(ServeState(site, tours=read_tours(tours_path, site.scene)), tmp_path / "out", port=free_port())
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(60_000)
            page.goto(app.url)
            page.wait_for_selector("canvas", timeout=60_000)
            page.get_by_text("coverage").first.wait_for(timeout=60_000)
            time.sleep(2.0)                                            # the first frames with every node
            before = page.locator("canvas").first.screenshot()
            installed = app.state.cameras
            panel = page.get_by_text("coverage").first.locator("..").inner_text()
            page.get_by_text("Play (run the tours)").click()
            deadline = time.monotonic() + 30.0
            while app.state.cameras[:2] == installed[:2] or "into the 10 s cycle" not in page.content():
                assert time.monotonic() < deadline, "Play did not run the tours"
                time.sleep(0.1)
            expected = cameras_at(app.state.tours, app.state.time, CYCLE)
            held = {c.name: c for c in expected if c is not None}
            for cam in app.state.cameras[:2]:
                assert cam.name in app.state.moving or cam == held[cam.name]
            deadline = time.monotonic() + 30.0
            while page.get_by_text("coverage").first.locator("..").inner_text() == panel:
                assert time.monotonic() < deadline, "the panel did not follow the tours"
                time.sleep(0.1)
            time.sleep(1.5)
            after = page.locator("canvas").first.screenshot()
            Path(tmp_path / "before.png").write_bytes(before)
            Path(tmp_path / "after.png").write_bytes(after)
            a, b = (np.asarray(Image.open(io.BytesIO(x)).convert("RGB"), dtype=float) for x in (before, after))
            assert np.abs(a - b).mean() > 0.5                          # the frustums, footprints and samples moved
            browser.close()
    finally:
        app.close()
