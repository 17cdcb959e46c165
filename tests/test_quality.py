"""Quality maps (2026 paper eq. 6-17, 24; ICME eq. 2) against their defining properties."""

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera, corner_rays, unproject_pixels
from ptz3d.grid import make_grid
from ptz3d.quality import (
    camera_quality,
    distance_to_zero_set,
    layout_quality,
    perspective_quality,
    potential_map,
    pq_potential,
    resolution_quality,
    scene_quality,
    spm_potential,
    target_quality,
    working_distance,
)
from ptz3d.scene import Building, Scene, Target


def test_layout_quality_is_zero_on_buildings_and_edge_and_peaks_far_from_both():
    b = Building((0.0, 0.0), (20.0, 40.0, 10.0))  # the west half is a building
    grid = make_grid(Scene("s", (60.0, 40.0), 1.0, buildings=(b,)))
    q = layout_quality(grid)
    assert q.shape == grid.shape
    assert np.all(q[grid.building] == 0) and np.all(q[grid.edge] == 0)
    assert q.max() == pytest.approx(1.0) and q.min() == 0.0
    # Farthest from the zero set: the centre of the free 40 m x 40 m square, (40, 20).
    r, c = np.unravel_index(np.argmax(q), q.shape)
    assert abs(grid.xs[c] - 40.0) <= 1.0 and abs(grid.ys[r] - 20.0) <= 1.0
    # Monotone away from the edge along the free square's mid row.
    row = q[20, 21:40]
    assert np.all(np.diff(row) >= -1e-12)


def test_distance_to_zero_set_is_metric():
    grid = make_grid(Scene("s", (20.0, 10.0), 0.5))
    d = distance_to_zero_set(grid)
    # 40 x 20 cells; cell (row 10, col 20) is 9 rows below the edge row 19: 4.5 m.
    assert d[10, 20] == pytest.approx(4.5)
    assert d[0, 5] == 0.0


def test_target_quality_peaks_at_the_target_and_follows_the_gaussian():
    t = Target((20.5, 15.5), 3.0)  # on a cell centre
    grid = make_grid(Scene("s", (40.0, 30.0), 1.0, targets=(t,)))
    q = target_quality(grid, [t])
    r, c = np.unravel_index(np.argmax(q), q.shape)
    assert (grid.xs[c], grid.ys[r]) == (20.5, 15.5)
    assert q[r, c] == pytest.approx(1.0)
    # One radius (sigma) away: exp(-1/2).
    assert q[r, c + 3] == pytest.approx(math.exp(-0.5), rel=1e-12)
    assert target_quality(grid, []).max() == 0.0


def test_scene_quality_weights_its_terms():
    t = Target((20.5, 15.5), 3.0)
    grid = make_grid(Scene("s", (40.0, 30.0), 1.0, targets=(t,)))
    qs = scene_quality(grid, [t], alpha_sb=2.0, alpha_st=0.5)
    np.testing.assert_allclose(qs, 2.0 * layout_quality(grid) + 0.5 * target_quality(grid, [t]))


def test_perspective_quality_is_one_on_axis_and_zero_at_the_border():
    cam = PTZCamera("c", (0.0, 0.0, 10.0), pan=0.7, tilt=0.9, zoom=2.0)
    axis = cam.center + 5.0 * cam.rotation[:, 2]
    assert perspective_quality(axis[None], cam)[0] == pytest.approx(1.0)
    # Image border midpoints and corners: 0; a point outside: 0.
    border = unproject_pixels(np.array([[0.0, 480.0], [1280.0, 480.0], [640.0, 0.0], [640.0, 960.0]]), np.full(4, 7.0), cam)
    np.testing.assert_allclose(perspective_quality(border, cam), 0.0, atol=1e-12)
    np.testing.assert_allclose(perspective_quality(cam.center + corner_rays(cam), cam), 0.0, atol=1e-12)
    outside = unproject_pixels(np.array([[-100.0, 480.0]]), np.array([7.0]), cam)
    assert perspective_quality(outside, cam)[0] == 0.0
    # Halfway to the right border in angle: the cosine formula by hand.
    gp0 = cam.fov[0] / 2
    p = cam.center + cam.rotation @ np.array([math.tan(gp0 / 2), 0.0, 1.0])
    expected = (math.cos(gp0 / 2) - math.cos(gp0)) / (1 - math.cos(gp0))
    assert perspective_quality(p[None], cam)[0] == pytest.approx(expected, rel=1e-12)


def test_resolution_quality_peaks_at_the_working_distance():
    cam = PTZCamera("c", (0.0, 0.0, 0.0), tilt=0.0, zoom=3.0)
    d0 = working_distance(cam, 62.5)
    assert d0 == pytest.approx(3 * 640 / math.tan(math.radians(30)) / 62.5)
    axis = cam.rotation[:, 2]
    pts = np.array([axis * d0, axis * (d0 + d0 / 3), axis * (d0 - d0 / 3)])
    np.testing.assert_allclose(resolution_quality(pts, cam), [1.0, math.exp(-0.5), math.exp(-0.5)], rtol=1e-12)
    q = camera_quality(pts, cam)
    np.testing.assert_allclose(q.total, q.perspective * q.resolution)


def test_potential_maps_are_two_configurations_of_one_function():
    b = Building((10.0, 10.0), (5.0, 5.0, 8.0))
    grid = make_grid(Scene("s", (30.0, 30.0), 1.0, buildings=(b,)))
    c = np.array([3.0, 4.0, 10.0])
    domain = np.zeros(grid.shape, dtype=bool)
    domain[:, :20] = True
    x, y = np.meshgrid(grid.xs, grid.ys)
    dist = np.sqrt((x - 3) ** 2 + (y - 4) ** 2 + 100)
    qs = scene_quality(grid)
    m = pq_potential(grid, qs, c, domain)
    np.testing.assert_allclose(m[domain], (qs / dist)[domain])
    assert np.all(m[~domain] == 0)
    # ICME eq. 2 before its low-pass: minus the distance to the zero set over the camera distance.
    raw = potential_map(grid, distance_to_zero_set(grid), c, domain, sign=-1.0)
    np.testing.assert_allclose(raw[domain], -(distance_to_zero_set(grid) / dist)[domain])
    smooth = spm_potential(grid, c, domain, smooth_sigma=2.0)
    assert smooth.max() <= 0 and smooth.min() < 0
    # The low-pass keeps the total (mass leaks out only across the ROI border).
    assert smooth.sum() == pytest.approx(raw.sum(), rel=0.05)


def test_mean_camera_quality_equals_the_per_camera_means():
    from ptz3d.camera import to_camera_frame
    from ptz3d.quality import camera_quality_in_frame, mean_camera_quality

    rng = np.random.default_rng(7)
    cams = [PTZCamera(f"c{i}", (*rng.uniform(0, 50, 2), 10.0), pan=rng.uniform(0, 6), tilt=rng.uniform(0.3, 1.5),
                      zoom=rng.uniform(1, 3)) for i in range(4)]
    frames = [to_camera_frame(np.column_stack([rng.uniform(0, 50, (30, 2)), np.zeros(30)]), c.center, c.rotation) for c in cams]
    frames[2] = frames[2][:0]
    got = mean_camera_quality(frames, cams)
    expected = [camera_quality_in_frame(f, c).total.mean() if len(f) else 0.0 for f, c in zip(frames, cams)]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # The frame form equals the world form.
    pts = np.column_stack([rng.uniform(0, 50, (30, 2)), np.zeros(30)])
    np.testing.assert_allclose(camera_quality(pts, cams[0]).total,
                               camera_quality_in_frame(to_camera_frame(pts, cams[0].center, cams[0].rotation), cams[0]).total)


def test_camera_potentials_equal_the_whole_grid_maps_to_the_last_bit():
    # The engine's windowed potentials against potential_map on the whole grid: the pointwise
    # 2026 map at any sample, and the low-passed ICME map within each camera's radius.
    from ptz3d.quality import CameraPotentials, distance_to_zero_set
    from ptz3d.site import Site

    rng = np.random.default_rng(4)
    b = Building((40.0, 30.0), (15.0, 10.0, 12.0))
    cams = tuple(PTZCamera(f"c{i}", (rng.uniform(0, 100), rng.uniform(0, 20), 10.0)) for i in range(4))
    site = Site.from_scene(Scene("s", (100.0, 80.0), 1.0, buildings=(b,), targets=(Target((70.0, 60.0), 3.0),),
                                 cameras=cams))
    grid = site.grid
    qs = scene_quality(grid, site.scene.targets)
    pq = CameraPotentials(grid, qs, cams)
    radius = np.full(len(cams), 30.0)
    spm = CameraPotentials(grid, distance_to_zero_set(grid), cams, sign=-1.0, smooth_sigma=2.0,
                           visibility=site.visibility, radius=radius)
    for i, cam in enumerate(cams):
        domain = site.visibility.domain(cam).raster(grid)
        # The engine asks pq at covered samples only: those are in the domain.
        seen = np.flatnonzero(domain[grid.ground])
        whole = np.abs(potential_map(grid, qs, cam.center, domain)[grid.ground])
        np.testing.assert_array_equal(pq.at(np.full(len(seen), i), seen), whole[seen])
        near = grid.samples_in_disk(tuple(cam.position[:2]), 30.0)
        whole = np.abs(potential_map(grid, distance_to_zero_set(grid), cam.center, domain, sign=-1.0,
                                     smooth_sigma=2.0)[grid.ground])
        np.testing.assert_array_equal(spm.at(np.full(len(near), i), near), whole[near])
