"""``ptz3d serve``'s unused candidate mounts: grey dots in one point cloud, the scene's free mounts or a plan's ``unused``."""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from ptz3d.files.scene_file import read_scene
from ptz3d.files.results import cameras_from_result
from ptz3d.mounts import mount_positions
from ptz3d.scene import Mount
from ptz3d.serve.app import MOUNT_GREY, MOUNT_TAKEN, ServeApp, free_port, unused_mounts
from ptz3d.serve.state import ServeState
from ptz3d.site import Site

# The yard of tests/test_cli_plan.py, 60 m x 40 m at 2 m: five mounts; C1 stands on P1, C2 0.6 m from P3.
SCENE = """version = 1
[scene]
name = "yard"
size = [60.0, 40.0]
interval = 2.0
[[buildings]]
corner = [20.0, 10.0]
size = [10.0, 10.0, 12.0]
[[mounts]]
name = "P1"
ground = [5.0, 5.0]
height = 6.0
[[mounts]]
name = "P2"
ground = [55.0, 35.0]
height = 6.0
[[mounts]]
name = "W1"
position = [19.5, 15.0, 5.0]
[[mounts]]
name = "R1"
position = [25.0, 15.0, 13.0]
[[mounts]]
name = "P3"
ground = [45.0, 5.0]
height = 8.0
[[cameras]]
name = "C1"
position = [5.0, 5.3, 6.0]
pan = 45.0
tilt = 30.0
[[cameras]]
name = "C2"
position = [45.6, 5.0, 8.0]
pan = 135.0
tilt = 30.0
"""
FREE = ("P2", "W1", "R1", "P3")  # P1 is C1's (0.3 m away); P3 is 0.6 m from C2, farther than MOUNT_TAKEN


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("yard") / "scene.toml"
    path.write_text(SCENE, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def site(scene_file) -> Site:
    return Site.from_scene(read_scene(scene_file))


@pytest.fixture(scope="module")
def app(site, tmp_path_factory):
    """The yard's page, without the camera view (no render thread needed to check the scene graph)."""
    app = ServeApp(ServeState(site), tmp_path_factory.mktemp("serve") / "out", port=free_port(), views=False)
    yield app
    app.close()


def expected(site: Site, names) -> np.ndarray:
    mounts = {m.name: m for m in site.scene.mounts}
    return mount_positions([mounts[n] for n in names], site.grid)


def test_a_mount_is_taken_by_a_camera_within_half_a_metre(site):
    assert MOUNT_TAKEN == 0.5
    free = unused_mounts(site.scene.mounts, site.grid, site.scene.cameras)
    assert free.names == FREE
    assert np.allclose(free.positions, expected(site, FREE))
    everything = unused_mounts(site.scene.mounts, site.grid, ())
    assert everything.names == tuple(m.name for m in site.scene.mounts) and everything.positions.shape == (5, 3)
    assert unused_mounts((), site.grid, site.scene.cameras).positions.shape == (0, 3)


def test_the_page_draws_the_free_mounts_grey_in_one_cloud(app, site):
    cloud = app._mounts
    assert cloud.name == "/mounts/unused"
    assert app.unused.names == FREE
    # Float32 on the wire (float16 would round a city's kilometres to half a metre), in the world frame.
    assert np.allclose(np.asarray(cloud.points, dtype=float), expected(site, FREE), atol=1e-4)
    assert np.allclose(np.asarray(cloud.position, dtype=float), 0.0)
    assert np.all(np.asarray(cloud.colors).reshape(-1, 3) == MOUNT_GREY)
    assert [n for n in app.server.scene._handle_from_node_name if n.startswith("/mounts/")] == ["/mounts/unused"]


def test_1500_mounts_are_one_node(site, tmp_path):
    """A city's worth of candidates: one point cloud, built in well under a second."""
    rng = np.random.default_rng(0)
    xy = rng.uniform((0.0, 0.0), (60.0, 40.0), size=(1500, 2))
    mounts = tuple(Mount(name=f"pole-{i}", ground=(float(x), float(y)), height=6.0, kind="pole") for i, (x, y) in enumerate(xy))
    city = dataclasses.replace(site, scene=dataclasses.replace(site.scene, mounts=mounts))
    start = time.perf_counter()
    free = unused_mounts(city.scene.mounts, city.grid, city.scene.cameras)
    assert time.perf_counter() - start < 1.0
    app = ServeApp(ServeState(city), tmp_path / "out", port=free_port(), views=False)
    try:
        nodes = [n for n in app.server.scene._handle_from_node_name if n.startswith("/mounts/")]
        assert nodes == ["/mounts/unused"] and len(free.names) > 1400
        assert np.asarray(app._mounts.points).shape == (len(free.names), 3)
    finally:
        app.close()


@pytest.fixture(scope="module")
def planned(scene_file, tmp_path_factory) -> Path:
    """``ptz3d plan --mounts scene --cameras 2 -o OUT`` of the yard (about a second)."""
    from ptz3d.cli import main

    out = tmp_path_factory.mktemp("plan") / "out"
    assert main(["plan", str(scene_file), "--mounts", "scene", "--cameras", "2", "-o", str(out)]) == 0
    return out


def test_with_a_plan_result_the_page_draws_its_unused_list(planned, tmp_path):
    plan = json.loads((planned / "result.json").read_text(encoding="utf-8"))["plan"]
    scene = read_scene(planned / "scene.toml")
    cameras = cameras_from_result(scene, planned / "result.json")
    app = ServeApp(ServeState(Site.from_scene(scene), cameras), tmp_path / "out", port=free_port(), views=False,
                   plan=plan)
    try:
        names = tuple(m["name"] for m in plan["unused"])
        assert app.unused.names == names and len(names) == plan["mounts"] - 2
        assert np.allclose(np.asarray(app._mounts.points, dtype=float), [m["position"] for m in plan["unused"]], atol=1e-4)
        # The plan's own list, not the planned scene's: the scene cameras the plan dropped are candidates it did not take.
        assert {m["name"] for m in plan["unused"] if m["kind"] == "camera"} <= set(names)
    finally:
        app.close()
    bad = dict(plan, unused=[{"name": "X", "kind": "pole"}])
    with pytest.raises(ValueError, match=r"plan\.unused\[0\]\.position: missing"):
        ServeApp(ServeState(Site.from_scene(scene), cameras), tmp_path / "out2", port=free_port(), views=False, plan=bad)


# --------------------------------------------------------------------------
# in a browser (as tests/test_serve_browser.py runs Chromium)
# --------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = ["--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"]  # software WebGL: no GPU here


def canvas_shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.locator("canvas").first.screenshot())).convert("RGB"), dtype=float)


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (tools/setup.sh installs the Debian package as root)")
def test_the_page_loads_with_the_grey_mounts_and_no_console_errors(site, tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed (pip install -e '.[test]')")
    app = ServeApp(ServeState(site), tmp_path / "out", port=free_port())
    errors: list[str] = []
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
                page.on("pageerror", lambda err: errors.append(str(err)))
                page.set_default_timeout(60_000)
                page.goto(app.url)
                page.wait_for_selector("canvas", timeout=60_000)
                page.get_by_text("coverage").first.wait_for(timeout=60_000)
                time.sleep(2.0)  # the first frames with every node
                shown = canvas_shot(page)
                (tmp_path / "mounts.png").write_bytes(page.locator("canvas").first.screenshot())
                app._mounts.visible = False
                time.sleep(1.5)
                hidden = canvas_shot(page)
            finally:
                browser.close()
    finally:
        app.close()
    assert not errors, errors
    # The mounts are what hiding their cloud takes away: grey pixels (equal channels, the shading's greys).
    changed = np.abs(shown - hidden).max(axis=-1) > 30
    assert changed.mean() > 1e-4, "hiding the mounts changed nothing on the page"
    gone = shown[changed]
    assert np.median(np.ptp(gone, axis=-1)) < 20, "the pixels the mounts take are not grey"
