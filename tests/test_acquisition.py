"""Target acquisition (the ALUL paper): pan masks, visible and occluded cells, hill-climb and s-alul
(Algorithm 1), static configurations, target walks, and the acquisition metrics, against
hand-derived truths."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from ptz3d.alul import max_alul
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.coverage import covered_by_camera
from ptz3d.grid import make_grid
from ptz3d.scene import Building, Scene
from ptz3d.sim.acquisition import (
    PanMasks, acquisition_metrics, best_static, max_alul_of, pan_indices, pan_masks, run_benchmark, simulate,
    visible_cells,
)
from ptz3d.sim.targets import MOVES_8, TargetWalk, allowed_moves, random_trajectories

TILT = math.radians(30.0)
HEIGHT = 10.0
# Default camera: f_px = 640 / tan 30 deg, range R = f_px / 25 px/m, vfov/2 = atan(480 / f_px).
F_PX = 640.0 / math.tan(math.radians(30.0))
R_FAR = math.sqrt((F_PX / 25.0) ** 2 - HEIGHT**2)                     # 43.2 m on the ground
R_NEAR = HEIGHT / math.tan(TILT + math.atan(480.0 / F_PX))            # 7.43 m: the image's bottom edge


def flat_problem(cameras, buildings=(), size=100.0) -> Problem:
    return Problem.from_scene(Scene(name="t", size=(size, size), interval=1.0, buildings=tuple(buildings),
                                    cameras=tuple(cameras)))


def camera(x, y, pan=0.0, name="C") -> PTZCamera:
    return PTZCamera(name=name, position=(x, y, HEIGHT), pan=pan, tilt=TILT)


def ground_distance(problem: Problem, pm: PanMasks, cam: PTZCamera) -> np.ndarray:
    p = problem.grid.points[pm.roi_cells]
    return np.hypot(p[:, 0] - cam.position[0], p[:, 1] - cam.position[1])


# --------------------------------------------------------------------------
# pan masks, visible and occluded cells
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def centre():
    cam = camera(50.5, 50.5)
    problem = flat_problem([cam])
    return problem, cam, pan_masks(problem, [cam])


def test_the_mask_at_pan_0_is_the_coverage_model(centre):
    problem, cam, pm = centre
    assert pm.masks.shape == (1, 36, problem.grid.n_samples) and pm.pans[1] == pytest.approx(math.radians(10))
    expected = np.zeros(problem.grid.n_samples, dtype=bool)
    expected[covered_by_camera(cam.with_ptz(pan=0.0), problem.grid, problem.visibility, problem.rho_min)] = True
    np.testing.assert_array_equal(pm.masks[0, 0], expected)
    np.testing.assert_array_equal(pan_indices(pm, [cam.with_ptz(pan=math.radians(41))]), [4])


def test_the_union_over_pans_is_the_annulus_between_the_near_edge_and_the_range(centre):
    # No pan sees a cell nearer than R_NEAR: its projection on every optical axis is shorter
    # than the near edge's distance. 36 pans 10 deg apart put the near edge on a 36-gon of
    # inradius R_NEAR (circumradius R_NEAR / cos 5 deg), and a 60 deg field of view leaves no
    # gap between pans; the range sphere stops the footprint at R_FAR on the ground.
    problem, cam, pm = centre
    r = ground_distance(problem, pm, cam)
    vis = visible_cells(pm)
    assert not vis[r < R_NEAR - 1e-6].any()
    assert vis[(r > R_NEAR / math.cos(math.radians(5)) + 0.5) & (r < R_FAR - 0.5)].all()
    assert not vis[r > R_FAR + 1e-6].any()
    area = math.pi * (R_FAR**2 - R_NEAR**2)
    assert vis.sum() == pytest.approx(area, rel=0.02)


def test_a_wall_occludes_the_cells_behind_it_at_every_pan():
    # A 20 m tall wall x in [60, 61], y in [35, 65] and a camera 10 m high at (50.5, 50.5):
    # every ray to the ground stays below 10 m, so a ground cell is hidden exactly when the
    # ground segment to it crosses the wall's footprint. The segment's y at x = X is
    # y(X) = 50.5 + (y - 50.5) (X - 50.5) / (x - 50.5).
    cam = camera(50.5, 50.5)
    problem = flat_problem([cam], [Building(corner=(60.0, 35.0), size=(1.0, 30.0, 20.0))])
    pm = pan_masks(problem, [cam])
    p = problem.grid.points[pm.roi_cells]
    x, y = p[:, 0], p[:, 1]
    r = ground_distance(problem, pm, cam)
    annulus = (r > R_NEAR / math.cos(math.radians(5)) + 0.5) & (r < R_FAR - 0.5)
    with np.errstate(divide="ignore", invalid="ignore"):
        y60 = 50.5 + (y - 50.5) * (60.0 - 50.5) / (x - 50.5)
        y61 = 50.5 + (y - 50.5) * (61.0 - 50.5) / (x - 50.5)
    m = 0.2
    behind = x > 61.0
    blocked = behind & (y60 >= 35.0 + m) & (y60 <= 65.0 - m)
    clear = (x < 60.0) | (behind & (((y60 > 65.0 + m) & (y61 > 65.0 + m)) | ((y60 < 35.0 - m) & (y61 < 35.0 - m))))
    vis = visible_cells(pm)
    assert (blocked & annulus).sum() > 300              # a real shadow, within range
    assert not vis[blocked].any()
    assert vis[clear & annulus].all()
    res = simulate(pm, [0], 3, "static")
    assert res.occluded_fraction == pytest.approx(1.0 - vis.mean()) and res.visible_fraction == pytest.approx(vis.mean())


def test_a_pan_step_must_divide_360(centre):
    problem, cam, _ = centre
    with pytest.raises(ValueError, match="pan_step_deg"):
        pan_masks(problem, [cam], pan_step_deg=7.0)
    with pytest.raises(ValueError, match="roi"):
        pan_masks(problem, [cam], roi=np.ones((3, 3), dtype=bool))


# --------------------------------------------------------------------------
# Algorithm 1
# --------------------------------------------------------------------------

def test_hill_climb_sweeps_one_way_round(centre):
    # One camera, nothing else: at step t the cells ahead of the sweep were last seen longest
    # ago (u = t), those behind it a step or two ago, so it keeps panning the same way: after
    # k steps it has turned k * 10 deg, round and past a full turn.
    _, _, pm = centre
    res = simulate(pm, [0], 45, "hill-climb")
    d = int(res.pans[1, 0])
    assert d in (1, 35)
    step = 1 if d == 1 else -1
    np.testing.assert_array_equal(res.pans[:, 0], (step * np.arange(45)) % 36)


def test_hill_climb_first_turns_towards_more_unseen_cells():
    # 10.5 m from the south edge, facing east: the right pan (-10 deg) is the left pan's mirror
    # about y = 10.5 and loses the cells below y = 0, so left (+10 deg, counter-clockwise) has
    # more cells of equal u and wins; then it sweeps on to the left.
    cam = camera(50.5, 10.5)
    problem = flat_problem([cam])
    pm = pan_masks(problem, [cam])
    assert pm.masks[0, 1].sum() > pm.masks[0, 35].sum()
    res = simulate(pm, [0], 9, "hill-climb")
    np.testing.assert_array_equal(res.pans[:, 0], np.arange(9))
    np.testing.assert_array_equal(res.tva, pm.masks[0, np.arange(9)].sum(axis=1))


@pytest.fixture(scope="module")
def three():
    cams = [camera(20.5, 20.5, name="A"), camera(45.5, 30.5, name="B"), camera(25.5, 48.5, name="C")]
    problem = flat_problem(cams, [Building(corner=(30.0, 20.0), size=(6.0, 15.0, 20.0)),
                                  Building(corner=(10.0, 35.0), size=(12.0, 4.0, 20.0))], size=60.0)
    return problem, cams, pan_masks(problem, cams, pan_step_deg=20.0)


def test_s_alul_accepts_only_moves_within_the_threshold(three):
    _, _, pm = three
    start = best_static(pm, "max-alul").pans                  # a start within the threshold
    hc = simulate(pm, start, 60, "hill-climb")
    threshold = 0.5 * (hc.max_alul[0] + hc.s_alul)
    assert hc.max_alul[0] <= threshold < hc.s_alul            # the constraint binds
    res = simulate(pm, start, 60, "s-alul", threshold=threshold)
    moved = np.r_[False, (np.diff(res.pans, axis=0) != 0).any(axis=1)]
    assert moved.sum() > 10
    assert (res.max_alul[moved] <= threshold + 1e-9).all()
    assert res.s_alul <= threshold + 1e-9                     # feasible start, and every move checked
    steps = np.diff(res.pans, axis=0) % pm.n_pans
    assert np.isin(steps, [0, 1, pm.n_pans - 1]).all()        # one increment at most
    assert not np.array_equal(res.pans, hc.pans)


def test_s_alul_with_a_huge_threshold_is_hill_climb(three):
    _, cams, pm = three
    start = pan_indices(pm, cams)
    hc = simulate(pm, start, 40, "hill-climb")
    sa = simulate(pm, start, 40, "s-alul", threshold=1e9)
    np.testing.assert_array_equal(sa.pans, hc.pans)
    np.testing.assert_array_equal(sa.tva, hc.tva)
    np.testing.assert_array_equal(sa.max_alul, hc.max_alul)
    with pytest.raises(ValueError, match="threshold"):
        simulate(pm, start, 5, "s-alul")
    with pytest.raises(ValueError, match="algorithm"):
        simulate(pm, start, 5, "random")


def test_the_per_step_series_are_the_tva_and_max_alul_of_the_pans(three):
    problem, cams, pm = three
    res = simulate(pm, pan_indices(pm, cams), 12, "hill-climb")
    for t in (0, 5, 11):
        seen = pm.masks[np.arange(3), res.pans[t]].any(axis=0)
        assert res.tva[t] == seen.sum()
        uncovered = np.zeros(problem.grid.shape, dtype=bool)
        uncovered[pm.roi] = ~seen
        assert res.max_alul[t] == pytest.approx(max_alul(uncovered, 1.0), rel=1e-12)
    assert res.s_alul == res.max_alul.max()


# --------------------------------------------------------------------------
# static configurations
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tiny(three):
    problem, cams, _ = three
    return problem, pan_masks(problem, cams, pan_step_deg=45.0)       # 8^3 = 512 combinations


def brute_force(problem, pm, objective):
    best_key, best = None, None
    for combo in itertools.product(range(pm.n_pans), repeat=pm.masks.shape[0]):
        seen = pm.masks[np.arange(len(combo)), list(combo)].any(axis=0)
        tva = int(seen.sum())
        if objective == "tva":
            key = (-tva,)
        else:
            uncovered = np.zeros(problem.grid.shape, dtype=bool)
            uncovered[pm.roi] = ~seen
            key = (round(max_alul(uncovered, 1.0), 9), -tva)
        if best_key is None or key < best_key:
            best_key, best = key, combo
    return np.array(best), best_key


@pytest.mark.parametrize("objective", ["tva", "max-alul"])
def test_exhaustive_best_static_is_brute_force(tiny, objective):
    problem, pm = tiny
    choice = best_static(pm, objective)
    pans, key = brute_force(problem, pm, objective)
    assert choice.search == "exhaustive" and choice.evaluations == 512
    np.testing.assert_array_equal(choice.pans, pans)
    assert choice.tva == -key[-1]
    if objective == "max-alul":
        assert choice.max_alul == pytest.approx(key[0], abs=1e-9)


@pytest.mark.parametrize("objective", ["tva", "max-alul"])
def test_greedy_is_never_worse_than_its_start_nor_better_than_the_optimum(tiny, objective):
    _, pm = tiny
    optimum = best_static(pm, objective)
    rng = np.random.default_rng(3)
    for start in [None] + [rng.integers(0, pm.n_pans, size=3) for _ in range(4)]:
        g = best_static(pm, objective, limit=1, start=start)
        assert g.search == "greedy"
        if start is None:  # each camera's best pan on its own
            if objective == "tva":
                start = np.array([np.argmax(m.sum(axis=1)) for m in pm.masks])
            else:
                keys = [np.lexsort((-m.sum(axis=1), np.round(max_alul_of(pm, m), 9))) for m in pm.masks]
                start = np.array([k[0] for k in keys])
        seen0 = pm.masks[np.arange(3), start].any(axis=0)
        if objective == "tva":
            assert seen0.sum() <= g.tva <= optimum.tva
        else:
            assert optimum.max_alul - 1e-9 <= g.max_alul <= max_alul_of(pm, seen0[None])[0] + 1e-9


# --------------------------------------------------------------------------
# targets
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def terrace():
    # Ground at 0 m for x < 10, 4 m for 10 <= x < 20 (a walkable 4 m step), 10 m beyond
    # (a 6 m terrace edge: never crossed), and a 5 m x 5 m building at (22, 22).
    grid = make_grid(Scene(name="t", size=(30.0, 30.0), interval=1.0,
                           buildings=(Building(corner=(22.0, 22.0), size=(5.0, 5.0, 8.0)),)))
    x = grid.xs[None, :].repeat(len(grid.ys), axis=0)
    return dataclasses.replace(grid, height=np.select([x < 10, x < 20], [0.0, 4.0], 10.0))


@pytest.mark.parametrize("neighbours", [4, 8])
def test_targets_never_climb_over_5_m_nor_enter_a_building(terrace, neighbours):
    grid = terrace
    walk = TargetWalk(neighbours=neighbours)
    tr = random_trajectories(grid, 60, 400, seed=1, walk=walk)
    assert tr.shape == (60, 400) and tr.min() >= 0 and tr.max() < grid.n_samples
    rows, cols = np.nonzero(grid.ground)                     # sample number -> cell
    h = grid.height[grid.ground]
    dh = np.abs(np.diff(h[tr], axis=1))
    assert dh.max() <= 5.0
    assert (dh == 4.0).any()                                 # the 4 m step is walked
    dr, dc = np.diff(rows[tr], axis=1), np.diff(cols[tr], axis=1)
    assert np.abs(dr).max() <= 1 and np.abs(dc).max() <= 1
    if neighbours == 4:
        assert (np.abs(dr) + np.abs(dc)).max() <= 1
    high = h[tr[:, 0]] == 10.0
    assert high.any() and (h[tr[high]] == 10.0).all() and (h[tr[~high]] < 10.0).all()
    assert not grid.building[rows[tr], cols[tr]].any()
    # A bias to go straight: most moves repeat the last one; some steps stand still.
    move = np.stack([dr, dc], axis=-1)
    both = (move[:, 1:] != 0).any(-1) & (move[:, :-1] != 0).any(-1)
    same = (move[:, 1:] == move[:, :-1]).all(-1)
    assert same[both].mean() > 0.6
    assert ((dr == 0) & (dc == 0)).any()


def test_targets_are_seeded_and_start_in_the_roi(terrace):
    roi = np.zeros(terrace.shape, dtype=bool)
    roi[2:6, 3:8] = True
    a = random_trajectories(terrace, 20, 50, roi, seed=7)
    np.testing.assert_array_equal(a, random_trajectories(terrace, 20, 50, roi, seed=7))
    assert not np.array_equal(a, random_trajectories(terrace, 20, 50, roi, seed=8))
    assert np.isin(a[:, 0], terrace.index[roi]).all()
    moves = allowed_moves(terrace)
    assert moves.shape == terrace.shape + (8,) and not moves[terrace.building].any()
    assert not moves[0, :, 3].any() and not moves[:, 19, 0].any()    # off the grid; the 6 m edge
    assert MOVES_8.shape == (8, 2)


# --------------------------------------------------------------------------
# acquisition metrics
# --------------------------------------------------------------------------

def test_acquisition_time_and_tracking_by_hand():
    # A 1 x 10 strip, one static camera: at pan 0 it sees cells 7 and 8, at pan 1 cells 2-5,
    # so the visible ROI is {2, 3, 4, 5, 7, 8}. Target 0 enters it at step 2 (cell 2), is first
    # seen at step 5 (cell 7): 3 steps to acquire; seen at 5, 6 and 8: runs 2 and 1, mean 1.5.
    # Target 1 never leaves cells 0-1 (never visible); target 2 stays on 2-5 (never seen).
    masks = np.zeros((1, 2, 10), dtype=bool)
    masks[0, 0, [7, 8]] = True
    masks[0, 1, 2:6] = True
    pm = PanMasks(np.array([0.0, math.pi]), masks, np.arange(10), np.ones((1, 10), dtype=bool), 1.0, 10)
    targets = np.array([
        [0, 1, 2, 3, 5, 7, 8, 9, 8, 9],
        [0, 1, 0, 1, 0, 1, 0, 1, 0, 1],
        [2, 3, 4, 5, 4, 3, 2, 3, 4, 5],
    ])
    res = simulate(pm, [0], 10, "static", targets=targets)
    acq = res.acquisition
    np.testing.assert_array_equal(acq.entered, [2, -1, 0])
    np.testing.assert_array_equal(acq.acquired, [5, -1, -1])
    assert acq.mean_time_to_acquire == 3.0
    assert sorted(acq.run_lengths.tolist()) == [1, 2] and acq.mean_tracked == 1.5
    assert (acq.n_acquired, acq.n_unacquired, acq.n_never_visible) == (1, 1, 1)
    assert res.tva.tolist() == [2] * 10 and res.visible_fraction == 0.6
    assert res.max_alul[0] == pytest.approx(max_alul(~masks[0, 0][None], 1.0))
    s = res.summary()
    assert s["mean_time_to_acquire"] == 3.0 and s["unacquired"] == 1 and s["never_visible"] == 1


def test_acquisition_metrics_reject_a_target_seen_off_the_visible_roi():
    with pytest.raises(ValueError, match="visible"):
        acquisition_metrics(np.zeros((1, 3), dtype=bool), np.ones((1, 3), dtype=bool))


def test_run_benchmark_reports_its_timings(three):
    problem, cams, _ = three
    out = run_benchmark(problem, cams, steps=20, n_targets=5)
    assert {"precompute_ms", "run_ms", "ms_per_step", "targets_ms"} <= out.keys()
    assert out["steps"] == 20 and out["n_cameras"] == 3 and out["ms_per_step"] > 0


def test_s_alul_above_its_threshold_never_raises_max_alul(three):
    # A threshold below every reachable Max-ALUL: a move is allowed only when it
    # does not raise the network's Max-ALUL (the "makes it exceed" reading), so
    # the series never rises, where hill-climb's does.
    _, cams, pm = three
    start = pan_indices(pm, cams)
    hc = simulate(pm, start, 40, "hill-climb")
    assert (np.diff(hc.max_alul) > 1e-9).any()
    res = simulate(pm, start, 40, "s-alul", threshold=0.0)
    assert (np.diff(res.max_alul) <= 1e-9).all()
