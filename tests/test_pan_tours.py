"""Patrol tours of panning cameras (the ALUL setting): the mass model, the tour's rules, and its run in the simulation."""

from __future__ import annotations

import numpy as np
import pytest

from ptz3d.control import Problem
from ptz3d.scene import Building, Scene
from ptz3d.camera import PTZCamera
from ptz3d.sim.acquisition import PanMasks, best_static, pan_masks, simulate
from ptz3d.sim.pan_tours import expected_time_to_acquire, mass_transition, plan_pan_tour, run_tour
from ptz3d.sim.targets import TargetWalk, random_trajectories
from ptz3d.site import Site


@pytest.fixture(scope="module")
def yard():
    scene = Scene("yard", (40.0, 30.0), 2.0, buildings=(Building((16.0, 10.0), (8.0, 8.0, 10.0)),))
    site = Site.from_scene(scene)
    cams = (PTZCamera("A", (2.0, 2.0, 6.0), tilt=np.radians(30.0)), PTZCamera("B", (38.0, 28.0, 6.0), tilt=np.radians(30.0)))
    problem = Problem(site, cams)
    return problem, pan_masks(problem, cams, site.roi, pan_step_deg=30.0)


def test_the_mass_moves_without_loss(yard):
    problem, _ = yard
    move = mass_transition(problem.grid)                       # (cell, heading) states, 8 headings
    m = np.random.default_rng(0).random(problem.grid.n_samples * 8)
    assert (move @ m).sum() == pytest.approx(m.sum(), rel=1e-12)
    assert (move.data >= 0).all()


def test_a_walk_that_stands_still_keeps_the_mass(yard):
    problem, _ = yard
    move = mass_transition(problem.grid, TargetWalk(p_stand=1.0, p_turn=0.0))
    m = np.random.default_rng(1).random(problem.grid.n_samples * 8)
    np.testing.assert_allclose(move @ m, m, rtol=1e-12)


def test_a_walk_that_goes_straight_carries_the_mass_along_its_heading(yard):
    # Never standing, never turning: one step moves a cell's east-heading mass one cell east
    # (heading 0 is MOVES_8[0] = (0, +1), a column to the right), where that move is allowed.
    problem, _ = yard
    grid = problem.grid
    move = mass_transition(grid, TargetWalk(p_stand=0.0, p_turn=0.0))
    r, c = 5, 3                                                   # open ground, away from the building and edges
    here, east = grid.index[r, c], grid.index[r, c + 1]
    m = np.zeros(grid.n_samples * 8)
    m[here * 8 + 0] = 1.0
    out = move @ m
    assert out[east * 8 + 0] == pytest.approx(1.0)


@pytest.mark.parametrize("cycle", [12, 25])
def test_a_tour_moves_one_pan_step_at_most_and_closes(yard, cycle):
    problem, pm = yard
    start = np.array(best_static(pm, "tva").pans)
    tour = plan_pan_tour(pm, problem.grid, start, cycle)
    assert tour.shape == (cycle, 2)
    np.testing.assert_array_equal(tour[0], start)
    n = pm.n_pans
    steps = np.abs((np.roll(tour, -1, axis=0) - tour + n // 2) % n - n // 2)   # the last row to the first included
    assert steps.max() <= 1
    np.testing.assert_array_equal(run_tour(tour, 2 * cycle + 3)[cycle:2 * cycle], tour)


def test_the_simulation_runs_the_tour(yard):
    problem, pm = yard
    start = np.array(best_static(pm, "tva").pans)
    tour = plan_pan_tour(pm, problem.grid, start, 20)
    targets = random_trajectories(problem.grid, 10, 50, pm.roi, seed=3)
    run = simulate(pm, start, 50, "patrol", targets=targets, tour=tour)
    np.testing.assert_array_equal(run.pans, run_tour(tour, 50))
    # A tour that holds the start is the static run.
    held = simulate(pm, start, 50, "patrol", targets=targets, tour=start[None, :])
    static = simulate(pm, start, 50, "static", targets=targets)
    np.testing.assert_array_equal(held.tva, static.tva)


def test_a_tour_that_jumps_is_refused(yard):
    problem, pm = yard
    with pytest.raises(ValueError, match="one pan step apart at most"):
        simulate(pm, np.zeros(2, int), 5, "patrol", tour=np.array([[0, 0], [3, 0]]))


def test_the_expected_time_to_acquire_of_targets_that_stand_still_by_hand(yard):
    # One camera, two pans: pan 0 sees the first 100 ROI cells, pan 1 the next 60, the rest none.
    # Standing targets on the first 100 are acquired at step 0, on the next 60 at step 1 (after
    # waiting one step), on the rest never (they never enter): mean 60 / 160 steps.
    problem, pm = yard
    masks = np.zeros((1, 2, len(pm.roi_cells)), dtype=bool)
    masks[0, 0, :100] = True
    masks[0, 1, 100:160] = True
    two = PanMasks(pm.pans[:2], masks, pm.roi_cells, pm.roi, pm.interval, pm.n_samples)
    still = TargetWalk(p_stand=1.0, p_turn=0.0)
    assert expected_time_to_acquire(two, problem.grid, np.array([[0], [1], [0]]), still) == pytest.approx(60 / 160)
    assert expected_time_to_acquire(two, problem.grid, np.array([[1], [1], [0]]), still) == pytest.approx(2 * 100 / 160)


def test_the_expected_time_to_acquire_is_the_simulated_mean_of_many_targets(yard):
    # The model is the walk itself: 4,000 seeded targets' mean lies within 3 standard errors of it.
    problem, pm = yard
    start = np.array(best_static(pm, "tva").pans)
    tour = plan_pan_tour(pm, problem.grid, start, 60)
    targets = random_trajectories(problem.grid, 4000, 300, pm.roi, seed=0)
    for run in (simulate(pm, start, 300, "hill-climb", targets=targets),
                simulate(pm, start, 300, "patrol", targets=targets, tour=tour)):
        t = run.acquisition.time_to_acquire
        expected = expected_time_to_acquire(pm, problem.grid, run.pans)
        assert abs(t.mean() - expected) < 3 * t.std() / np.sqrt(len(t))
