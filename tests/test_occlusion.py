"""Pedestrians as occluders (ptz3d.occlusion): truths derived by hand.

The set-up of most tests: flat ground, a camera at height H = 10 m above the
point F = (2, 2), and one pedestrian (width w = 0.4 m, height h = 1.8 m,
heading 0) standing d = 10 m east of F. In coordinates (u, v) = (x, y) - F the
box's footprint is ``d - w/2 <= u <= d + w/2, |v| <= w/2`` and its top is at h.

A ground point is hidden when the segment from the camera to it meets the box,
so the shadow is the central projection of the box from the camera onto the
ground: the convex hull of the footprint and of the top face projected to the
ground, which is the footprint scaled about F by k = H / (H - h). With
x1 = d - w/2 (the near face) it is the hexagon

    x1 < u < k (d + w/2),  |v| < min(u (w/2) / x1, k w/2):

its sides are the rays from F through the near corners (the width grows
linearly from w at the near face to k w at k x1), then the far half of the
projected top face (width k w) to its far edge. Its area is the trapezoid
(k x1 - x1)(w + k w)/2 plus the rectangle (k w)(k w):

    A = w (k^2 - 1) x1 / 2 + k^2 w^2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera
from ptz3d.cli import main
from ptz3d.control.base import Problem
from ptz3d.coverage import covered_samples
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import write_scene
from ptz3d.occlusion import (OccludedVisibility, body_boxes, pedestrians_hidden, segments_hit_boxes,
                             shadowed_cells)
from ptz3d.scene import Pedestrian, Scene
from ptz3d.site import Site

H, D, W, HP = 10.0, 10.0, 0.4, 1.8
FOOT = (2.0, 2.0)


def one_pedestrian_site(interval: float = 0.05, occlude: bool = True) -> Site:
    cam = PTZCamera("C1", (FOOT[0], FOOT[1], H))
    ped = Pedestrian("P1", (FOOT[0] + D, FOOT[1]), heading=0.0, width=W, height=HP)
    return Site.from_scene(Scene("one", (16.0, 4.0), interval, pedestrians=(ped,), cameras=(cam,),
                                 pedestrians_occlude=occlude))


def hand_shadow(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inside the hand-derived hexagon, and a signed margin (metres, > 0 inside) to its nearest side."""
    k, x1 = H / (H - HP), D - W / 2
    half = np.minimum(u * (W / 2) / x1, k * W / 2)
    margin = np.minimum.reduce([u - x1, k * (D + W / 2) - u, half - np.abs(v)])
    return margin > 0, margin


# --------------------------------------------------------------------------
# segments against oriented boxes
# --------------------------------------------------------------------------

def test_segment_through_a_turned_box():
    # A cube of half side 1 turned 45 degrees: its corners reach sqrt(2) along the axes.
    centre, half = np.zeros(3), np.ones(3)
    start = np.array([[-5.0, y, 0.0] for y in (0.0, 1.3, 1.45, -1.3, -1.45)])
    end = start * np.array([-1.0, 1.0, 1.0])
    assert segments_hit_boxes(start, end, centre, math.pi / 4, half).tolist() == [True, True, False, True, False]
    # Unturned, 1.3 is outside.
    assert segments_hit_boxes(start, end, centre, 0.0, half).tolist() == [True, False, False, False, False]


def test_segment_touching_a_face_or_ending_inside():
    centre, half = np.zeros(3), np.ones(3)
    on_face = segments_hit_boxes([-5.0, 1.0, 0.0], [5.0, 1.0, 0.0], centre, 0.0, half)    # slides along y = 1
    short = segments_hit_boxes([-5.0, 0.0, 0.0], [-1.5, 0.0, 0.0], centre, 0.0, half)     # stops before the box
    inside = segments_hit_boxes([-5.0, 0.0, 0.0], [0.0, 0.0, 0.0], centre, 0.0, half)     # ends in it
    vertical = segments_hit_boxes([0.5, 0.5, 5.0], [0.5, 0.5, -0.5], centre, 0.3, half)   # straight down into it
    assert (bool(on_face), bool(short), bool(inside), bool(vertical)) == (False, False, True, True)


def test_segments_broadcast_against_boxes():
    rng = np.random.default_rng(3)
    start, end = rng.uniform(-3, 3, (7, 1, 3)), rng.uniform(-3, 3, (7, 1, 3))
    centre, heading, half = rng.uniform(-1, 1, (5, 3)), rng.uniform(0, 6, 5), rng.uniform(0.2, 1, (5, 3))
    all_pairs = segments_hit_boxes(start, end, centre, heading, half)
    assert all_pairs.shape == (7, 5)
    for i in range(7):
        for k in range(5):
            assert all_pairs[i, k] == segments_hit_boxes(start[i, 0], end[i, 0], centre[k], heading[k], half[k])


# --------------------------------------------------------------------------
# the ground shadow of one pedestrian
# --------------------------------------------------------------------------

def test_shadow_of_one_pedestrian_is_the_hand_hexagon():
    site = one_pedestrian_site()
    problem = Problem(site)
    vis = problem.visibility
    assert isinstance(vis, OccludedVisibility)
    grid, cam = site.grid, problem.cameras[0]
    hidden = np.zeros(grid.shape, dtype=bool).ravel()
    hidden[vis.shadows(cam)] = True
    hidden = hidden.reshape(grid.shape)
    u, v = grid.cells[..., 0] - FOOT[0], grid.cells[..., 1] - FOOT[1]
    inside, margin = hand_shadow(u, v)
    own = grid.cell_of(np.array([[FOOT[0] + D, FOOT[1]]]))
    inside[own] = False  # the pedestrian's own cell stands for it: never in its own shadow
    clear = np.abs(margin) > 1e-6  # cells on a side, in exact arithmetic, are left out
    assert (hidden == inside)[clear].all()
    assert inside.any() and not hidden[own].any()


def test_shadow_edges_along_the_axis():
    # Cell centres at interval 0.05 sit 0.025 off the axis (v = 0.025); the hand edges there:
    # near u = d - w/2 = 9.8, far u = k (d + w/2) = 12.4390.
    site = one_pedestrian_site()
    problem = Problem(site)
    cam, grid = problem.cameras[0], site.grid
    k = H / (H - HP)
    near, far = D - W / 2, k * (D + W / 2)
    xs = FOOT[0] + np.array([near - 0.025, near + 0.025, far - 0.014, far + 0.036])
    r, c = grid.cell_of(np.column_stack([xs, np.full(4, FOOT[1] + 0.025)]))
    assert np.allclose(grid.cells[r, c, 0], xs)
    assert problem.visibility.visible_cells(cam, r, c).tolist() == [True, False, False, True]
    assert site.visibility.visible_cells(cam, r, c).all()  # the site's own line of sight is unchanged


def test_shadow_area_matches_the_hand_polygon():
    k, x1 = H / (H - HP), D - W / 2
    area = W * (k * k - 1) * x1 / 2 + k * k * W * W  # 1.1929 m^2
    site = one_pedestrian_site(interval=0.02)
    cam = site.scene.cameras[0]
    vis = Problem(site).visibility
    counted = (len(vis.shadows(cam)) + 1) * site.grid.interval ** 2  # + the exempt own cell, under the box
    # Counting cells at 0.02 m over a 5 m perimeter: within 1 % of the exact area.
    assert counted == pytest.approx(area, rel=0.01)


def test_coverage_loses_exactly_the_shadow():
    site = one_pedestrian_site(interval=0.1)
    cam = site.scene.cameras[0].with_ptz(pan=0.0, tilt=math.radians(40.0))
    on = Problem(site, cameras=(cam,))
    plain = covered_samples([cam], site.grid, site.visibility).indices[0]
    occluded = on.coverage([cam]).indices[0]
    shadow = site.grid.index.ravel()[on.visibility.shadows(cam)]
    assert len(shadow) and np.isin(shadow, plain).all()  # the camera looks at the pedestrian
    assert np.array_equal(occluded, np.setdiff1d(plain, shadow))


# --------------------------------------------------------------------------
# pedestrians hiding each other
# --------------------------------------------------------------------------

def test_a_pedestrian_hides_one_close_behind_it_not_one_beside_or_far_behind():
    # Camera (2, 2, 10); A at x = 12 (box x in [11.8, 12.2], top 1.8). The ray to a centre
    # (x_B, y_B, 0.9) is at height 10 - 9.1 (x - 2) / (x_B - 2):
    # * B at (12.8, 2): 1.743 m at the near face x = 11.8, inside the box: hidden;
    # * C at (12.8, 3): y = 2 + (x - 2) / 10.8 is 2.907-2.944 over the box's x, outside |y - 2| <= 0.2: seen;
    # * E at (14, 2): 2.57 m at the far face x = 12.2 (2.65 m at the near face), over the top: seen.
    camera = np.array([[2.0, 2.0, 10.0]])
    a, b, c, e = (Pedestrian("A", (12.0, 2.0)), Pedestrian("B", (12.8, 2.0)), Pedestrian("C", (12.8, 3.0)),
                  Pedestrian("E", (14.0, 2.0)))
    assert pedestrians_hidden(camera, body_boxes((a, b, c), 0.0)).tolist() == [[False, True, False]]
    assert pedestrians_hidden(camera, body_boxes((a, e), 0.0)).tolist() == [[False, False]]
    # (B, standing between A and E, hides E: 1.66 m at its far face x = 13.)
    assert pedestrians_hidden(camera, body_boxes((a, b, e), 0.0)).tolist() == [[False, True, True]]
    # From the far side, B hides A (A's centre ray from x = 22.8 passes B's box low).
    assert pedestrians_hidden(np.array([[22.8, 2.0, 10.0]]), body_boxes((a, b), 0.0)).tolist() == [[True, False]]


def test_reachable_needs_no_other_pedestrian_in_the_way():
    cam = PTZCamera("C1", (2.0, 2.0, 10.0))
    peds = (Pedestrian("A", (12.0, 2.0)), Pedestrian("B", (12.8, 2.0)), Pedestrian("C", (12.8, 3.0)))
    for occlude, want in ((True, [True, False, True]), (False, [True, True, True])):
        site = Site.from_scene(Scene("two", (20.0, 6.0), 0.5, pedestrians=peds, cameras=(cam,), pedestrians_occlude=occlude))
        assert Problem(site).pedestrian_reachable([cam]).tolist() == [want]


# --------------------------------------------------------------------------
# the option, and the wrapper without pedestrians
# --------------------------------------------------------------------------

def crowd(occlude: bool) -> Site:
    rng = np.random.default_rng(7)
    cams = tuple(PTZCamera(f"C{i}", (*rng.uniform(2, 28, 2), 6.0), pan=rng.uniform(0, 6.28), tilt=math.radians(35.0))
                 for i in range(4))
    peds = tuple(Pedestrian(f"P{k}", tuple(rng.uniform(1, 29, 2)), heading=float(rng.uniform(0, 360))) for k in range(40))
    return Site.from_scene(Scene("crowd", (30.0, 30.0), 0.5, pedestrians=peds, cameras=cams, pedestrians_occlude=occlude))


def test_option_off_is_the_model_without_pedestrians():
    site = crowd(occlude=False)
    off = Problem(site)
    assert off.visibility is site.visibility
    nobody = Problem(site, pedestrians=())
    a, b = off.coverage(off.cameras), nobody.coverage(off.cameras)
    assert all(np.array_equal(x, y) for x, y in zip(a.indices, b.indices))
    on = Problem(crowd(occlude=True))
    lost = off.coverage(off.cameras).counts.sum() - on.coverage(on.cameras).counts.sum()
    assert lost > 0  # with the option on, the crowd's shadows are taken out


def test_wrapper_without_pedestrians_answers_like_the_site():
    site = crowd(occlude=True)
    wrapped = OccludedVisibility(site.visibility, (), np.zeros(0))
    cams = site.scene.cameras
    a = covered_samples(cams, site.grid, site.visibility)
    b = covered_samples(cams, site.grid, wrapped)
    assert all(np.array_equal(x, y) for x, y in zip(a.indices, b.indices))
    for cam in cams:
        da, db = site.visibility.domain(cam, radius=12.0), wrapped.domain(cam, radius=12.0)
        assert (da.rows, da.cols) == (db.rows, db.cols) and np.array_equal(da.visible, db.visible)
        r, c = np.arange(-2, 62, 3), np.arange(64)[::3]
        assert np.array_equal(site.visibility.visible_cells(cam, r, c), wrapped.visible_cells(cam, r, c))
    assert wrapped.rho_min == site.visibility.rho_min and wrapped.rays_cast == site.visibility.rays_cast
    assert wrapped.full_range(cams[0]) == site.visibility.full_range(cams[0])
    assert Problem(site, pedestrians=()).visibility is site.visibility


def test_shadows_are_cached_per_position_and_ignore_pan_tilt_zoom():
    site = crowd(occlude=True)
    vis = Problem(site).visibility
    cam = site.scene.cameras[0]
    first = vis.shadows(cam)
    assert vis.shadows(cam.with_ptz(pan=1.0, tilt=0.5, zoom=3.0)) is first
    # Only the cells of shadows: each a ground cell, and each hidden on the cell's segment.
    assert len(first) and site.grid.ground.ravel()[first].all()
    fresh = shadowed_cells(site.grid, cam.center, vis.bodies, vis.own, vis.full_range(cam))
    assert np.array_equal(fresh, first)


def test_shadow_window_is_capped_for_a_camera_below_the_top():
    # A camera 1.5 m up sees the pedestrian's top above it: the shadow runs to the range's end.
    cam = PTZCamera("C1", (2.0, 2.0, 1.5), zoom_range=(1.0, 1.0))
    ped = Pedestrian("P1", (5.0, 2.0))
    site = Site.from_scene(Scene("low", (60.0, 4.0), 0.5, pedestrians=(ped,), cameras=(cam,)))
    vis = Problem(site).visibility
    reach = vis.full_range(cam)  # 44.3 m
    hidden = site.grid.cells.reshape(-1, 3)[vis.shadows(cam)]
    # Behind the box, on the axis, every cell within the range (horizontally: the camera is 1.5 m up) is hidden.
    axis = hidden[np.isclose(hidden[:, 1], 2.25)]
    far = math.sqrt(reach ** 2 - 1.5 ** 2) + 2.0
    assert axis[:, 0].max() == pytest.approx(site.grid.xs[site.grid.xs <= far].max())
    # Every ray to the ground stays below the top (1.5 m < 1.8 m): the shadow is the wedge from the
    # camera's foot through the footprint. The row of centres 0.25 m off the axis enters it where the
    # near corners' rays (|v| = 0.2 u / 2.8) reach 0.25 m: u > 3.5, so the first centre is x = 5.75.
    assert axis[:, 0].min() == pytest.approx(5.75)


# --------------------------------------------------------------------------
# the scene option
# --------------------------------------------------------------------------

def test_option_round_trips_and_defaults_on(tmp_path):
    from ptz3d.experiments.pedestrian_scenes import crowd_scene, static_scene

    static = static_scene()
    assert not static.pedestrians_occlude and crowd_scene(50).pedestrians_occlude
    back = read_scene(write_scene(static, tmp_path / "static.toml"))
    assert back.pedestrians_occlude is False
    assert "pedestrians_occlude = false" in (tmp_path / "static.toml").read_text()
    on = read_scene(write_scene(crowd_scene(50), tmp_path / "crowd.json"))
    assert on.pedestrians_occlude is True and "pedestrians_occlude" not in (tmp_path / "crowd.json").read_text()


def test_a_bad_option_value_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('version = 1\n[scene]\nsize = [10.0, 10.0]\ninterval = 1.0\npedestrians_occlude = "yes"\n'
                    '[[pedestrians]]\nposition = [5.0, 5.0]\n')
    assert main(["evaluate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert "bad.toml" in err[0] and "scene.pedestrians_occlude" in err[0] and "; write true or false" in err[0], err[0]


def test_pedestrian_visibility_is_the_one_rule_of_the_problem():
    from ptz3d.occlusion import pedestrian_visibility

    site = crowd(occlude=True)
    peds = site.scene.pedestrians
    assert pedestrian_visibility(site.visibility, peds, occlude=False) is site.visibility
    assert pedestrian_visibility(site.visibility, (), occlude=True) is site.visibility
    mine, problem = pedestrian_visibility(site.visibility, peds), Problem(site)
    cam = site.scene.cameras[1]
    assert np.array_equal(mine.shadows(cam), problem.visibility.shadows(cam))


def test_shadow_windows_hold_every_shadow_cell():
    # Seeded bodies round cameras above and below their tops: testing every cell of the grid
    # finds no shadow cell outside the windows.
    from ptz3d.grid import make_grid
    from ptz3d.occlusion import shadow_windows

    rng = np.random.default_rng(11)
    grid = make_grid(Scene("g", (20.0, 20.0), 0.25))
    peds = tuple(Pedestrian(f"P{k}", tuple(rng.uniform(2, 18, 2)), heading=float(rng.uniform(0, 360)),
                            height=float(rng.uniform(1.0, 2.0))) for k in range(12))
    bodies = body_boxes(peds, 0.0)
    every = grid.cells.reshape(-1, 3)
    for z in (0.8, 1.5, 6.0):
        centre = np.array([10.0, 10.0, z])
        win = shadow_windows(grid, centre, bodies, 9.0)
        if z > 2.0:  # above every top: short shadows, small windows
            assert ((win[:, 1] - win[:, 0]) * (win[:, 3] - win[:, 2])).max() < 0.05 * grid.index.size
        for k in range(len(peds)):
            hit = segments_hit_boxes(centre, every, bodies.centre[k], bodies.heading[k], bodies.half[k]).reshape(grid.shape)
            r, c = np.nonzero(hit)
            d = np.hypot(grid.cells[r, c, 0] - 10.0, grid.cells[r, c, 1] - 10.0)
            r, c = r[d <= 9.0], c[d <= 9.0]
            assert ((r >= win[k, 0]) & (r < win[k, 1]) & (c >= win[k, 2]) & (c < win[k, 3])).all(), (z, k)
