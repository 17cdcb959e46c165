"""Each camera's candidate grid on demand: the samples of every pose, gains as a sparse product, a budget, greedy."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import small_problem
from ptz3d.control import solve
from ptz3d.control.candidate_store import CandidateStore, store_budget, store_estimate, store_greedy
from ptz3d.control.candidates import CandidateOptions, build_candidates, candidate_poses
from ptz3d.control.milp import greedy_select
from ptz3d.coverage import covered_by_camera
from ptz3d.errors import BudgetError


@pytest.fixture(scope="module")
def problem():
    return small_problem("buildings", cameras=5)


def test_each_candidate_covers_what_the_camera_at_that_pose_covers(problem):
    store = CandidateStore(problem, CandidateOptions(), 1 << 30)
    cam = problem.cameras[2]
    cc = store[2]
    assert cc.tried == len(candidate_poses(cam))
    seen = set()
    for c in range(len(cc)):
        fp = cc.footprint(c)
        ref = covered_by_camera(cam.with_ptz(*cc.poses[c]), problem.grid, problem.visibility, cull=False)
        assert np.array_equal(fp, ref) and len(fp) > 0
        seen.add(fp.tobytes())
    assert len(seen) == len(cc)                         # no two candidates cover the same samples
    # The store's candidates are the ones milp and greedy build, camera by camera, in order.
    full = build_candidates(problem)
    rows = np.flatnonzero(full.camera == 2)
    assert np.array_equal(full.poses[rows], cc.poses)


def test_gains_are_the_sparse_row_sums(problem):
    store = CandidateStore(problem, CandidateOptions(), 1 << 30)
    cc = store[0]
    value = np.random.default_rng(0).normal(size=len(cc.domain))
    by_hand = [value[np.searchsorted(cc.domain, cc.footprint(c))].sum() for c in range(len(cc))]
    np.testing.assert_allclose(cc.row_gains(value), by_hand, rtol=1e-12)


def test_past_its_budget_the_store_drops_the_oldest_and_builds_it_again(problem):
    store = CandidateStore(problem, CandidateOptions(), budget_bytes=1)   # one camera's grid at a time
    first = store[0].footprint(3)
    store[1]
    assert store.builds == 2 and store.bytes == store[1].nbytes
    assert np.array_equal(store[0].footprint(3), first) and store.builds == 3


def test_lazy_greedy_picks_what_greedy_over_the_whole_incidence_picks(problem):
    # Weights without ties: every pick is decided by the gains alone.
    weights = np.random.default_rng(5).uniform(0.5, 1.5, problem.grid.n_samples)
    store = CandidateStore(problem, CandidateOptions(), 1 << 30)
    chosen = store_greedy(store, weights, 0.5)
    full = build_candidates(problem)
    reference = greedy_select(full.incidence, full.camera, weights, 0.5).chosen
    first = np.searchsorted(full.camera, np.arange(len(problem.cameras)))
    assert chosen.tolist() == (reference - first).tolist()


def test_the_estimate_bounds_the_grids_and_a_budget_too_small_is_refused_before_building(problem):
    need, largest = store_estimate(problem, CandidateOptions())
    store = CandidateStore(problem, CandidateOptions(), 1 << 30)
    store.build_all()
    # Flat-ground footprints hold at least the samples the mesh lets a pose see.
    assert store.bytes <= need and largest * len(problem.cameras) >= need
    with pytest.raises(BudgetError, match="one camera's candidate grid"):
        store_budget(problem, CandidateOptions(), budget_bytes=1 << 20)


def test_held_cameras_keep_their_pose_and_the_others_move():
    problem = small_problem("buildings", cameras=6)
    held = tuple(c.name for c in problem.cameras[:2])
    result = solve(problem, "local-search", iterations=20, hold=held)
    for before, after in zip(problem.cameras, result.cameras):
        same = (before.pan, before.tilt, before.zoom) == (after.pan, after.tilt, after.zoom)
        assert same == (before.name in held)


def test_a_solve_whose_grids_cannot_fit_beside_the_site_is_refused_in_one_line(tmp_path, capsys):
    from conftest import assert_bad_input, run_main
    from ptz3d.files.scene_writer import write_scene
    from ptz3d.site import estimate_bytes

    problem = small_problem("empty", cameras=3)
    path = write_scene(problem.site.scene, tmp_path / "s.toml")
    _, largest = store_estimate(problem, CandidateOptions())
    budget = estimate_bytes(problem.site.scene) + largest          # the site fits; half the rest is below one grid
    rc, _, err = run_main(capsys, "--max-memory", str(budget), "solve", path, "-o", tmp_path / "out")
    assert_bad_input(rc, err, "local-search", "one camera's candidate grid", "--max-memory")
    assert not (tmp_path / "out").exists()
