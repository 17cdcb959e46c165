"""The coverage model (DESIGN.md section 3) against areas and ranges derived by hand."""

import math

import numpy as np
import pytest
import shapely

from ptz3d.camera import PTZCamera, footprint_polygon
from ptz3d.coverage import covered_samples
from ptz3d.scene import Building, Scene
from ptz3d.site import Site
from ptz3d.visibility import Visibility


def _setup(scene):
    site = Site.from_scene(scene)
    return site.grid, site.visibility


@pytest.mark.parametrize("height", [10.0, 20.0])
def test_nadir_camera_covers_the_analytic_rectangle(height):
    # (2h tan(hfov/2)) x (2h tan(vfov/2)): 11.55 m x 8.66 m at 10 m, 4x that at 20 m.
    cam = PTZCamera("c", (30.0, 30.0, height))
    grid, vis = _setup(Scene("nadir", (60.0, 60.0), 0.1, cameras=(cam,)))
    cov = covered_samples([cam], grid, vis)
    hfov, vfov = cam.fov
    expected = 2 * height * math.tan(hfov / 2) * 2 * height * math.tan(vfov / 2)
    area = len(cov.indices[0]) * 0.1**2
    assert area == pytest.approx(expected, rel=0.02)


def test_tilted_camera_covers_exactly_its_footprint_polygon():
    cam = PTZCamera("c", (10.0, 20.0, 10.0), pan=math.radians(35), tilt=math.radians(30))
    grid, vis = _setup(Scene("tilted", (80.0, 80.0), 0.25, cameras=(cam,)))
    covered = np.zeros(grid.n_samples, dtype=bool)
    covered[covered_samples([cam], grid, vis).indices[0]] = True
    poly = footprint_polygon(cam)
    inside = shapely.contains_xy(poly, grid.points[:, 0], grid.points[:, 1])
    assert covered.sum() > 5000
    mismatch = np.flatnonzero(covered != inside)
    # Only samples within 2 mm of the polygon border may disagree (the range
    # arc is a 512-gon, at most 1 mm inside the true circle at this range).
    ring = poly.exterior
    dist = np.array([ring.distance(shapely.Point(grid.points[i, :2])) for i in mismatch])
    assert len(mismatch) <= 0.001 * covered.sum()
    assert np.all(dist < 2e-3)


@pytest.mark.parametrize("zoom", [1.0, 2.0])
def test_range_limit_is_honoured(zoom):
    # Looking at the horizon, the footprint ends at the range arc R(L) = f_px(L) / rho_min.
    rho_min = 25.0
    cam = PTZCamera("c", (1.0, 100.0, 10.0), tilt=0.0, zoom=zoom)
    grid, vis = _setup(Scene("range", (120.0, 200.0), 0.5, cameras=(cam,)))
    idx = covered_samples([cam], grid, vis, rho_min).indices[0]
    r = cam.range(rho_min)
    assert r == pytest.approx(zoom * 640 / math.tan(math.radians(30)) / rho_min)
    d = np.linalg.norm(grid.points[idx] - cam.center, axis=1)
    assert d.max() <= r
    assert d.max() >= r - 0.5 * math.sqrt(2)
    # Samples in the frustum a little beyond the range exist and are not covered.
    wider = covered_samples([cam], grid, Visibility(grid, None, rho_min / 2), rho_min / 2).indices[0]
    beyond = np.setdiff1d(wider, idx)
    assert len(beyond) > 100
    assert np.all(np.linalg.norm(grid.points[beyond] - cam.center, axis=1) > r)


def test_culled_equals_unculled_on_random_networks():
    rng = np.random.default_rng(3)
    buildings = (Building((20.0, 20.0), (10.0, 15.0, 12.0)), Building((55.0, 60.0), (20.0, 8.0, 6.0)))
    cams = []
    for i in range(12):
        pos = (rng.uniform(0, 80), rng.uniform(0, 80), rng.uniform(3, 25))
        if any(b.contains(pos) for b in buildings):
            continue
        cams.append(PTZCamera(f"c{i}", pos, pan=rng.uniform(0, 2 * np.pi), tilt=rng.uniform(0.0, np.pi / 2), zoom=rng.uniform(1, 4)))
    grid, vis = _setup(Scene("random", (80.0, 80.0), 0.5, buildings=buildings, cameras=tuple(cams)))
    fast = covered_samples(cams, grid, vis)
    slow = covered_samples(cams, grid, vis, cull=False)
    for a, b in zip(fast.indices, slow.indices):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(fast.counts, slow.counts)
    assert fast.covered.sum() > 0


def test_counts_and_indices_agree():
    cams = [PTZCamera("a", (10.0, 10.0, 10.0)), PTZCamera("b", (14.0, 10.0, 10.0))]
    grid, vis = _setup(Scene("pair", (30.0, 20.0), 0.1, cameras=tuple(cams)))
    cov = covered_samples(cams, grid, vis)
    np.testing.assert_array_equal(np.bincount(np.concatenate(cov.indices), minlength=grid.n_samples), cov.counts)
    # Nadir footprints 8.66 m wide along x, centres 4 m apart: they overlap in a strip 4.66 m wide.
    assert cov.overlapped.sum() * 0.01 == pytest.approx((2 * 10 * math.tan(math.radians(30)) * 0.75 - 4) * 20 * math.tan(math.radians(30)), rel=0.03)


def test_no_cameras_cover_nothing():
    grid, vis = _setup(Scene("none", (10.0, 10.0), 1.0))
    cov = covered_samples([], grid, vis)
    assert cov.indices == ()
    assert cov.counts.shape == (100,) and not cov.counts.any()


def test_lower_density_than_the_visibility_is_refused():
    cam = PTZCamera("c", (5.0, 5.0, 5.0))
    grid, vis = _setup(Scene("s", (10.0, 10.0), 1.0, cameras=(cam,)))
    with pytest.raises(ValueError, match="rho_min"):
        covered_samples([cam], grid, vis, rho_min=10.0)


def test_culled_equals_unculled_on_terrain_and_above_the_horizon(tmp_path):
    # A ramp with a mound on it: ground heights from 0 to 6.5 m, so the window's slab of heights
    # matters; half the cameras look at or above the horizon (tilt <= 0), the others down.
    rng = np.random.default_rng(8)
    y, x = np.mgrid[0:60, 0:60]
    heights = 0.1 * x + 2.0 * np.exp(-((x - 30) ** 2 + (y - 30) ** 2) / 50.0)
    np.save(tmp_path / "ramp.npy", heights[::-1])  # file row 0 is the north edge
    cams = tuple(PTZCamera(f"c{i}", (rng.uniform(5, 55), rng.uniform(5, 55), rng.uniform(7.5, 9) if i % 2 else rng.uniform(12, 30)),
                           pan=rng.uniform(0, 2 * np.pi), tilt=rng.uniform(-0.15, 0.0) if i % 2 else rng.uniform(0.1, 1.5),
                           zoom=1.0 if i % 2 else rng.uniform(1, 3), tilt_range=(-0.5, np.pi / 2)) for i in range(12))
    scene = Scene("ramp", (60.0, 60.0), 1.0, heightmap=tmp_path / "ramp.npy", cameras=cams)
    grid, vis = _setup(scene)
    assert grid.height_range[1] - grid.height_range[0] > 5.0
    fast = covered_samples(cams, grid, vis)
    slow = covered_samples(cams, grid, vis, cull=False)
    for a, b in zip(fast.indices, slow.indices):
        np.testing.assert_array_equal(a, b)
    assert sum(len(a) > 0 for a in fast.indices[1::2]) >= 3  # the level cameras do cover something
