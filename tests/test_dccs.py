"""DCCS (ptz3d.control.dccs): the coverage functional, its finite-difference gradient, and the ascent."""

import dataclasses
import math

import numpy as np
import pytest

from conftest import small_problem
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, solve
from ptz3d.control.dccs import (
    CoverageFunctional,
    DCCSOptions,
    coverage_functional,
    project_gradient,
    stepped,
)
from ptz3d.coverage import covered_samples
from ptz3d.quality import camera_quality

RAD = math.radians


def _one_camera_problem(cam: PTZCamera) -> Problem:
    """The 40 m x 40 m empty protocol scene with ``cam`` as its only camera."""
    return Problem.from_scene(small_problem("empty").scene.with_cameras([cam]))


def _brute_force_h(problem: Problem, cam: PTZCamera) -> float:
    """H of one camera from scratch: every sample tested (no culling), Q_c on the covered ones."""
    mask = np.zeros(problem.grid.n_samples, dtype=bool)
    mask[covered_samples([cam], problem.grid, problem.visibility, cull=False).indices[0]] = True
    q = np.where(mask, camera_quality(problem.grid.points, cam).total, 0.0)
    return float(problem.sample_weights() @ q)


# A camera 4.5 m inside the west edge, looking west-north-west at 60 deg:
# its aim point is off the ROI and about a quarter of its footprint is on it.
EDGE_CAMERA = PTZCamera("edge", (4.5, 20.5, 10.0), pan=RAD(160.0), tilt=RAD(60.0))


# --------------------------------------------------------------------------
# the functional
# --------------------------------------------------------------------------

def test_combines_agree_for_one_camera_and_bound_the_max_for_two():
    q1 = np.array([0.0, 0.2, 0.7, 1.0])
    q2 = np.array([0.0, 0.0, 0.5, 1.0])
    w = np.ones(4)
    single = [coverage_functional(q1[None], w, c) for c in ("max", "union", "softmax")]
    assert single == pytest.approx([q1.sum()] * 3, abs=1e-12)
    both = np.stack([q1, q2])
    assert coverage_functional(both, w, "max") == pytest.approx(np.maximum(q1, q2).sum(), abs=1e-12)
    assert coverage_functional(both, w, "union") == pytest.approx((1 - (1 - q1) * (1 - q2)).sum(), abs=1e-12)
    t = 0.05
    soft = coverage_functional(both, w, "softmax", t)
    # max <= softmax <= max + T log 2 on the two doubly covered samples
    assert np.maximum(q1, q2).sum() <= soft <= np.maximum(q1, q2).sum() + 2 * t * math.log(2) + 1e-12


def test_cached_functional_equals_the_brute_force_one():
    problem = _one_camera_problem(EDGE_CAMERA)
    assert CoverageFunctional(problem, [EDGE_CAMERA]).value() == pytest.approx(_brute_force_h(problem, EDGE_CAMERA), rel=1e-12)


def test_gradient_of_a_camera_half_off_the_roi_points_toward_the_roi_and_converges():
    problem = _one_camera_problem(EDGE_CAMERA)
    h = CoverageFunctional(problem, [EDGE_CAMERA])
    steps_deg = [2.0, 1.0, 0.5, 0.25, 0.125, 0.0625]
    grads = np.array([h.gradient(0, RAD(s), 0.02 * s) for s in steps_deg])
    fine = grads[-1]
    # Signs by hand: more tilt (toward nadir) pulls the footprint back over the
    # ROI; less pan turns it from west-north-west toward north, along the edge.
    # Zooming in shrinks the part that is on the ROI.
    assert fine[1] > 1e-3 and fine[0] < -1e-3 and fine[2] < -1e-3
    assert np.all(np.sign(grads) == np.sign(fine))
    # Refinement converges: the two finest steps agree to 0.1 %, every step to 5 %.
    assert np.abs(grads[-2] - fine) == pytest.approx(0.0, abs=1e-3 * np.abs(fine).max())
    assert np.all(np.abs(grads - fine) <= 0.05 * np.abs(fine))
    # The cached difference equals the brute-force central difference.
    d = RAD(steps_deg[-1])
    tilt_fd = (_brute_force_h(problem, EDGE_CAMERA.with_ptz(tilt=EDGE_CAMERA.tilt + d))
               - _brute_force_h(problem, EDGE_CAMERA.with_ptz(tilt=EDGE_CAMERA.tilt - d))) / (2 * d)
    pan_fd = (_brute_force_h(problem, EDGE_CAMERA.with_ptz(pan=EDGE_CAMERA.pan + d))
              - _brute_force_h(problem, EDGE_CAMERA.with_ptz(pan=EDGE_CAMERA.pan - d))) / (2 * d)
    assert fine[:2] == pytest.approx([pan_fd, tilt_fd], rel=1e-9)


def test_an_isolated_nadir_camera_has_zero_pan_and_tilt_gradient_and_does_not_move():
    # The papers' observation, by symmetry: H(tilt 90 + s) = H(90 - s).
    cam = PTZCamera("nadir", (20.5, 20.5, 10.0))
    problem = _one_camera_problem(cam)
    g = CoverageFunctional(problem, [cam]).gradient(0, RAD(0.5), 0.01)
    assert np.abs(g[:2]).max() < 1e-12
    assert g[2] < 0.0                              # zooming in loses footprint and resolution quality
    assert np.all(project_gradient(cam, g) == pytest.approx(0.0, abs=1e-12))
    result = solve(problem, "dccs", iterations=10)
    assert result.extra["stop"] == "eps" and result.iterations == 1
    assert (result.cameras[0].pan, result.cameras[0].tilt, result.cameras[0].zoom) == pytest.approx((cam.pan, cam.tilt, cam.zoom), abs=1e-12)


# --------------------------------------------------------------------------
# the ascent
# --------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["empty", "buildings", "targets"])
def test_ascent_never_lowers_h_and_keeps_rho_above_its_start(kind):
    """Asserted: H is non-decreasing at every iteration (the step halving
    guarantees it) and ends above its start; on these scenes rho stays at or
    above its initial value at every iteration. rho itself is not monotone:
    it peaks and falls back as overlap grows (not asserted)."""
    problem = small_problem(kind)
    rho0 = problem.evaluate(problem.cameras).rho
    result = solve(problem, "dccs", iterations=15)
    h = [result.extra["H_initial"]] + [row["H"] for row in result.history]
    assert np.all(np.diff(h) >= 0.0)
    assert h[-1] > h[0]
    assert min(row["objective"] for row in result.history) >= rho0
    assert result.evaluation.rho >= rho0
    assert len(result.history) == result.iterations
    assert all(row["max_force"] > 0 for row in result.history)


def test_a_camera_aimed_mostly_outside_turns_toward_the_roi():
    problem = _one_camera_problem(EDGE_CAMERA)
    before = len(problem.coverage([EDGE_CAMERA]).indices[0])
    result = solve(problem, "dccs", iterations=20)
    cam = result.cameras[0]
    assert len(problem.coverage([cam]).indices[0]) > 5 * before
    x, y = cam.aim_point()[:2]
    assert 0.0 <= x <= 40.0 and 0.0 <= y <= 40.0     # the aim point started at x = -0.93


def test_a_camera_aimed_mostly_outside_turns_inward_among_others():
    base = small_problem("empty")
    problem = Problem.from_scene(base.scene.with_cameras([EDGE_CAMERA, *base.cameras]))
    result = solve(problem, "dccs", iterations=10)
    assert result.cameras[0].aim_point()[0] > EDGE_CAMERA.aim_point()[0]
    assert len(problem.coverage(result.cameras).indices[0]) > len(problem.coverage([EDGE_CAMERA]).indices[0])
    assert result.evaluation.coverage > problem.evaluate(problem.cameras).coverage


def test_deterministic():
    problem = small_problem("buildings")
    a = solve(problem, "dccs", iterations=8)
    b = solve(problem, "dccs", iterations=8)
    assert [(c.pan, c.tilt, c.zoom) for c in a.cameras] == [(c.pan, c.tilt, c.zoom) for c in b.cameras]
    assert [row["H"] for row in a.history] == [row["H"] for row in b.history]


# --------------------------------------------------------------------------
# bounds
# --------------------------------------------------------------------------

@pytest.mark.parametrize("tilt_deg, zoom_range, active", [
    ((45.0, 90.0), (1.0, 20.0), "tilt"),     # unbounded, these cameras settle at tilt 27-55 deg
    ((0.0, 90.0), (1.0, 1.1), "zoom"),       # ... and two of them at zoom 1.2
])
def test_tilt_and_zoom_stay_in_their_ranges_and_the_bounds_are_reached(tilt_deg, zoom_range, active):
    base = small_problem("empty")
    tilt_range = (RAD(tilt_deg[0]), RAD(tilt_deg[1]))
    cams = [dataclasses.replace(c, tilt_range=tilt_range, zoom_range=zoom_range) for c in base.cameras]
    problem = Problem.from_scene(base.scene.with_cameras(cams))
    result = solve(problem, "dccs", iterations=25)
    tilts = np.array([c.tilt for c in result.cameras])
    zooms = np.array([c.zoom for c in result.cameras])
    assert np.all((tilts >= tilt_range[0]) & (tilts <= tilt_range[1]))
    assert np.all((zooms >= zoom_range[0]) & (zooms <= zoom_range[1]))
    if active == "tilt":
        assert np.count_nonzero(tilts == tilt_range[0]) >= 2
    else:
        assert np.count_nonzero(zooms == zoom_range[1]) >= 2


def test_step_clamps_and_crosses_nadir():
    cam = PTZCamera("c", (0.0, 0.0, 10.0), pan=RAD(30.0), tilt=RAD(80.0), zoom=2.0,
                    tilt_range=(RAD(10.0), RAD(90.0)), zoom_range=(1.0, 4.0))
    low = stepped(cam, np.array([0.0, RAD(-100.0), 10.0]))
    assert low.tilt == cam.tilt_range[0] and low.zoom == 4.0
    crossed = stepped(cam, np.array([0.0, RAD(15.0), -10.0]))           # 95 deg = the view at pan 210, tilt 85
    assert math.degrees(crossed.pan) == pytest.approx(210.0) and math.degrees(crossed.tilt) == pytest.approx(85.0)
    assert crossed.zoom == 1.0
    assert np.allclose(crossed.rotation[:, 2], PTZCamera("r", (0, 0, 10), pan=RAD(30.0), tilt=RAD(95.0),
                                                         tilt_range=(0.0, RAD(180.0))).rotation[:, 2])
    clamped = stepped(cam, np.array([0.0, RAD(15.0), 0.0]), through_nadir=False)
    assert clamped.tilt == cam.tilt_range[1] and clamped.pan == cam.pan


def test_projection_drops_only_pushes_out_of_an_active_bound():
    at_bounds = PTZCamera("c", (0.0, 0.0, 10.0), tilt=RAD(90.0), zoom=1.0)
    g = np.array([0.1, 0.2, -0.3])
    assert project_gradient(at_bounds, g).tolist() == [0.1, 0.2, 0.0]                  # nadir is open
    assert project_gradient(at_bounds, g, through_nadir=False).tolist() == [0.1, 0.0, 0.0]
    assert project_gradient(at_bounds, -g).tolist() == (-g).tolist()
    inside = at_bounds.with_ptz(tilt=RAD(45.0), zoom=2.0)
    assert project_gradient(inside, g).tolist() == g.tolist()


# --------------------------------------------------------------------------
# options
# --------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("gain", 0.0), ("max_step_deg", -1.0), ("max_zoom_step", 0.0), ("fd_step_deg", 0.0),
    ("fd_step_log_zoom", -0.01), ("temperature", 0.0), ("eps", -1e-9), ("halvings", -1), ("combine", "mean"),
])
def test_invalid_option_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        DCCSOptions(**{field: value})


@pytest.mark.parametrize("combine", ["union", "softmax"])
def test_smooth_combines_also_ascend(combine):
    problem = small_problem("empty")
    result = solve(problem, "dccs", iterations=5, combine=combine)
    h = [result.extra["H_initial"]] + [row["H"] for row in result.history]
    assert np.all(np.diff(h) >= 0.0) and h[-1] > h[0]
    assert result.options["combine"] == combine


@pytest.mark.parametrize("combine", ["max", "union", "softmax"])
def test_sparse_reduction_equals_the_dense_one(combine):
    # The sample-by-camera matrix reduced row by row against reduce_qualities on the dense
    # (n_cameras, N) array, bit for bit.
    from ptz3d.control.dccs import CameraSamples, reduce_qualities, reduce_rows, sample_major

    rng = np.random.default_rng(2)
    n_cam, n = 7, 500
    samples = []
    dense = np.zeros((n_cam, n))
    for i in range(n_cam):
        idx = np.sort(rng.choice(n, rng.integers(0, 200), replace=False))
        q = rng.uniform(0, 1, len(idx))
        samples.append(CameraSamples(idx, q))
        dense[i, idx] = q
    sparse = reduce_rows(sample_major(samples, n), combine, 0.05)
    np.testing.assert_array_equal(sparse, reduce_qualities(dense, combine, 0.05))
