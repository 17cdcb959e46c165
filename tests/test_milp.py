"""The candidate set, its lossless reductions, and the ``milp`` / ``greedy`` controllers.

Truth comes from hand-worked instances and from brute-force enumeration of
every configuration of small random instances.
"""

import itertools
import math

import numpy as np
import pytest
import scipy.sparse as sp

from conftest import small_problem
from ptz3d.camera import PTZCamera
from ptz3d.control import candidates, options_for, solve
from ptz3d.control.candidates import build_candidates, candidate_poses, identical_rows, merge_samples
from ptz3d.control.milp import greedy_select, model_objective, reduce_problem, solve_milp

TOL = 1e-9


def _incidence(sets: list[set[int]], n_samples: int) -> sp.csr_matrix:
    rows = [sorted(s) for s in sets]
    dense = np.zeros((len(rows), n_samples))
    for r, cols in enumerate(rows):
        dense[r, cols] = 1.0
    return sp.csr_matrix(dense)


def _brute_force(incidence, camera, weights, lam) -> float:
    """Best F over every one-candidate-per-camera configuration."""
    per_camera = [np.flatnonzero(camera == i) for i in range(camera.max() + 1)]
    return max(model_objective(incidence, weights, np.array(c), lam) for c in itertools.product(*per_camera))


# --------------------------------------------------------------------------
# a hand-worked instance
# --------------------------------------------------------------------------
# Samples 0..6, sample 0 weighs 2, the others 1. Camera 0: A={0,1,2,3}, B={1}, C={6};
# camera 1: D={2,3,4,5,6}, E={4,5}, F={0}. F of every pair (coverage - lambda * excess):
#   lambda = 1: AD 8-2=6, AE 7, AF 5-2=3, BD 6, BE 3, BF 3, CD 5-1=4, CE 3, CF 3  -> AE = 7, no overlap
#   lambda = 0: AD 8 (overlap {2, 3}), AE 7, AF 5, BD 6, CD 5, ...               -> AD = 8
HAND_SETS = [{0, 1, 2, 3}, {1}, {6}, {2, 3, 4, 5, 6}, {4, 5}, {0}]
HAND_CAMERA = np.array([0, 0, 0, 1, 1, 1])
HAND_WEIGHTS = np.array([2.0, 1, 1, 1, 1, 1, 1])


@pytest.mark.parametrize("lam, chosen, value", [(1.0, [0, 4], 7.0), (0.0, [0, 3], 8.0)])
def test_milp_finds_the_hand_worked_optimum(lam, chosen, value):
    sol = solve_milp(_incidence(HAND_SETS, 7), HAND_CAMERA, HAND_WEIGHTS, overlap_weight=lam)
    assert sol.optimal
    assert list(sol.chosen) == chosen
    assert sol.objective == pytest.approx(value, abs=TOL)
    assert sol.gap == pytest.approx(0.0, abs=1e-6)
    assert sol.bound == pytest.approx(value, rel=1e-6)


def test_model_objective_of_the_hand_worked_pairs():
    a = _incidence(HAND_SETS, 7)
    assert model_objective(a, HAND_WEIGHTS, [0, 3], 1.0) == pytest.approx(6.0)
    assert model_objective(a, HAND_WEIGHTS, [0, 3], 0.0) == pytest.approx(8.0)
    assert model_objective(a, HAND_WEIGHTS, [0, 5], 1.0) == pytest.approx(3.0)
    assert model_objective(a, HAND_WEIGHTS, [0, 5], 2.5) == pytest.approx(5.0 - 2.5 * 2.0)


def test_greedy_on_the_hand_worked_instance():
    # A (gain 5) ties D (5) and wins on the lower number; then E gains 2, D only 3 - 2 = 1.
    sol = greedy_select(_incidence(HAND_SETS, 7), HAND_CAMERA, HAND_WEIGHTS, 1.0)
    assert list(sol.chosen) == [0, 4]
    assert list(sol.order) == [0, 1]
    np.testing.assert_allclose(sol.gains, [5.0, 2.0])
    assert sol.objective == pytest.approx(7.0)


# --------------------------------------------------------------------------
# random instances against brute force
# --------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_milp_matches_brute_force_and_greedy_keeps_its_guarantee(seed, lam):
    rng = np.random.default_rng(seed)
    n_cam, per_cam, n_samples = 3, 4, 15
    dense = rng.random((n_cam * per_cam, n_samples)) < 0.3
    dense[:, 0] = False                      # a sample nobody covers
    a = sp.csr_matrix(dense.astype(float))
    camera = np.repeat(np.arange(n_cam), per_cam)
    w = rng.uniform(0.5, 2.0, n_samples)
    best = _brute_force(a, camera, w, lam)
    sol = solve_milp(a, camera, w, overlap_weight=lam)
    assert sol.optimal
    assert sol.objective == pytest.approx(best, abs=1e-7)
    assert sol.bound >= sol.objective - TOL
    g = greedy_select(a, camera, w, lam)
    assert g.objective <= best + TOL
    assert sorted(g.order) == list(range(n_cam)) and np.all(camera[g.chosen] == np.arange(n_cam))
    if lam == 0.0:
        assert g.objective >= 0.5 * best - TOL          # 1/2-approximation on a partition matroid


def test_milp_with_one_camera_has_no_shared_classes():
    a = _incidence([{0, 1}, {1, 2, 3}], 4)
    sol = solve_milp(a, np.array([0, 0]), np.ones(4), overlap_weight=1.0)
    assert sol.optimal and list(sol.chosen) == [1] and sol.objective == pytest.approx(3.0)


# --------------------------------------------------------------------------
# the candidate set and its reductions
# --------------------------------------------------------------------------

def test_candidate_poses_follow_the_grid_and_skip_tilts_out_of_range():
    cam = PTZCamera("c", (0.0, 0.0, 10.0))
    poses = candidate_poses(cam)
    assert poses.shape == (24 * 9, 3)
    np.testing.assert_allclose(np.unique(np.degrees(poses[:, 1])), np.arange(10, 91, 10))
    limited = PTZCamera("c", (0.0, 0.0, 10.0), tilt_range=(math.radians(30), math.radians(90)))
    assert candidate_poses(limited).shape == (24 * 7, 3)
    assert candidate_poses(cam, 90.0, (45.0,), (1.0, 2.0, 50.0)).shape == (4 * 1 * 2, 3)  # zoom 50 > 20


def test_identical_rows_matches_a_dictionary():
    rng = np.random.default_rng(1)
    dense = rng.random((200, 6)) < 0.3                  # 64 possible rows: many repeats
    classes = identical_rows(sp.csr_matrix(dense.astype(float)))
    seen: dict[bytes, int] = {}
    for r, row in enumerate(dense):
        seen.setdefault(row.tobytes(), r)
    assert sorted(seen.values()) == list(classes.first)
    for r, row in enumerate(dense):
        assert (dense[classes.first[classes.label[r]]] == row).all()
    group = np.arange(200) % 2                           # rows of different groups never merge
    by_group = identical_rows(sp.csr_matrix(dense.astype(float)), group=group)
    assert np.all(group[by_group.first[by_group.label]] == group)


def test_identical_rows_stays_exact_when_hashes_collide(monkeypatch):
    # Every hash 0: rows with the same count collide, and the exact check must split them.
    monkeypatch.setattr(candidates, "_column_hashes", lambda rng, n: np.zeros(n, np.uint64))
    dense = np.array([[1, 0, 1], [0, 1, 1], [1, 0, 1], [1, 1, 0], [0, 0, 0]], dtype=float)
    classes = identical_rows(sp.csr_matrix(dense))
    for r, row in enumerate(dense):
        assert (dense[classes.first[classes.label[r]]] == row).all()
    assert classes.label[0] == classes.label[2]           # the first row of a group keeps its mates
    assert len(set(classes.label[[0, 1, 3]])) == 3


@pytest.fixture(scope="module")
def coarse_problem():
    """3 cameras over 20 m at interval 2: the default grid's MILP closes in well under a second."""
    return small_problem(cameras=3, size=20.0, interval=2.0)


def test_candidates_are_the_coverage_model(coarse_problem):
    p = coarse_problem
    cands = build_candidates(p)
    assert cands.n_poses == 3 * 216 and cands.n_cameras == 3
    assert np.all(np.diff(cands.camera) >= 0)
    assert cands.incidence.getnnz(axis=1).min() > 0     # empty candidates dropped
    rng = np.random.default_rng(0)
    for c in rng.choice(len(cands.camera), 5, replace=False):
        cam = cands.cameras((p.cameras[cands.camera[c]],), [c])[0]
        assert np.array_equal(p.coverage([cam]).indices[0], cands.incidence[c].indices)


@pytest.mark.parametrize("lam", [0.0, 1.0, 3.0])
def test_sample_merging_is_lossless(lam):
    p = small_problem(cameras=4, size=30.0, interval=1.0)
    cands = build_candidates(p, pan_step_deg=45.0, tilt_values_deg=(30.0, 60.0, 90.0))
    w = p.sample_weights()
    classes = merge_samples(cands.incidence, w)
    assert classes.incidence.shape[1] < p.grid.n_samples          # this coarse grid merges a lot
    assert classes.weights.sum() == pytest.approx(w[classes.of_sample >= 0].sum())
    rng = np.random.default_rng(2)
    for _ in range(20):
        chosen = np.array([rng.choice(np.flatnonzero(cands.camera == i)) for i in range(4)])
        raw = model_objective(cands.incidence, w, chosen, lam)
        assert model_objective(classes.incidence, classes.weights, chosen, lam) == pytest.approx(raw, abs=1e-12)


# --------------------------------------------------------------------------
# the controllers
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def coarse_results(coarse_problem):
    return {m: solve(coarse_problem, m) for m in ("initial", "greedy", "milp")}


def test_milp_beats_greedy_and_stays_below_its_bound(coarse_results):
    milp, greedy = coarse_results["milp"].extra, coarse_results["greedy"].extra
    assert milp["optimal"] and milp["solution"] == "milp"
    assert milp["objective"] >= greedy["objective"] - TOL
    assert milp["bound"] >= milp["objective"] - TOL
    assert milp["gap"] <= 1e-4 + TOL
    for key in ("candidates", "nonzeros", "sample_classes", "status"):
        assert key in milp


def test_controllers_improve_rho_over_the_start(coarse_results):
    start = coarse_results["initial"].evaluation.rho
    for method in ("greedy", "milp"):
        res = coarse_results[method]
        assert res.evaluation.rho > start + 0.1
        # Without targets, weights a1/N and excess >= overlap: F <= rho (module header of milp).
        assert res.extra["objective"] <= res.evaluation.rho + TOL
        assert len(res.cameras) == 3


def test_histories(coarse_results, coarse_problem):
    g, m = coarse_results["greedy"], coarse_results["milp"]
    assert [h["iteration"] for h in g.history] == [0, 1, 2, 3]
    assert g.history[-1]["objective"] == pytest.approx(g.evaluation.rho)
    assert g.history[-1]["model_objective"] == pytest.approx(g.extra["objective"])
    assert [h["iteration"] for h in m.history] == [0, 1]
    assert m.history[0]["objective"] == pytest.approx(coarse_results["initial"].evaluation.rho)
    assert m.history[-1]["objective"] == pytest.approx(m.evaluation.rho)


def test_pure_coverage_objective_is_the_true_coverage(coarse_problem):
    # lambda = 0 on a scene without targets: F = sum of a1/N over covered samples = coverage.
    for method in ("greedy", "milp"):
        res = solve(coarse_problem, method, overlap_weight=0.0)
        assert res.extra["objective"] == pytest.approx(res.evaluation.coverage, abs=1e-12)


def test_same_options_give_the_same_cameras(coarse_problem, coarse_results):
    for method in ("greedy", "milp"):
        again = solve(coarse_problem, method)
        assert again.cameras == coarse_results[method].cameras


def test_time_limit_returns_a_valid_result():
    p = small_problem(cameras=20, size=100.0, interval=2.0)
    res = solve(p, "milp", time_limit=0.5)
    ex = res.extra
    assert len(res.cameras) == 20
    assert isinstance(ex["optimal"], bool)
    assert ex["time_limit_hit"] or ex["optimal"]
    assert math.isfinite(ex["bound"]) and ex["bound"] >= ex["objective"] - TOL
    assert ex["objective"] >= ex["greedy_objective"] - TOL        # never worse than greedy
    assert ex["solution"] in ("milp", "greedy")
    assert 0.0 <= res.evaluation.coverage <= 1.0


@pytest.mark.parametrize("bad", [
    {"overlap_weight": -1.0}, {"time_limit": 0.0}, {"mip_rel_gap": -1e-3},
    {"pan_step_deg": 0.0}, {"tilt_values_deg": ()}, {"zooms": (0.0,)},
])
def test_invalid_options_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        options_for("milp", **bad)


def test_options_accept_lists():
    opts = options_for("greedy", tilt_values_deg=[30, 60], zooms=[1])
    assert opts.tilt_values_deg == (30.0, 60.0) and opts.zooms == (1.0,)


def test_reduce_problem_reports_sizes(coarse_problem):
    _, classes, sizes = reduce_problem(coarse_problem, options_for("milp"))
    assert sizes["sample_classes"] == classes.incidence.shape[1] <= sizes["samples_coverable"] <= coarse_problem.grid.n_samples
    assert sizes["nonzeros"] <= sizes["nonzeros_raw"] and sizes["candidates"] <= sizes["poses"]
