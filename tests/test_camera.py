"""Camera model against values derived by hand (docs/conventions.md)."""

import math

import numpy as np
import pytest

from ptz3d.camera import (
    PTZCamera,
    corner_rays,
    focal_px,
    footprint_polygon,
    fov,
    in_view,
    look_at,
    pan_tilt,
    pixel_density,
    pose_opengl,
    project_points,
    rotation,
    unproject_pixels,
)

HFOV = math.radians(60.0)
F1 = 640.0 / math.tan(math.radians(30.0))  # 1108.5125... px at zoom 1, width 1280


def test_focal_length_and_fov_follow_zoom():
    assert focal_px(HFOV, 1280, 1.0) == pytest.approx(F1, rel=1e-12)
    assert focal_px(HFOV, 1280, 4.0) == pytest.approx(4 * F1, rel=1e-12)
    h1, v1 = fov(HFOV, (1280, 960), 1.0)
    assert math.degrees(h1) == pytest.approx(60.0, rel=1e-12)
    assert v1 == pytest.approx(2 * math.atan(480.0 / F1), rel=1e-12)  # 46.83 deg
    h3, _ = fov(HFOV, (1280, 960), 3.0)
    assert h3 == pytest.approx(2 * math.atan(math.tan(HFOV / 2) / 3.0), rel=1e-12)


def test_pan_tilt_inverts_rotation_at_every_tilt_nadir_included():
    rng = np.random.default_rng(11)
    pans = np.concatenate([rng.uniform(-math.pi, math.pi, 50), [0.0, math.pi, -math.pi / 2]])
    tilts = np.concatenate([rng.uniform(-math.pi / 2, math.pi / 2, 50), [math.pi / 2, -math.pi / 2, 0.0]])
    for pan, tilt in zip(pans, tilts):
        p, t = pan_tilt(rotation(pan, tilt))
        assert t == pytest.approx(tilt, abs=1e-7)
        # Pans are equal modulo 2 pi.
        assert math.remainder(p - pan, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_rotation_is_proper_and_matches_named_directions():
    rng = np.random.default_rng(0)
    for pan, tilt in rng.uniform([0, -1.5], [2 * np.pi, 1.5], size=(20, 2)):
        r = rotation(pan, tilt)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    # Nadir at pan 0: forward -z, image right -y (south), image down -x, so the
    # pan direction (+x) is at the top of the image.
    r = rotation(0.0, math.pi / 2)
    np.testing.assert_allclose(r[:, 2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(r[:, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(r[:, 1], [-1, 0, 0], atol=1e-12)
    # Pan 90 deg at the horizon looks north, right is east, down is -z.
    r = rotation(math.pi / 2, 0.0)
    np.testing.assert_allclose(r, np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]]), atol=1e-12)


def test_opengl_pose_looks_down_minus_z_with_y_up():
    pos = np.array([3.0, 4.0, 10.0])
    pose = pose_opengl(pos, math.radians(30), math.radians(20))
    r = rotation(math.radians(30), math.radians(20))
    np.testing.assert_allclose(-pose[:3, 2], r[:, 2], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 1], -r[:, 1], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 3], pos)
    np.testing.assert_allclose(pose[3], [0, 0, 0, 1])
    assert np.linalg.det(pose[:3, :3]) == pytest.approx(1.0)


def test_projection_of_axis_and_known_offsets():
    cam = PTZCamera("c", (0.0, 0.0, 10.0))  # nadir
    proj = project_points(np.array([[0.0, 0.0, 0.0]]), cam)
    np.testing.assert_allclose(proj.uv, [[640.0, 480.0]])
    assert proj.depth[0] == pytest.approx(10.0)
    # 1 m south of the nadir point is image right: u = 640 + f/10.
    proj = project_points(np.array([[0.0, -1.0, 0.0]]), cam)
    np.testing.assert_allclose(proj.uv, [[640.0 + F1 / 10.0, 480.0]], rtol=1e-12)
    # 1 m east is image up: v = 480 - f/10.
    proj = project_points(np.array([[1.0, 0.0, 0.0]]), cam)
    np.testing.assert_allclose(proj.uv, [[640.0, 480.0 - F1 / 10.0]], rtol=1e-12)


def test_project_unproject_round_trip_batch():
    rng = np.random.default_rng(1)
    cam = PTZCamera("c", (5.0, -2.0, 8.0), pan=1.1, tilt=0.4, zoom=2.5)
    uv = rng.uniform([0, 0], [1280, 960], size=(4, 25, 2))
    depth = rng.uniform(1, 100, size=(4, 25))
    world = unproject_pixels(uv, depth, cam)
    assert world.shape == (4, 25, 3)
    proj = project_points(world, cam)
    np.testing.assert_allclose(proj.uv, uv, atol=1e-8)
    np.testing.assert_allclose(proj.depth, depth, rtol=1e-12)


def test_project_rejects_wrong_shape():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        project_points(np.zeros((4, 2)), PTZCamera("c", (0, 0, 1)))


def test_in_view_borders_are_inclusive():
    cam = PTZCamera("c", (0.0, 0.0, 10.0), pan=0.3, tilt=1.0)
    corners = cam.center + corner_rays(cam) * 0.01  # well inside range
    assert in_view(corners, cam).all()
    # Nudge each corner outwards in the image: out of view.
    out = unproject_pixels(np.array([[-0.5, -0.5], [1280.5, -0.5], [1280.5, 960.5], [-0.5, 960.5]]), np.full(4, 5.0), cam)
    assert not in_view(out, cam).any()
    behind = cam.center - cam.rotation[:, 2]
    assert not in_view(behind[None], cam)[0]


def test_pixel_density_and_range_limit():
    cam = PTZCamera("c", (0.0, 0.0, 10.0), zoom=2.0)
    assert pixel_density(np.array([[0.0, 0.0, 0.0]]), cam)[0] == pytest.approx(2 * F1 / 10.0)
    assert cam.range(25.0) == pytest.approx(2 * F1 / 25.0)
    assert cam.range(25.0, zoom=20.0) == pytest.approx(20 * F1 / 25.0)
    # A point on the axis just inside / outside R(L) (range-limited, in the image).
    axis = cam.rotation[:, 2]
    r = cam.range(25.0)
    assert in_view((cam.center + axis * r * (1 - 1e-6))[None], cam, 25.0)[0]
    assert not in_view((cam.center + axis * r * (1 + 1e-6))[None], cam, 25.0)[0]


def test_look_at_and_aim_point_round_trip():
    rng = np.random.default_rng(2)
    for _ in range(50):
        pos = np.append(rng.uniform(0, 100, 2), rng.uniform(2, 30))
        aim = np.append(rng.uniform(0, 100, 2), 0.0)
        cam = PTZCamera("c", pos).aimed_at(aim)
        np.testing.assert_allclose(cam.aim_point(), aim, atol=1e-9)
    pan, tilt = look_at(np.array([1.0, 2.0, 10.0]), np.array([1.0, 2.0, 0.0]))
    assert (pan, tilt) == (0.0, pytest.approx(math.pi / 2))
    pan, tilt = look_at(np.array([0.0, 0.0, 10.0]), np.array([-10.0, 0.0, 0.0]))
    assert math.degrees(pan) == pytest.approx(180.0)
    assert math.degrees(tilt) == pytest.approx(45.0)
    # Above the horizon the tilt is clamped to the range [0, 90] deg.
    up = PTZCamera("c", (0.0, 0.0, 10.0)).aimed_at(np.array([10.0, 0.0, 20.0]))
    assert up.tilt == 0.0
    assert up.aim_point() is None


def test_nadir_footprint_area_is_analytic():
    for h in (5.0, 10.0, 20.0):
        cam = PTZCamera("c", (0.0, 0.0, h))
        hfov, vfov = cam.fov
        expected = 2 * h * math.tan(hfov / 2) * 2 * h * math.tan(vfov / 2)
        assert footprint_polygon(cam).area == pytest.approx(expected, rel=1e-9)


def test_footprint_at_horizon_is_bounded_by_the_range_disk():
    cam = PTZCamera("c", (0.0, 0.0, 10.0), tilt=0.0)
    poly = footprint_polygon(cam, 25.0)
    radius = math.sqrt(cam.range(25.0) ** 2 - 100.0)
    assert 0 < poly.area < math.pi * radius**2 * hfov_share(cam)
    # The far edge of the footprint is the range arc.
    far = max(math.hypot(x, y) for x, y in poly.exterior.coords)
    assert far == pytest.approx(radius, rel=1e-6)


def hfov_share(cam):
    """Share of the full disk inside the horizontal FoV wedge (an upper bound of the footprint)."""
    return cam.fov[0] / (2 * math.pi) * 1.0001


def test_camera_rejects_out_of_range_values():
    with pytest.raises(ValueError, match="zoom"):
        PTZCamera("c", (0, 0, 1), zoom=25.0)
    with pytest.raises(ValueError, match="tilt"):
        PTZCamera("c", (0, 0, 1), tilt=math.radians(95))
    with pytest.raises(ValueError, match="hfov"):
        PTZCamera("c", (0, 0, 1), hfov=math.radians(180))
