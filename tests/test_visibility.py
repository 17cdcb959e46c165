"""Line of sight (Open3D raycasting) against a shadow derived by hand."""

import numpy as np
import pytest

from ptz3d.camera import PTZCamera
from ptz3d.coverage import covered_samples
from ptz3d.grid import make_grid
from ptz3d.mesh import scene_mesh
from ptz3d.scene import Building, Scene
from ptz3d.visibility import Visibility

CAM = (20.0, 50.0, 10.0)
WALL = Building(corner=(30.0, 20.0), size=(0.2, 60.0, 5.0))  # x in [30, 30.2], y in [20, 80], 5 m tall


def analytic_shadow(x, y):
    """Ground points (x, y, 0) hidden from CAM by WALL: the segment meets the box.

    Slab test: along the segment C + s (P - C), s in [0, 1], each axis of the
    box admits an interval of s; the segment meets the box exactly when the
    three intervals and [0, 1] share a point.
    """
    c = np.array(CAM)
    lo = np.array([WALL.corner[0], WALL.corner[1], 0.0])
    hi = lo + np.array(WALL.size)
    p = np.stack([x, y, np.zeros_like(x)], axis=-1)
    d = p - c
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - c) / d
        t1 = (hi - c) / d
    near = np.minimum(t0, t1)
    far = np.maximum(t0, t1)
    # An axis the segment does not move along admits all s or none.
    flat = d == 0
    inside = (c >= lo) & (c <= hi)
    near = np.where(flat, np.where(inside, -np.inf, np.inf), near)
    far = np.where(flat, np.where(inside, np.inf, -np.inf), far)
    s_in = np.maximum(near.max(axis=-1), 0.0)
    s_out = np.minimum(far.min(axis=-1), 1.0)
    return s_in <= s_out


def test_wall_casts_the_analytic_shadow():
    scene = Scene("wall", (60.0, 100.0), 0.25, buildings=(WALL,))
    grid = make_grid(scene)
    vis = Visibility(grid, scene_mesh(scene))
    cam = PTZCamera("c", CAM)
    visible = np.zeros(grid.n_samples, dtype=bool)
    visible[vis(cam).indices(grid)] = True
    x, y = grid.points[:, 0], grid.points[:, 1]
    shadow = analytic_shadow(x, y)
    # Away from its edges: the classification is the same one cell around.
    h = grid.interval
    stable = np.ones_like(shadow)
    for dx, dy in ((h, 0), (-h, 0), (0, h), (0, -h)):
        stable &= analytic_shadow(x + dx, y + dy) == shadow
    # Every sample lies within R(L_max) = 887 m here, so only the wall hides any.
    assert shadow[stable].sum() > 2000
    np.testing.assert_array_equal(visible[stable], ~shadow[stable])
    # The shadow's far edge: x = 20 + 2 * 10.2 = 40.4 m on the line y = 50.
    row = np.abs(y - 50.125) < 1e-9
    hidden_x = x[row & ~visible]
    assert hidden_x.min() == pytest.approx(30.375) and hidden_x.max() == pytest.approx(40.375)


def test_visibility_is_cached_per_position_not_per_ptz():
    scene = Scene("wall", (60.0, 100.0), 1.0, buildings=(WALL,))
    grid = make_grid(scene)
    vis = Visibility(grid, scene_mesh(scene))
    a = PTZCamera("a", CAM)
    b = a.with_ptz(pan=1.0, tilt=0.3, zoom=5.0)
    assert vis(a) is vis(b)
    assert vis(PTZCamera("c", (21.0, 50.0, 10.0))) is not vis(a)


def test_visibility_is_range_culled_at_the_largest_zoom():
    cam = PTZCamera("c", (5.0, 5.0, 10.0), zoom_range=(1.0, 2.0))
    scene = Scene("big", (200.0, 200.0), 1.0, cameras=(cam,))
    grid = make_grid(scene)
    vis = Visibility(grid, None)
    idx = vis(cam).indices(grid)
    r = cam.range(25.0, zoom=2.0)  # 88.7 m
    d = np.linalg.norm(grid.points - cam.center, axis=1)
    np.testing.assert_array_equal(np.sort(idx), np.flatnonzero(d <= r))


def test_coverage_respects_the_shadow():
    # A camera looking over the wall covers nothing in its shadow.
    scene = Scene("wall", (60.0, 100.0), 0.5, buildings=(WALL,))
    grid = make_grid(scene)
    vis = Visibility(grid, scene_mesh(scene))
    cam = PTZCamera("c", CAM).aimed_at(np.array([36.0, 50.0, 0.0]))
    idx = covered_samples([cam], grid, vis).indices[0]
    p = grid.points[idx]
    assert len(idx) > 500
    assert not analytic_shadow(p[:, 0], p[:, 1]).any()
