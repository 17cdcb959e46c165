"""Pedestrians: motion, bodies, analytic boxes, Q_p (2026 eq. 18-23), eq. 32 zoom,
the pq-vpf pedestrian stage, tracking with hand-off, and the commands."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.cli import main
from ptz3d.site import Site
from ptz3d.control import Problem, solve
from ptz3d.control.vpf import follow_zoom
from ptz3d.files.scene_writer import write_scene
from ptz3d.pedestrians import (
    analytic_boxes, at_time, body_corners, centre_distance, occupancy, pedestrian_quality, resolution_quality,
    view_quality, zoom_for_box,
)
from ptz3d.scene import Building, Pedestrian, Scene
from ptz3d.sim.tracking import TrackOptions, track

W, H = 1280, 960


# --------------------------------------------------------------------------
# motion and body
# --------------------------------------------------------------------------

def test_walk_along_a_path_then_stop():
    p = Pedestrian("P", (10.0, 10.0), path=((20.0, 10.0), (20.0, 20.0)), speed=1.0)
    assert at_time(p, 5.0).position == (15.0, 10.0) and at_time(p, 5.0).heading == 0.0
    assert at_time(p, 15.0).position == (20.0, 15.0) and at_time(p, 15.0).heading == 90.0
    assert at_time(p, 40.0).position == (20.0, 20.0)  # 20 m walked by t = 20 s, then it stands


def test_loop_closes_back_to_the_start():
    # (0,0) -> (4,0) -> (4,3) -> back to (0,0): legs 4, 3, 5 m; one turn is 12 s at 1 m/s.
    p = Pedestrian("P", (0.0, 0.0), path=((4.0, 0.0), (4.0, 3.0)), speed=1.0, loop=True)
    q = at_time(p, 9.5)  # 2.5 m into the 5 m leg from (4, 3) to (0, 0)
    assert q.position == pytest.approx((2.0, 1.5))
    assert q.heading == pytest.approx(math.degrees(math.atan2(-3.0, -4.0)) % 360.0)
    assert at_time(p, 13.0).position == pytest.approx((1.0, 0.0))


def test_standing_pedestrian_keeps_its_place_and_heading():
    p = Pedestrian("P", (3.0, 4.0), heading=123.0)
    assert at_time(p, 100.0) == p


def test_body_corners_are_the_turned_box_on_the_ground():
    p = Pedestrian("P", (5.0, 5.0), heading=90.0, width=0.4, height=1.8)
    c = body_corners([p], ground_z=2.0)[0]
    assert c.shape == (8, 3)
    assert c[:, 0].min() == pytest.approx(4.8) and c[:, 0].max() == pytest.approx(5.2)
    assert c[:, 1].min() == pytest.approx(4.8) and c[:, 1].max() == pytest.approx(5.2)
    assert sorted(set(np.round(c[:, 2], 9))) == [2.0, 3.8]


def test_analytic_box_of_a_pedestrian_straight_ahead():
    # A horizontal camera at mid-body height 10 m from the body's centre: the
    # near face (x = 9.8) spans +-0.2 m across and +-0.9 m up and down.
    cam = PTZCamera("C", (0.0, 0.0, 0.9), pan=0.0, tilt=0.0, resolution=(W, H))
    box = analytic_boxes([cam], [Pedestrian("P", (10.0, 0.0))])[0, 0]
    f = cam.focal_px
    want = (W / 2 - f * 0.2 / 9.8, H / 2 - f * 0.9 / 9.8, 2 * f * 0.2 / 9.8, 2 * f * 0.9 / 9.8)
    assert box == pytest.approx(want, abs=1e-9)


def test_analytic_box_is_nan_behind_the_camera_and_clipped_at_the_border():
    cam = PTZCamera("C", (0.0, 0.0, 0.9), pan=0.0, tilt=0.0, resolution=(W, H))
    assert np.isnan(analytic_boxes([cam], [Pedestrian("P", (-10.0, 0.0))])[0, 0]).all()
    # Half a body past the right border at 10 m: the box stops at u = W.
    y = -math.tan(cam.fov[0] / 2) * 10.0
    box = analytic_boxes([cam], [Pedestrian("P", (10.0, y))])[0, 0]
    assert box[0] + box[2] == pytest.approx(W)


# --------------------------------------------------------------------------
# quality (2026 eq. 18-23) and eq. 32
# --------------------------------------------------------------------------

def centred(w: float, h: float) -> np.ndarray:
    return np.array([W / 2 - w / 2, H / 2 - h / 2, w, h])


def test_occupancy_and_resolution_quality_by_hand():
    box = centred(0.5 * W, 0.25 * H)
    assert occupancy(box, (W, H)) == pytest.approx(0.5)
    assert resolution_quality(box, (W, H)) == pytest.approx(0.5)  # at rho_0 the logistic is 1/2
    big = centred(0.2 * W, 0.8 * H)  # rho = 0.8
    assert resolution_quality(big, (W, H)) == pytest.approx(1 / (1 + math.exp(-defaults.K_PR * 0.3)))


def test_view_quality_falls_away_from_the_centre():
    d_i = 0.5 * math.hypot(W, H)
    assert centre_distance(centred(10, 10), (W, H)) == pytest.approx(0.0)
    assert view_quality(centred(10, 10), (W, H)) == pytest.approx(1 / (1 + math.exp(-defaults.K_PV * defaults.D_0)))
    # A box centred d_0 * d_I from the image centre along the diagonal: Q_pv = 1/2.
    s = defaults.D_0 * d_i / math.hypot(W, H)
    box = np.array([W / 2 + s * W - 5, H / 2 + s * H - 5, 10, 10])
    assert view_quality(box, (W, H)) == pytest.approx(0.5)
    assert view_quality(box, (W, H)) < view_quality(centred(10, 10), (W, H))


def test_pedestrian_quality_weights_and_missing_boxes():
    box = centred(0.5 * W, 0.1 * H)
    q = pedestrian_quality(box, (W, H))
    assert q == pytest.approx(0.5 * resolution_quality(box, (W, H)) + 0.5 * view_quality(box, (W, H)))
    assert pedestrian_quality(np.full(4, np.nan), (W, H)) == 0.0


def test_eq32_zoom_on_a_hand_made_box():
    box = np.array([590.0, 330.0, 100.0, 300.0])  # min(1280/100, 960/300) = 3.2; at L = 2: floor(6.4) = 6
    assert zoom_for_box(box, (W, H), 2.0, (1.0, 20.0)) == 6.0
    assert zoom_for_box(box, (W, H), 2.0, (1.0, 5.0)) == 5.0  # clamped to the zoom range
    assert zoom_for_box(np.full(4, np.nan), (W, H), 2.0, (1.0, 20.0)) == 2.0


def test_follow_zoom_keeps_an_off_centre_box_in_the_image():
    cam = PTZCamera("C", (0.0, 0.0, 10.0), resolution=(W, H))
    box = np.array([W - 200.0, H / 2 - 50, 100.0, 100.0])  # right edge 100 px from the border
    # Its far edge is at 540 / 640 of the half width: zoom at most 640 / 540 (times the margin).
    assert follow_zoom(cam, box[None], margin=1.0) == pytest.approx(640 / 540, rel=1e-5)
    assert follow_zoom(cam, centred(100, 100)[None], margin=1.0) == 9.0  # eq. 32: floor(9.6)


def edge_scene() -> Scene:
    """One camera 10 m high that sees a pedestrian near the left border of its image."""
    cam = PTZCamera("C1", (20.0, 5.0, 10.0)).aimed_at(np.array([20.0, 20.0, 0.0]))
    ped = Pedestrian("P1", (13.0, 19.0))
    return Scene("edge", (40.0, 40.0), 1.0, pedestrians=(ped,), cameras=(cam,))


def test_attraction_pulls_the_camera_toward_an_under_served_pedestrian():
    scene = edge_scene()
    problem = Problem.from_scene(scene)
    q0 = problem.pedestrian_views(scene.cameras).quality[0, 0]
    assert 0.0 < q0 <= 0.6  # seen, but badly: the stage must act
    r = solve(problem, "pq-vpf", init="current", iterations=0, pedestrian_iterations=10)
    aim0, aim1 = scene.cameras[0].aim_point(), r.cameras[0].aim_point()
    ped = np.array(scene.pedestrians[0].position)
    assert np.linalg.norm(aim1[:2] - ped) < np.linalg.norm(aim0[:2] - ped) - 1.0
    assert r.following[0].camera == "C1" and r.following[0].qp > q0
    # The result file carries the same, as plain JSON.
    assert r.to_dict()["extra"]["pedestrians"][0] == {"name": r.following[0].pedestrian, "camera": "C1",
                                                      "qp": r.following[0].qp, "best_qp": r.following[0].best_qp}
    assert r.cameras[0].zoom > 1.0  # eq. 32 zoomed it in


def test_pedestrian_stage_is_off_by_default_and_deterministic():
    problem = Problem.from_scene(edge_scene())
    plain = solve(problem, "pq-vpf", seed=3)
    assert not plain.following and "pedestrians" not in plain.to_dict()["extra"]
    a = solve(problem, "pq-vpf", seed=3, pedestrian_iterations=5)
    b = solve(problem, "pq-vpf", seed=3, pedestrian_iterations=5)
    assert a.cameras == b.cameras and a.extra == b.extra and a.following == b.following


# --------------------------------------------------------------------------
# tracking with hand-off
# --------------------------------------------------------------------------

def handoff_scene() -> Scene:
    """Two cameras 40 m apart on a 60 m street, a 10 m block between them on their side.

    A walker goes along y = 10 from x = 8 to x = 52. Line of sight is tested to
    the centre of the walker's 1 m cell, (floor(x) + 0.5, 10.5). The block
    (x 28-32, y 0-7, 10 m tall) cuts the line from A at (10, 2) once that line
    passes below the corner (28, 7): 2 + 18 * 8.5 / (x_c - 10) < 7, x_c > 40.6,
    so A loses the walker from x = 41 on. B at (50, 2) sees past the corner
    (32, 7) once 50 - x_c < 30.6, from x = 19 on. Both see it for 19 <= x < 41.
    """
    cams = (PTZCamera("A", (10.0, 2.0, 4.0), hfov=math.radians(40.0), resolution=(640, 360)),
            PTZCamera("B", (50.0, 2.0, 4.0), hfov=math.radians(40.0), resolution=(640, 360)))
    walker = Pedestrian("P1", (8.0, 10.0), path=((52.0, 10.0),), speed=1.0)
    return Scene("handoff", (60.0, 15.0), 1.0, buildings=(Building((28.0, 0.0), (4.0, 7.0, 10.0)),),
                 pedestrians=(walker,), cameras=cams)


def test_a_walker_is_handed_from_one_camera_to_the_other():
    result = track(Site.from_scene(handoff_scene()), TrackOptions(duration=44.0, dt=2.0, scene_iterations0=20))
    cams = [s["pedestrians"][0]["camera"] for s in result.steps]
    x = [8.0 + s["time"] for s in result.steps]
    assert cams[0] == "A" and cams[-1] == "B"
    first_b = x[cams.index("B")]
    # The hand-off happens once B sees the walker, and no later than the first
    # step (x = 42, steps of 2 m) at which A no longer does.
    assert 19.0 <= first_b <= 42.0
    ped = result.summary["pedestrians"][0]
    assert ped["handoffs"] >= 1 and ped["covered_when_visible"] == 1.0
    assert set(result.summary) >= {"steps", "mean_scene_coverage", "pedestrians"}
    assert set(ped) >= {"name", "covered_fraction", "handoffs", "mean_qp", "min_qp"}


def test_tracking_is_deterministic():
    a = track(Site.from_scene(handoff_scene()), TrackOptions(duration=6.0, dt=2.0, scene_iterations0=10))
    b = track(Site.from_scene(handoff_scene()), TrackOptions(duration=6.0, dt=2.0, scene_iterations0=10))
    assert a.steps == b.steps


# --------------------------------------------------------------------------
# the commands
# --------------------------------------------------------------------------

def test_track_cli_writes_steps_summary_and_animation(tmp_path, capsys):
    scene = write_scene(handoff_scene(), tmp_path / "street.toml")
    rc = main(["track", str(scene), "--duration", "6", "--dt", "2", "-o", str(tmp_path / "out")])
    assert rc == 0
    lines = (tmp_path / "out" / "steps.jsonl").read_text().splitlines()
    assert len(lines) == 4 and json.loads(lines[0])["step"] == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["steps"] == 4 and summary["pedestrians"][0]["name"] == "P1"
    assert (tmp_path / "out" / "animation.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")


@pytest.mark.parametrize("extra, words", [(["--alpha", "1,1"], "--alpha"), (["--every", "0"], "--every")])
def test_track_cli_refuses_bad_options(tmp_path, capsys, extra, words):
    scene = write_scene(handoff_scene(), tmp_path / "street.toml")
    rc = main(["track", str(scene), "--duration", "4", "-o", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_track_cli_refuses_a_scene_without_pedestrians(tmp_path, capsys):
    scene = write_scene(Scene("e", (20.0, 20.0), 1.0, cameras=(PTZCamera("C", (5.0, 5.0, 5.0)),)), tmp_path / "e.toml")
    rc = main(["track", str(scene), "--duration", "4", "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "pedestrians" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_pedestrian_experiment_reduced_writes_every_output(tmp_path, capsys):
    # The HOG source takes seconds a view (tests/test_box_sources.py checks its counts): left out here.
    rc = main(["experiment", "pedestrians", "--reduced", "--boxes", "analytic,render", "-o", str(tmp_path)])
    assert rc == 0
    for rel in ("static/static.md", "static/static.csv", "static/figure8.png", "static/maps.png",
                "static/cameras.json", "static/hog.md", "static/boxes.md", "static/boxes.csv",
                "tracking/line-render/summary.json", "tracking/circle-render/steps.jsonl", "crowds/crowds.md", "crowds/crowds.csv", "crowds/figure9.png", "tracking/tracking.md",
                "tracking/line/steps.jsonl", "tracking/circle/summary.json", "tracking/circle/animation.gif"):
        assert (tmp_path / rel).stat().st_size > 0, rel
    rows = (tmp_path / "static" / "static.csv").read_text().splitlines()
    assert len(rows) == 5  # header + four methods
    boxes = (tmp_path / "static" / "boxes.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in boxes[1:]] == ["analytic", "render"]
    # The analytic source is the pedestrian stage of the static table: the same mean Q_p.
    static = {r.split(",")[0]: r for r in rows[1:]}
    assert boxes[1].split(",")[-4] == static["pq-vpf + pedestrians"].split(",")[-1]
    render = json.loads((tmp_path / "tracking" / "circle-render" / "summary.json").read_text())
    assert render["boxes"] == "render" and render["detector"] is None


def test_experiment_refuses_an_unknown_part(tmp_path, capsys):
    rc = main(["experiment", "pedestrians", "--parts", "static,parade", "-o", str(tmp_path / "x")])
    assert rc == 2 and "parade" in capsys.readouterr().err


def test_pedestrian_scene_assets_are_what_the_tool_writes(tmp_path):
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, str(root / "tools" / "make_pedestrian_scenes.py"), "-o", str(tmp_path)],
                   check=True, capture_output=True)
    for name in ("pedestrians_static.toml", "pedestrians_crowd_100.toml", "street_line.toml", "street_circle.toml"):
        assert (tmp_path / name).read_text() == (root / "assets" / name).read_text(), name


def test_recover_restarts_only_gain_and_keep_the_following_cameras():
    from ptz3d.experiments.pedestrian_scenes import static_scene

    scene = static_scene()
    base = Problem.from_scene(scene)
    start = solve(base, "pq-vpf", iterations=20, seed=0)
    problem = base.with_cameras(start.cameras)
    plain = solve(problem, "pq-vpf", init="current", iterations=0, pedestrian_iterations=10)
    again = solve(problem, "pq-vpf", init="current", iterations=0, pedestrian_iterations=10, recover_restarts=2,
                  recover_iterations=10)
    assert again.evaluation.rho >= plain.evaluation.rho
    following = {f.camera for f in plain.following if f.camera}
    assert following
    for a, b in zip(plain.cameras, again.cameras):
        if a.name in following:
            assert a == b  # held: the pedestrians keep their views


def test_pedestrian_details_of_one_pedestrian_straight_ahead(tmp_path, capsys):
    # A level camera at the box's mid-height, looking east at a pedestrian facing it: the box's near
    # face (0.2 m nearer) fills h = f * 1.8 / (d - 0.2) px, centred. With f = 1280 / (2 tan 30 deg) and
    # d - 0.2 = f * 1.8 / 480, h is half the 960 px image: Q_pr = 1 / (1 + e^0) = 0.5; the centre
    # distance is 0, so Q_pv = 1 / (1 + e^(10 (0 - 0.8))); Q_p = their mean (eq. 23).
    f = 1280 / (2 * math.tan(math.radians(30.0)))
    d = 0.2 + f * 1.8 / 480
    cam = PTZCamera("C", (0.0, 20.0, 0.9), pan=0.0, tilt=0.0)
    far = PTZCamera("F", (0.0, 39.0, 10.0), pan=math.radians(90.0), tilt=math.radians(80.0))   # sees neither
    ped, away = Pedestrian("P", (d, 20.0), heading=180.0), Pedestrian("Q", (10.0, 38.0))   # 61 deg off C's axis
    scene = Scene("one", (40.0, 40.0), 1.0, cameras=(cam, far), pedestrians=(ped, away))
    details = Problem.from_scene(scene).pedestrian_details(scene.cameras)
    p, q = details
    assert (p["name"], p["covered"], p["camera"]) == ("P", True, "C")
    np.testing.assert_allclose(p["box"], [640 - f * 0.2 / (d - 0.2), 240.0, 640 + f * 0.2 / (d - 0.2), 720.0], atol=1e-6)
    q_pv = 1 / (1 + math.exp(10 * (0 - 0.8)))
    assert p["q_pr"] == pytest.approx(0.5, abs=1e-9) and p["q_pv"] == pytest.approx(q_pv, abs=1e-9)
    assert p["q_p"] == pytest.approx(0.5 * 0.5 + 0.5 * q_pv, abs=1e-9)
    assert q == {"name": "Q", "covered": False, "camera": None, "box": None, "q_pr": 0.0, "q_pv": 0.0, "q_p": 0.0}
    # ptz3d evaluate --json reports the same list.
    path = write_scene(scene, tmp_path / "one.toml")
    assert main(["evaluate", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pedestrian_details"] == details
