"""The 2026 paper's pedestrian baselines: ``vsntmt`` (Giordano 2022) and ``csdvsn`` (Ding 2012).

Small flat scenes (40 m x 40 m, interval 1 m, no buildings, cameras 10 m up,
pan 0 = east, tilt below the horizon). Pedestrians stand at cell centres, so
the sample of their cell is their own position. The hand derivations use the
camera model of ``ptz3d.camera``: a camera at C with pan p and tilt t puts a
ground point X at camera-frame ``x = (X - C) . (sin p, -cos p, 0)`` and depth
``z = (X - C) . (cos t cos p, cos t sin p, -sin t)``; it is in the image when
``|x| <= z tan(hfov / 2)`` (hfov 60 deg at zoom 1, f = 640 / tan 30 deg = 1108.5 px).

Both methods see pedestrians by the project's single rule,
``Problem.pedestrian_views`` (coverage model at the feet, line of sight to the
cell, box in the image); where a pedestrian stands at its cell centre that is
the coverage model's X_ci at its sample.
"""

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera, project_points
from ptz3d.control import CONTROLLERS, Problem, options_for, solve
from ptz3d.control.csdvsn import in_front
from ptz3d.pedestrians import analytic_boxes, centre_distance
from ptz3d.scene import Pedestrian, Scene

R = math.radians


def make_problem(cameras, pedestrians=()) -> Problem:
    return Problem.from_scene(Scene("peds", (40.0, 40.0), 1.0, pedestrians=tuple(pedestrians), cameras=tuple(cameras)))


def sees(problem: Problem, cameras, name: str, pedestrian: str) -> bool:
    """The shared rule: camera ``name`` sees ``pedestrian`` (``Problem.pedestrian_views``)."""
    i = [c.name for c in cameras].index(name)
    j = [p.name for p in problem.scene.pedestrians].index(pedestrian)
    return bool(problem.pedestrian_views(list(cameras)).seen[i, j])


def d_over_dI(cam: PTZCamera, ped: Pedestrian) -> float:
    return float(centre_distance(analytic_boxes([cam], [ped])[0, 0], cam.resolution))


# --------------------------------------------------------------------------
# the scene both methods solve
# --------------------------------------------------------------------------

def mixed_problem() -> Problem:
    """Three cameras, three pedestrians facing three ways."""
    cams = (PTZCamera("A", (5.0, 20.0, 10.0), pan=0.0, tilt=R(30)),
            PTZCamera("B", (35.0, 5.0, 10.0), pan=R(90), tilt=R(35)),
            PTZCamera("C", (20.0, 35.0, 10.0), pan=R(270), tilt=R(40)))
    peds = (Pedestrian("P1", (22.5, 20.5), heading=180.0),
            Pedestrian("P2", (30.5, 20.5), heading=90.0),
            Pedestrian("P3", (10.5, 30.5), heading=0.0))
    return make_problem(cams, peds)


@pytest.mark.parametrize("method", ["vsntmt", "csdvsn"])
def test_registered_solvable_and_deterministic(method):
    assert method in CONTROLLERS
    p = mixed_problem()
    a, b = solve(p, method), solve(p, method)
    assert a.method == method
    assert a.cameras == b.cameras
    assert a.extra == b.extra
    assert [h["objective"] for h in a.history] == [h["objective"] for h in b.history]
    # One history entry for the start and one per iteration that changed something.
    assert [h["iteration"] for h in a.history] == list(range(len(a.history)))
    rows = a.extra["pedestrians"]
    assert [r["name"] for r in rows] == ["P1", "P2", "P3"]
    assert a.extra["mean_qp"] == pytest.approx(np.mean([r["qp"] for r in rows]))
    for r in rows:
        assert 0.0 <= r["qp"] <= 1.0
        # A best camera is named exactly where it sees the pedestrian.
        assert (r["camera"] is None) == (r["qp"] == 0.0)
        if r["camera"] is not None:
            assert sees(p, a.cameras, r["camera"], r["name"])


@pytest.mark.parametrize("method", ["vsntmt", "csdvsn"])
def test_both_raise_the_mean_pedestrian_quality_of_the_mixed_scene(method):
    r = solve(mixed_problem(), method)
    assert r.extra["mean_qp"] > r.extra["mean_qp_start"]


@pytest.mark.parametrize("method", ["vsntmt", "csdvsn"])
def test_the_reported_qp_is_the_shared_rules(method):
    # Q_p in Result.extra is Problem.pedestrian_views' Q_p of the returned cameras, best camera first,
    # so the baselines and pq-vpf are scored alike (start and end).
    p = mixed_problem()
    r = solve(p, method)
    for cams, mean in ((p.cameras, r.extra["mean_qp_start"]), (r.cameras, r.extra["mean_qp"])):
        q = p.pedestrian_views(list(cams)).quality
        assert mean == pytest.approx(q.max(axis=0).mean(), abs=1e-12)
    q = p.pedestrian_views(list(r.cameras)).quality
    for j, row in enumerate(r.extra["pedestrians"]):
        assert row["qp"] == pytest.approx(q[:, j].max(), abs=1e-12)
        if row["camera"] is not None:
            assert row["camera"] == r.cameras[int(q[:, j].argmax())].name


def test_at_cell_centres_the_shared_rule_is_the_coverage_models_x_ci():
    p = mixed_problem()
    for method in ("initial", "vsntmt", "csdvsn"):
        cams = list(solve(p, method).cameras)
        cov = p.coverage(cams)
        seen = p.pedestrian_views(cams).seen
        for i in range(len(cams)):
            assert np.array_equal(seen[i], np.isin(p.pedestrian_samples, cov.indices[i]))


@pytest.mark.parametrize("method", ["vsntmt", "csdvsn"])
def test_a_scene_without_pedestrians_is_returned_unchanged(method):
    p = make_problem(mixed_problem().cameras)
    r = solve(p, method)
    assert r.cameras == p.cameras
    assert len(r.history) == 1 and r.iterations == 0
    assert r.extra["pedestrians"] == [] and r.extra["mean_qp"] == 0.0


@pytest.mark.parametrize(("method", "option"), [("vsntmt", {"pan_step_deg": 0.0}), ("vsntmt", {"zoom_step": -1.0}),
                                                ("csdvsn", {"face_angle_deg": 200.0})])
def test_invalid_options_are_refused(method, option):
    with pytest.raises(ValueError, match=next(iter(option))):
        options_for(method, **option)


# --------------------------------------------------------------------------
# vsntmt
# --------------------------------------------------------------------------

# Camera A at (5, 20, 10), pan 0 (east), tilt 30 deg: a ground point at x = 22.5 has depth
# z = 0.866 * 17.5 + 0.5 * 10 = 20.16 m and image half-width z tan 30 = 11.64 m, so
# y = 29.5 (|x| = 9.5) is inside, near the left border (u = 640 - 1108.5 * 9.5 / 20.16 = 118 px),
# and y = 32.5 (|x| = 12.5) is outside. Panned 5 deg toward +y, that point has
# |x| = 12.5 cos 5 - 17.5 sin 5 = 10.93 m and z tan 30 = (0.866 (17.5 cos 5 + 12.5 sin 5) + 5) tan 30 = 12.15 m: inside.
CAM_A = PTZCamera("A", (5.0, 20.0, 10.0), pan=0.0, tilt=R(30))


def test_vsntmt_centres_a_pedestrian_near_the_border():
    ped = Pedestrian("P", (22.5, 29.5))
    p = make_problem([CAM_A], [ped])
    before = d_over_dI(CAM_A, ped)
    assert before == pytest.approx(0.66, abs=0.03)  # u = 118 px, v near the middle: about 522 / 800
    r = solve(p, "vsntmt")
    after = d_over_dI(r.cameras[0], ped)
    # One pan or tilt step (2 deg) moves the image by 1108.5 tan 2 deg = 39 px = 0.05 d_I:
    # the climb stops within about a step of the centre.
    assert after < 0.1 < before
    assert sees(p, r.cameras, "A", "P")
    assert r.extra["pedestrians"][0]["qp"] > r.extra["mean_qp_start"]
    assert r.iterations < r.options["iterations"]  # it stopped because no camera moved


def test_vsntmt_turns_to_a_pedestrian_one_step_out_of_view():
    ped = Pedestrian("P", (22.5, 32.5))
    p = make_problem([CAM_A], [ped])
    assert not sees(p, p.cameras, "A", "P")
    r = solve(p, "vsntmt", pan_step_deg=5.0)
    assert sees(p, r.cameras, "A", "P")
    assert r.extra["pedestrians"][0]["camera"] == "A"
    assert r.extra["mean_qp_start"] == 0.0 < r.extra["mean_qp"]
    # With 2 deg steps it is two moves away, and a one-move climb sees no gain: A stays.
    assert solve(p, "vsntmt", pan_step_deg=2.0).cameras == p.cameras


def test_vsntmt_leaves_a_camera_without_pedestrians_alone():
    ped = Pedestrian("P", (22.5, 29.5))
    far = PTZCamera("F", (35.0, 5.0, 10.0), pan=R(270), tilt=R(40))  # looks south, away from P
    r = solve(make_problem([CAM_A, far], [ped]), "vsntmt")
    assert r.cameras[1] == far
    assert r.cameras[0] != CAM_A


# --------------------------------------------------------------------------
# csdvsn
# --------------------------------------------------------------------------

def test_in_front_is_the_angle_between_heading_and_camera():
    peds = np.array([[0.0, 0.0]])
    cams = np.array([[10.0, 0.0], [-10.0, 0.0], [5.0, 5.0 * math.tan(R(60))], [5.0, 5.0 * math.tan(R(61))], [0.0, 0.0]])
    assert in_front(cams, peds, np.array([0.0]), 60.0)[:, 0].tolist() == [True, False, True, False, False]
    # Heading north: only a camera to the north is in front.
    assert in_front(cams[:2], peds, np.array([90.0]), 60.0)[:, 0].tolist() == [False, False]


# A pedestrian at (20.5, 20.5) facing east; W looks at it from the west (its back), E
# stands east of it (in front: 2 deg off its heading) but looks north, away from it.
WEST = PTZCamera("W", (5.0, 20.0, 10.0), pan=0.0, tilt=R(30))
EAST = PTZCamera("E", (35.0, 21.0, 10.0), pan=R(90), tilt=R(30))


def test_csdvsn_hands_a_back_view_to_the_camera_in_front():
    ped = Pedestrian("P", (20.5, 20.5), heading=0.0)
    p = make_problem([WEST, EAST], [ped])
    assert sees(p, p.cameras, "W", "P") and not sees(p, p.cameras, "E", "P")
    r = solve(p, "csdvsn")
    east = r.cameras[1]
    assert r.extra["assignment"] == {"P": "E"}
    assert r.extra["faces_seen"] == ["P"]
    assert sees(p, r.cameras, "E", "P")
    assert r.cameras[0] == WEST  # the camera left without a pedestrian keeps its pose
    # The optical axis passes through the body centre (20.5, 20.5, 0.9).
    centre = np.array([20.5, 20.5, 0.9])
    v = centre - east.center
    axis = east.rotation[:, 2]
    assert np.linalg.norm(v - (v @ axis) * axis) < 0.5
    # Eq. 32 by hand: the body box's corners (x +- 0.2, y +- 0.2, z 0 or 1.8) projected at
    # zoom 1, then floor(min(W / w, H / h) * 1), clamped to [1, 20].
    wide = east.with_ptz(zoom=1.0)
    corners = np.array([[20.5 + sx, 20.5 + sy, z] for sx in (-0.2, 0.2) for sy in (-0.2, 0.2) for z in (0.0, 1.8)])
    uv = project_points(corners, wide).uv
    w, h = np.ptp(uv[:, 0]), np.ptp(uv[:, 1])
    assert east.zoom == float(np.clip(math.floor(min(1280 / w, 960 / h)), 1.0, 20.0))
    # The box then fills the image along its tighter side, so Q_p is high.
    assert r.extra["pedestrians"][0] == {"name": "P", "camera": "E", "qp": pytest.approx(r.extra["mean_qp"])}
    assert r.extra["mean_qp"] > 0.9 > r.extra["mean_qp_start"]


def test_csdvsn_keeps_a_pedestrian_facing_no_camera_as_it_is():
    ped = Pedestrian("Q", (20.5, 30.5), heading=90.0)  # facing north; both cameras are south of it
    p = make_problem([WEST, EAST], [ped])
    start = solve(p, "initial")
    r = solve(p, "csdvsn")
    assert r.cameras == p.cameras
    assert r.extra["faces_seen"] == []
    assert r.extra["mean_qp"] == r.extra["mean_qp_start"]
    assert r.evaluation.rho == start.evaluation.rho


def test_csdvsn_gives_each_pedestrian_its_own_camera_where_it_can():
    # Two pedestrians facing east, 3 m apart; E is in front of both (2 and 10 deg off their
    # heading), W behind both. P (first in scene order) takes E; S finds no free camera in
    # front, so it keeps the camera it had (W, a back view) and W keeps its pose.
    peds = (Pedestrian("P", (20.5, 20.5), heading=0.0), Pedestrian("S", (20.5, 23.5), heading=0.0))
    p = make_problem([WEST, EAST], peds)
    start = solve(p, "initial")
    assert sees(p, start.cameras, "W", "S")
    r = solve(p, "csdvsn")
    assert r.extra["assignment"] == {"P": "E", "S": "W"}
    assert r.extra["faces_seen"] == ["P"]
    assert r.cameras[0] == WEST
    assert sees(p, r.cameras, "W", "S")
    assert r.iterations == 2  # one round of reassignment, one that changes nothing


def test_csdvsn_takes_a_walkers_heading_along_its_path():
    # The record says heading 180 (facing W), but the walker's path leads east, so at time 0 it
    # faces east (ptz3d.pedestrians.at_time) and E, not W, is in front of it. A 180 deg turn
    # leaves the square body's box as it was, so the rest is the back-view case above.
    ped = Pedestrian("P", (20.5, 20.5), heading=180.0, path=((30.5, 20.5),))
    p = make_problem([WEST, EAST], [ped])
    r = solve(p, "csdvsn")
    assert r.extra["assignment"] == {"P": "E"}
    assert r.extra["faces_seen"] == ["P"]
    assert r.cameras[0] == WEST
    # Standing with the record's heading (no path), it faces W: W already sees its face, nothing moves.
    still = make_problem([WEST, EAST], [Pedestrian("P", (20.5, 20.5), heading=180.0)])
    r = solve(still, "csdvsn")
    assert r.cameras == still.cameras
    assert r.extra["assignment"] == {"P": "W"} and r.extra["faces_seen"] == ["P"]
