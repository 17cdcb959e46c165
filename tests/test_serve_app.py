"""``ptz3d serve`` without a browser: the page's handlers, what it serves, and its refusals before it starts."""

from __future__ import annotations

import socket
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from ptz3d.cli import main
from ptz3d.cli.serve import is_loopback
from ptz3d.files.scene_file import read_scene
from ptz3d.metrics import evaluate
from ptz3d.serve.app import RED, YELLOW, metrics_markdown
from ptz3d.serve.samples import sample_colours

ASSETS = Path(__file__).resolve().parents[1] / "assets"


@pytest.fixture
def app(serve_app):
    """The sample intersection's page (tests/conftest.py), shared by this module's tests."""
    return serve_app


def test_a_slider_move_updates_the_metrics_the_samples_and_that_camera_alone(app):
    app.state.reset()
    app.select("C1")
    before_text, before = app._metrics.content, app.state.recomputed
    app.move(pan=120.0)
    assert app.state.recomputed == before + 1
    assert app._metrics.content != before_text and app._metrics.content == metrics_markdown(app.state)
    assert np.array_equal(app.shown_colours(), sample_colours(app.state.coverage().counts))
    ev = evaluate(app.state.site.scene.with_cameras(app.state.cameras), app.state.site)
    assert f"**coverage** {100 * ev.coverage:.2f} %" in app._metrics.content


def test_the_selected_camera_is_red_and_the_others_yellow(app):
    app.select("C3")
    colours = {name: tuple(int(v) for v in np.ravel(h.color)[:3]) for name, h in app._frustums.items()}
    assert colours == {"C1": YELLOW, "C2": YELLOW, "C3": RED, "C4": YELLOW}
    assert app._pan.value == pytest.approx(np.degrees(app.state.camera("C3").pan) % 360.0, abs=1e-3)


def test_save_writes_the_numbers_shown(app):
    app.select("C2")
    app.move(tilt=30.0)
    scene_path, result_path = app.save()
    assert evaluate(read_scene(scene_path)).to_dict() == app.state.evaluation().to_dict()
    assert str(app.out) in app._status.content


def test_the_pedestrian_table_shows_the_numbers_of_evaluate_json(app, capsys):
    """Each pedestrian's camera and Q_pr, Q_pv, Q_p in the panel are evaluate --json's pedestrian_details."""
    import json

    app.state.reset()
    app.select("C1")
    app.move(tilt=25.0)
    scene_path, _ = app.save()
    capsys.readouterr()
    assert main(["evaluate", str(scene_path), "--json"]) == 0
    details = json.loads(capsys.readouterr().out)["pedestrian_details"]
    assert len(details) == len(app.state.site.scene.pedestrians) > 0
    assert any(p["covered"] for p in details)
    for p in details:
        row = f"| {p['name']} | {p['camera'] or '-'} | {p['q_pr']:.3f} | {p['q_pv']:.3f} | {p['q_p']:.3f} |"
        assert row in app._metrics.content


def test_only_its_own_client_files_are_served(app):
    with urllib.request.urlopen(app.url, timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read().lower()
    secret = (ASSETS.parent / "pyproject.toml").read_bytes()
    for path in ("/../../../../pyproject.toml", "/%2e%2e/%2e%2e/%2e%2e/%2e%2e/pyproject.toml", "/..%2f..%2f..%2fpyproject.toml"):
        try:
            with urllib.request.urlopen(app.url.rstrip("/") + path, timeout=10) as r:
                body = r.read()
        except urllib.error.HTTPError as err:
            body = err.read()
        assert secret not in body and b"[project]" not in body, path


def test_loopback_addresses():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost") and is_loopback("127.1.2.3")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5") and not is_loopback("example.org")


def test_a_non_loopback_host_prints_a_warning(monkeypatch, capsys, free_port):
    """Started on 0.0.0.0 (here not really: the server and the wait are stubbed), it warns in one line."""
    import threading

    import ptz3d.serve.app

    class Stub:
        def __init__(self, state, out, host, port, plan=None):
            self.url = f"http://{host}:{port}/"

        def close(self):
            pass

    monkeypatch.setattr(ptz3d.serve.app, "ServeApp", Stub)
    monkeypatch.setattr(threading.Event, "wait", lambda self, timeout=None: True)
    assert main(["serve", str(ASSETS / "sample_plaza.toml"), "--host", "0.0.0.0", "--port", str(free_port)]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == "ptz3d: warning: listening on 0.0.0.0: anyone on that network can change the cameras"
    assert "http://0.0.0.0:" in captured.out


def test_a_port_in_use_is_one_line_before_anything_starts(capsys):
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        assert main(["serve", str(ASSETS / "sample_plaza.toml"), "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ptz3d: error: --port: cannot listen on 127.0.0.1:{port}")


@pytest.mark.parametrize("argv, words", [
    (["serve", "missing.toml"], "no such file"),
    (["serve", str(ASSETS / "sample_plaza.toml"), "--port", "70000"], "is not a port"),
    (["serve", str(ASSETS / "sample_plaza.toml"), "--result", "missing.json"], "--result"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    """Each refused before the server starts (an unwritable --out: see the next test)."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_an_out_folder_that_cannot_be_made_is_refused_before_the_server_starts(capsys, tmp_path, free_port):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["serve", str(ASSETS / "sample_plaza.toml"), "--port", str(free_port), "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and str(blocker) in err[0]


def test_solve_runs_from_the_current_pointing_and_its_history_can_be_stepped(app):
    """The page's Solve equals ``solve(..., init="current")`` from the same cameras; step 0 is where it began."""
    from ptz3d.control import Problem, solve

    app.state.reset()
    start = app.state.evaluation().to_dict()
    ref = solve(Problem(app.state.site, app.state.cameras), "pq-vpf", iterations=10, init="current")
    app.start_solve("pq-vpf", 10).join(timeout=120)
    assert app.state.cameras == tuple(ref.cameras)
    assert app.state.evaluation().coverage == ref.evaluation.coverage
    assert app._progress.value == 100.0 and "pq-vpf: coverage" in app._status.content
    app.step_history(0)
    assert app.state.evaluation().to_dict() == start
    app.step_history(int(app._history.max))
    assert app.state.cameras == tuple(ref.cameras)
    assert app.state.undo() and app.state.evaluation().to_dict() == start  # the solve was one undo step


def test_cancel_ends_a_solve_and_leaves_the_cameras(app):
    app.state.reset()
    before = app.state.cameras
    thread = app.start_solve("pq-vpf", 100_000)
    assert app.start_solve("pq-vpf", 10) is None  # one solve at a time
    app.cancel_solve()
    thread.join(timeout=60)
    assert not thread.is_alive() and app.state.cameras == before and "cancelled" in app._status.content


def test_the_serve_benchmark_times_a_move_against_a_full_evaluation():
    """``ptz3d bench --serve``'s code path on a reduced protocol scene (no render: the browser tests draw)."""
    from ptz3d.bench.serve import serve_timings
    from ptz3d.experiments.protocol import protocol_scene

    r = serve_timings(protocol_scene("buildings", 0, n_cameras=4, size=30.0), repeat=3, render=False)
    assert r["cameras"] == 4 and r["move_ms"] > 0 and r["full_evaluation_ms"] > 0
    assert r["ratio"] == pytest.approx(r["full_evaluation_ms"] / r["move_ms"])
    assert r["page_move_ms"] > 0
    assert r["colour_bytes_all_samples"] == 3 * r["samples"] and 0 < r["colour_bytes_per_move"] <= r["colour_bytes_all_samples"]


def test_outlines_are_drawn_around_seen_pedestrians_only():
    from ptz3d.serve.app import outline_pedestrians

    image = np.zeros((60, 80, 3), dtype=np.uint8)
    boxes = np.array([[10.0, 10.0, 10.0, 20.0], [50.0, 10.0, 10.0, 20.0], [30.0, 40.0, 5.0, 5.0]])
    out = outline_pedestrians(image, boxes, np.array([0.5, 0.8, 0.0]))
    assert tuple(out[10, 15]) == (255, 170, 0)   # Q_p 0.5, at or below eps_p 0.6: amber, top edge
    assert tuple(out[20, 10]) == (255, 170, 0)   # left edge
    assert tuple(out[30, 55]) == (40, 200, 60)   # Q_p 0.8: green, bottom edge (y = 10 + 20)
    assert not out[38:47, 28:37].any()           # Q_p 0: not seen, not drawn
    assert not out[15:25, 13:18].any()           # the box's inside is left as it was
    assert image.sum() == 0                      # the input is not drawn on


def test_the_view_from_the_panorama_is_the_cut_view(app):
    """The toggle shows the camera's view cut from its panorama, as ``ptz3d views`` cuts it (at the preview size)."""
    import dataclasses

    from ptz3d.files.images import read_panorama
    from ptz3d.render.panorama import extract_view, pinhole_of
    from ptz3d.serve.app import PREVIEW_WIDTH

    app.state.reset()
    cam = app.state.camera("C1")
    small = dataclasses.replace(cam, resolution=(PREVIEW_WIDTH, PREVIEW_WIDTH * 3 // 4))
    expected = extract_view(read_panorama(cam.panorama), pinhole_of(small), yaw_offset=cam.pano_yaw_offset)
    assert np.array_equal(app.view_image(small, from_panorama=True), expected)
    rendered = app._renderer.submit(app.view_image, small).result()  # OpenGL: in the page's render thread
    assert rendered.shape == expected.shape
    # A render of the mesh and the panorama (itself a render) agree broadly: same sky, ground and buildings.
    assert np.abs(rendered.astype(float) - expected).mean() < 25.0


def test_play_walks_the_pedestrian_bodies(free_port, tmp_path):
    from ptz3d.pedestrians import at_time
    from ptz3d.serve.app import ServeApp
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    site = Site.from_scene(read_scene(ASSETS / "street_line.toml"))
    app = ServeApp(ServeState(site), tmp_path / "out", port=free_port)
    try:
        p = site.scene.pedestrians[0]
        app.walk(3.0)
        x, y = at_time(p, 3.0).position
        assert np.allclose(app._pedestrians[p.name].position[:2], (x, y)) and x == pytest.approx(p.position[0] + 1.5)
        assert app._clock.content == "t = 3.0 s"
    finally:
        app.close()


def _fan_area(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k], :2] for k in range(3))
    u, v = b - a, c - a
    return float(np.sum(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])) / 2)


def test_a_footprint_is_filled_with_the_area_it_outlines():
    from ptz3d.camera import PTZCamera
    from ptz3d.serve.app import footprint_fill, footprint_segments

    # Nadir at 10 m: the 2h tan(hfov/2) x 2h tan(vfov/2) rectangle, a quadrilateral (two triangles).
    cam = PTZCamera("c", (0.0, 0.0, 10.0))
    hfov, vfov = cam.fov
    vertices, faces = footprint_fill(footprint_segments(cam, 0.0, 25.0))
    assert faces.shape == (2, 3)
    assert _fan_area(vertices, faces) == pytest.approx(20 * np.tan(hfov / 2) * 20 * np.tan(vfov / 2), rel=1e-9)
    # At the horizon the range arc cuts it: the fan still covers exactly the outlined (convex) polygon.
    cam = PTZCamera("c", (0.0, 0.0, 10.0), tilt=0.0)
    segs = footprint_segments(cam, 0.0, 25.0)
    vertices, faces = footprint_fill(segs)
    xy = segs[:, 0, :2]
    shoelace = abs(np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])) / 2
    assert len(faces) == len(segs) - 2 and _fan_area(vertices, faces) == pytest.approx(shoelace, rel=1e-9)


def test_each_camera_draws_its_footprint_outlined_and_filled_in_its_colour(app):
    app.select("C1")
    lines, fill = app._footprints["C1"]
    assert tuple(int(v) for v in np.ravel(fill.color)[:3]) == RED and 0 < fill.opacity < 1
    assert tuple(int(v) for v in np.ravel(app._footprints["C2"][1].color)[:3]) == YELLOW


def test_frustums_are_sized_to_the_site_and_the_camera_spacing():
    from ptz3d.serve.app import frustum_size

    assert frustum_size([(50.0, 50.0, 5.0)], (100.0, 100.0)) == pytest.approx(4.0)       # 1/25 of the ROI
    assert frustum_size([(5.0, 5.0, 5.0)], (20.0, 10.0)) == pytest.approx(2.0)           # at least 2 m
    # Two cameras 40 m apart in a 1 km city: a quarter of that, not 40 m.
    assert frustum_size([(0.0, 0.0, 10.0), (40.0, 0.0, 10.0)], (1000.0, 1000.0)) == pytest.approx(10.0)


def test_a_site_of_many_cameras_names_the_selected_one_only(free_port, tmp_path):
    from ptz3d.experiments.protocol import protocol_scene
    from ptz3d.serve.app import LABELS_MAX, ServeApp
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    page = ServeApp(ServeState(Site.from_scene(protocol_scene("empty", 0, n_cameras=LABELS_MAX + 5, size=40.0))),
                    tmp_path, port=free_port, views=False)
    try:
        first = page.state.selected
        assert list(page._labels) == [first]
        page.select("C7")
        assert list(page._labels) == ["C7"]
    finally:
        page.close()
