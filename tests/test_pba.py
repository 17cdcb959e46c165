"""The PBA baseline: facade voxels derived by hand, their line of sight, the knee, and the search."""

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera, in_view
from ptz3d.control import Problem, options_for, solve
from ptz3d.control.pba import (
    FACADE_OFFSET, PBAOptions, VoxelModel, covered_facade, decode, encode, facade_points, knee_index, search_bounds,
)
from ptz3d.scene import Building, Scene

from conftest import small_problem

# One building 10 m x 6 m x 8 m in the middle of a 40 m ROI, one touching the
# ROI's west border (its west wall lies outside the ROI).
MIDDLE = Building(corner=(20.0, 10.0), size=(10.0, 6.0, 8.0))
BORDER = Building(corner=(0.0, 30.0), size=(8.0, 6.0, 4.0))
ROI = (40.0, 40.0)


def _facade_scene(*cameras: PTZCamera) -> Problem:
    return Problem.from_scene(Scene("facade", ROI, 1.0, buildings=(MIDDLE, BORDER), cameras=cameras))


# --------------------------------------------------------------------------
# facade voxels
# --------------------------------------------------------------------------

@pytest.mark.parametrize("spacing", [1.0, 2.0])
def test_facade_point_count_matches_the_hand_count(spacing):
    # A wall L long and h high holds (L / s) x (h / s) points: the middle
    # building has 2 (10 + 6) 8 / s^2, the border one loses its west wall:
    # (8 + 8 + 6) 4 / s^2.
    fp = facade_points((MIDDLE, BORDER), ROI, spacing)
    assert np.count_nonzero(fp.building == 0) == 2 * (10 + 6) * 8 / spacing**2
    assert np.count_nonzero(fp.building == 1) == (8 + 8 + 6) * 4 / spacing**2
    assert len(fp.points) == len(fp.normals) == len(fp.building)


def test_facade_points_lie_on_their_walls_offset_outwards_and_inside_the_roi():
    fp = facade_points((MIDDLE, BORDER), ROI, 1.0)
    p = fp.points
    assert np.all((p[:, 0] >= 0) & (p[:, 0] <= ROI[0]) & (p[:, 1] >= 0) & (p[:, 1] <= ROI[1]))
    for k, b in enumerate((MIDDLE, BORDER)):
        (x0, y0), (lx, ly, h) = b.corner, b.size
        q = p[fp.building == k] - FACADE_OFFSET * fp.normals[fp.building == k]   # back onto the wall
        on_x_wall = np.isclose(q[:, 0], x0) | np.isclose(q[:, 0], x0 + lx)
        on_y_wall = np.isclose(q[:, 1], y0) | np.isclose(q[:, 1], y0 + ly)
        assert np.all(on_x_wall ^ on_y_wall)
        assert np.all((q[:, 0] >= x0 - 1e-9) & (q[:, 0] <= x0 + lx + 1e-9))
        assert np.all((q[:, 1] >= y0 - 1e-9) & (q[:, 1] <= y0 + ly + 1e-9))
        assert np.all((q[:, 2] > 0) & (q[:, 2] < h))
        # Outwards: every point is outside its own box, at exactly the offset.
        assert not np.any(b.contains_xy(p[fp.building == k, 0], p[fp.building == k, 1]))
    # Cell centres: the south wall of the middle building at z = 0.5 is x = 20.5 .. 29.5.
    south = p[(fp.building == 0) & np.isclose(p[:, 1], 10.0 - FACADE_OFFSET) & np.isclose(p[:, 2], 0.5)]
    np.testing.assert_allclose(np.sort(south[:, 0]), np.arange(10) + 20.5)


def test_a_wall_that_is_no_multiple_of_the_spacing_gets_evenly_spread_points():
    # 5 m at spacing 2: round(2.5) = 3 cells of 5/3 m (halves round up); 3 m high: 2 rows of 1.5 m.
    fp = facade_points((Building((10.0, 10.0), (5.0, 5.0, 3.0)),), ROI, 2.0)
    assert len(fp.points) == 4 * 3 * 2
    south = fp.points[np.isclose(fp.points[:, 1], 10.0 - FACADE_OFFSET)]
    np.testing.assert_allclose(np.unique(south[:, 0]), 10.0 + (np.arange(3) + 0.5) * 5.0 / 3.0)
    np.testing.assert_allclose(np.unique(south[:, 2]), [0.75, 2.25])


def test_points_inside_a_touching_building_are_dropped():
    # B shares A's east wall x = 10: A's east-wall points (x = 10.05) lie inside
    # B (4 m tall) up to z = 4, and B's west-wall points inside A (all of them).
    a, b = Building((5.0, 5.0), (5.0, 4.0, 6.0)), Building((10.0, 5.0), (4.0, 4.0, 4.0))
    fp = facade_points((a, b), ROI, 1.0)
    a_east = (fp.building == 0) & np.isclose(fp.points[:, 0], 10.05)
    b_west = (fp.building == 1) & np.isclose(fp.points[:, 0], 9.95)
    assert a_east.sum() == 4 * 2 and np.all(fp.points[a_east, 2] > 4.0)
    assert b_west.sum() == 0


def test_no_buildings_no_facade_points():
    fp = facade_points((), ROI, 1.0)
    assert fp.points.shape == (0, 3)


def test_facade_points_reject_a_bad_spacing():
    with pytest.raises(ValueError, match="spacing"):
        facade_points((MIDDLE,), ROI, 0.0)


# --------------------------------------------------------------------------
# facade coverage
# --------------------------------------------------------------------------

def _walls(fp):
    west = (fp.building == 0) & np.isclose(fp.points[:, 0], 20.0 - FACADE_OFFSET)
    east = (fp.building == 0) & np.isclose(fp.points[:, 0], 30.0 + FACADE_OFFSET)
    return west, east


def test_a_facing_facade_point_is_covered_exactly_when_in_view():
    # 10 m west of the west wall, above its top: every west-wall point is in
    # line of sight, so coverage there is the in_view test alone.
    cam = PTZCamera("c", (10.0, 13.0, 10.0)).aimed_at(np.array([19.95, 13.0, 4.0]))
    problem = _facade_scene(cam)
    model = VoxelModel(problem, facade_points(problem.scene.buildings, problem.scene.size, 1.0))
    west, _ = _walls(model.facade)
    covered = np.zeros(model.n_facade, dtype=bool)
    covered[model.facade_coverage([cam])[0]] = True
    seen = in_view(model.facade.points, cam, problem.rho_min)
    assert seen[west].sum() >= 20
    np.testing.assert_array_equal(covered[west], seen[west])
    # The point the camera looks at (the wall cell around (20, 13, 4)) is covered.
    target = np.flatnonzero(west & np.isclose(model.facade.points[:, 1], 12.5) & np.isclose(model.facade.points[:, 2], 3.5))
    assert covered[target].all()


def test_a_facade_point_behind_the_building_is_never_covered():
    cam = PTZCamera("c", (10.0, 13.0, 10.0))
    problem = _facade_scene(cam)
    model = VoxelModel(problem, facade_points(problem.scene.buildings, problem.scene.size, 1.0))
    _, east = _walls(model.facade)
    # Aimed straight at a far-side point, it would be in view, but the building blocks it.
    back = int(np.flatnonzero(east & np.isclose(model.facade.points[:, 1], 13.5) & np.isclose(model.facade.points[:, 2], 2.5))[0])
    aimed = cam.aimed_at(model.facade.points[back], zoom=2.0)
    assert in_view(model.facade.points[back], aimed, problem.rho_min)
    assert back not in model.facade_coverage([aimed])[0]
    # No pan, tilt or zoom sees any of the far wall.
    assert not np.any(east[model.visibility.view(cam).indices])
    rng = np.random.default_rng(0)
    cams = [cam.with_ptz(pan=p, tilt=t, zoom=z) for p, t, z in
            zip(rng.uniform(0, 2 * math.pi, 200), rng.uniform(0, math.pi / 2, 200), rng.uniform(1, 4, 200))]
    for idx in model.facade_coverage(cams):
        assert not np.any(east[idx])


def test_facade_coverage_respects_the_density_limit():
    cam = PTZCamera("c", (10.0, 13.0, 10.0)).aimed_at(np.array([19.95, 13.0, 4.0]))
    problem = _facade_scene(cam)
    model = VoxelModel(problem, facade_points(problem.scene.buildings, problem.scene.size, 1.0))
    # At rho_min = 100 px/m the range at zoom 1 is 11.1 m: only the nearest wall points remain.
    idx = covered_facade(cam, model.visibility, rho_min=100.0)
    d = np.linalg.norm(model.facade.points[idx] - cam.center, axis=1)
    assert len(idx) > 0 and d.max() <= cam.range(100.0)


# --------------------------------------------------------------------------
# decision vectors and the knee
# --------------------------------------------------------------------------

def test_knee_is_the_point_nearest_utopia_after_normalisation():
    # Normalised: (0, 1), (0.25, 0.25), (1, 0): the middle one is nearest (0, 0).
    front = np.array([[-0.8, 0.3], [-0.7, 0.1], [-0.4, 0.02]])
    assert knee_index(front) == 1
    # A constant objective counts as 0 everywhere: the best of the other wins.
    assert knee_index(np.array([[-0.5, 0.1], [-0.6, 0.1]])) == 1
    assert knee_index(np.array([[0.0, 0.0]])) == 0


def test_knee_rejects_an_empty_front():
    with pytest.raises(ValueError, match="front"):
        knee_index(np.zeros((0, 2)))


def test_encode_decode_round_trip_and_bounds():
    cams = small_problem("empty", cameras=3).cameras
    cams = tuple(c.with_ptz(pan=0.3 * i, tilt=0.5, zoom=1.5 + i) for i, c in enumerate(cams))
    x = encode(cams)
    assert x.shape == (9,)
    np.testing.assert_allclose(encode(decode(cams, x)), x)
    xl, xu = search_bounds(cams, max_zoom=4.0)
    np.testing.assert_allclose(xl[2::3], 1.0)
    np.testing.assert_allclose(xu[2::3], 4.0)
    np.testing.assert_allclose(xu[1::3], math.pi / 2)


@pytest.mark.parametrize("bad", [{"pop_size": 1}, {"iterations": 0}, {"max_zoom": 0.5},
                                 {"facade_spacing": -1.0}, {"facade_offset": 0.0}])
def test_invalid_options_are_refused(bad):
    with pytest.raises(ValueError):
        PBAOptions(**bad)


def test_unknown_option_names_the_known_ones():
    with pytest.raises(TypeError, match="pop_size"):
        options_for("pba", population=3)


# --------------------------------------------------------------------------
# the search
# --------------------------------------------------------------------------

SMALL = {"pop_size": 12, "iterations": 8}


@pytest.fixture(scope="module")
def buildings_problem() -> Problem:
    return small_problem("buildings")


@pytest.fixture(scope="module")
def buildings_result(buildings_problem):
    return solve(buildings_problem, "pba", seed=0, **SMALL)


def test_pba_improves_rho_over_initial(buildings_problem, buildings_result):
    start = solve(buildings_problem, "initial").evaluation
    assert buildings_result.evaluation.rho > start.rho + 0.05
    assert buildings_result.extra["voxels_facade"] > 0


def test_pba_is_deterministic_per_seed(buildings_problem, buildings_result):
    again = solve(buildings_problem, "pba", seed=0, **SMALL)
    np.testing.assert_array_equal(encode(again.cameras), encode(buildings_result.cameras))
    assert again.evaluation == buildings_result.evaluation
    other = solve(buildings_problem, "pba", seed=1, **SMALL)
    assert not np.array_equal(encode(other.cameras), encode(buildings_result.cameras))


def test_knee_is_on_the_front_and_history_has_one_entry_per_generation(buildings_problem, buildings_result):
    r = buildings_result
    knee = [r.extra["knee_voxel_coverage"], r.extra["knee_voxel_overlap"]]
    front = np.array(r.extra["front"])
    assert len(front) == r.extra["front_size"] >= 1
    assert np.any(np.all(front == knee, axis=1))
    # The front is what its name says: no point dominates another.
    for a in front:
        dominated = (front[:, 0] >= a[0]) & (front[:, 1] <= a[1]) & np.any(front != a, axis=1)
        assert not dominated.any()
    # The knee rule picks it, and the returned cameras really score it.
    assert np.all(front[knee_index(front * [-1, 1])] == knee)
    model = VoxelModel(buildings_problem, facade_points(buildings_problem.scene.buildings, buildings_problem.scene.size, 1.0))
    score = model.score(r.cameras)
    assert score.coverage == pytest.approx(knee[0], abs=1e-12)
    assert score.overlap == pytest.approx(knee[1], abs=1e-12)
    # One history entry per generation; the last is the returned knee.
    assert len(r.history) == r.iterations == SMALL["iterations"]
    assert [h["iteration"] for h in r.history] == list(range(1, SMALL["iterations"] + 1))
    assert r.history[-1]["coverage"] == pytest.approx(r.evaluation.coverage)
    assert r.history[-1]["voxel_coverage"] == pytest.approx(knee[0])
    assert r.extra["evaluations"] >= SMALL["pop_size"]


def test_search_stays_in_the_box(buildings_result):
    for c in buildings_result.cameras:
        assert c.tilt_range[0] <= c.tilt <= c.tilt_range[1]
        assert 1.0 <= c.zoom <= 4.0


def test_the_initial_configuration_seeds_the_population(buildings_problem):
    # With one generation the front is the initial population's: the scene's
    # configuration is in it, so the knee never scores worse on both objectives.
    r = solve(buildings_problem, "pba", pop_size=4, iterations=1)
    model = VoxelModel(buildings_problem, facade_points(buildings_problem.scene.buildings, buildings_problem.scene.size, 1.0))
    start = model.score(buildings_problem.cameras)
    front = np.array(r.extra["front"])
    assert np.any((front[:, 0] >= start.coverage) & (front[:, 1] <= start.overlap))
    assert len(r.history) == 1


def test_empty_scene_has_only_ground_voxels():
    r = solve(small_problem("empty", cameras=3, size=30.0), "pba", pop_size=6, iterations=3)
    assert r.extra["voxels_facade"] == 0
    assert r.extra["voxels_ground"] == 900
    assert r.extra["knee_voxel_coverage"] == pytest.approx(r.evaluation.coverage)


def test_a_scene_without_cameras_returns_nothing_covered():
    problem = Problem.from_scene(Scene("none", ROI, 1.0, buildings=(MIDDLE,)))
    r = solve(problem, "pba", pop_size=4, iterations=2)
    assert r.cameras == () and r.evaluation.coverage == 0.0
