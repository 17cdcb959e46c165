"""Line of sight (Open3D raycasting) against a shadow derived by hand."""

import numpy as np
import pytest

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.coverage import covered_samples
from ptz3d.scene import Building, Scene
from ptz3d.site import Site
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


def _site(scene, **kw):
    site = Site.from_scene(scene)
    if kw:
        return Visibility(site.grid, site.raycaster, **kw), site
    return site.visibility, site


def test_wall_casts_the_analytic_shadow():
    scene = Scene("wall", (60.0, 100.0), 0.25, buildings=(WALL,))
    vis, site = _site(scene)
    grid = site.grid
    cam = PTZCamera("c", CAM)
    visible = np.zeros(grid.n_samples, dtype=bool)
    visible[vis.domain(cam).indices(grid)] = True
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


def test_line_of_sight_is_cast_only_under_the_footprint():
    # A nadir camera 10 m up covers 11.55 m x 8.66 m: at 0.25 m that is about 1,600
    # cells, not the 96,000 cells of the ROI within its 887 m range.
    scene = Scene("wall", (60.0, 100.0), 0.25, buildings=(WALL,))
    vis, site = _site(scene)
    cam = PTZCamera("c", CAM)
    cov = covered_samples([cam], site.grid, vis)
    # Half widths 10 tan(30 deg) = 5.774 m and 10 * 0.75 tan(30 deg) = 4.330 m around (20, 50):
    # cell centres 14.375 .. 25.625 (46 columns) and 45.875 .. 54.125 (34 rows).
    assert len(cov.indices[0]) == 46 * 34
    assert vis.rays_cast == 46 * 34


def test_line_of_sight_is_cached_per_position_not_per_ptz():
    scene = Scene("wall", (60.0, 100.0), 1.0, buildings=(WALL,))
    vis, site = _site(scene)
    a = PTZCamera("a", CAM, tilt=0.6)
    first = covered_samples([a], site.grid, vis).indices[0]
    cast = vis.rays_cast
    assert cast >= len(first) > 100
    # Another pan, tilt and zoom of the same position over cells already cast: no new ray.
    narrower = a.with_ptz(zoom=2.0)
    inside = covered_samples([narrower], site.grid, vis).indices[0]
    assert set(inside) <= set(first) and vis.rays_cast == cast
    # Turned away: only the cells not tested before are cast.
    turned = a.with_ptz(pan=np.pi)
    again = covered_samples([turned], site.grid, vis).indices[0]
    assert vis.rays_cast - cast == len(np.setdiff1d(again, first)) > 0
    # Another position starts from nothing.
    other = PTZCamera("o", (21.0, 50.0, 10.0), tilt=0.6)
    before = vis.rays_cast
    n = len(covered_samples([other], site.grid, vis).indices[0])
    assert vis.rays_cast - before >= n


def test_cached_answers_equal_fresh_ones_under_a_tiny_cache_budget():
    # With room for barely one position, windows are dropped and cast again; answers do not change.
    rng = np.random.default_rng(5)
    scene = Scene("wall", (60.0, 100.0), 0.5, buildings=(WALL,))
    big, site = _site(scene)
    small, _ = _site(scene, cache_bytes=2_000)
    cams = [PTZCamera(f"c{i}", (rng.uniform(0, 25), rng.uniform(0, 100), rng.uniform(3, 15)),
                      pan=rng.uniform(0, 2 * np.pi), tilt=rng.uniform(0.2, 1.2)) for i in range(8)]
    for _ in range(2):
        a = covered_samples(cams, site.grid, big)
        b = covered_samples(cams, site.grid, small)
        for x, y in zip(a.indices, b.indices):
            np.testing.assert_array_equal(x, y)
    assert small.cached_bytes <= max(2_000, max(w.state.nbytes for w in small._windows.values()))
    assert small.rays_cast > big.rays_cast


def test_visibility_is_range_culled_at_the_largest_zoom():
    cam = PTZCamera("c", (5.0, 5.0, 10.0), zoom_range=(1.0, 2.0))
    scene = Scene("big", (200.0, 200.0), 1.0, cameras=(cam,))
    vis, site = _site(scene)
    grid = site.grid
    idx = vis.domain(cam).indices(grid)
    r = cam.range(25.0, zoom=2.0)  # 88.7 m
    d = np.linalg.norm(grid.points - cam.center, axis=1)
    np.testing.assert_array_equal(np.sort(idx), np.flatnonzero(d <= r))
    # Single cells agree with the domain, off-grid and out-of-range ones included.
    rows = np.array([5, 5, 150, -1, 5])
    cols = np.array([5, 90, 150, 3, 300])
    expect = [True, np.hypot(85.5, 0.5) ** 2 + 100 <= r * r, False, False, False]
    np.testing.assert_array_equal(vis.visible_cells(cam, rows, cols), expect)


def test_rays_are_cast_in_bounded_chunks(monkeypatch):
    from ptz3d import raycast

    sizes = []
    real = raycast.first_hits

    def spy(raycaster, origins, directions, chunk=defaults.RAY_CHUNK):
        sizes.append(len(directions))
        return real(raycaster, origins, directions, chunk)

    monkeypatch.setattr(defaults, "RAY_CHUNK", 1000)
    scene = Scene("wall", (60.0, 100.0), 0.25, buildings=(WALL,))
    vis, site = _site(scene)
    monkeypatch.setattr("ptz3d.raycast.first_hits", spy)
    cam = PTZCamera("c", CAM, tilt=0.5)
    covered_samples([cam], site.grid, vis)
    assert vis.rays_cast > 5000 and max(sizes) <= 1000


def test_coverage_respects_the_shadow():
    # A camera looking over the wall covers nothing in its shadow.
    scene = Scene("wall", (60.0, 100.0), 0.5, buildings=(WALL,))
    vis, site = _site(scene)
    cam = PTZCamera("c", CAM).aimed_at(np.array([36.0, 50.0, 0.0]))
    idx = covered_samples([cam], site.grid, vis).indices[0]
    p = site.grid.points[idx]
    assert len(idx) > 500
    assert not analytic_shadow(p[:, 0], p[:, 1]).any()
