"""The pedestrian stage's group cover (ptz3d.control.groups) and its use in pq-vpf."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, solve
from ptz3d.control.groups import followers, greedy_cover, group_anchors
from ptz3d.experiments.pedestrian_scenes import crowd_scene
from ptz3d.scene import Pedestrian, Scene

NONE = -1


def pair_scene() -> Scene:
    """Two cameras 30 m apart, both looking north, away from two pedestrians 3 m apart to the south."""
    cams = (PTZCamera("C1", (5.0, 20.0, 10.0)).aimed_at(np.array([5.0, 35.0, 0.0])),
            PTZCamera("C2", (35.0, 20.0, 10.0)).aimed_at(np.array([35.0, 35.0, 0.0])))
    peds = (Pedestrian("P1", (18.5, 8.0)), Pedestrian("P2", (21.5, 8.0)))
    return Scene("pair", (40.0, 40.0), 1.0, pedestrians=peds, cameras=cams)


def test_one_camera_holds_two_close_pedestrians_and_the_other_stays_on_the_scene():
    problem = Problem.from_scene(pair_scene())
    assert not problem.pedestrian_views(problem.cameras).seen.any()   # nobody sees them at first
    scene_only = solve(problem, "pq-vpf", init="current", iterations=0)
    grouped = solve(problem, "pq-vpf", init="current", iterations=0, pedestrian_iterations=1)
    cams = {f.camera for f in grouped.following}
    assert len(cams) == 1 and None not in cams   # one camera follows both
    assert all(f.qp > 0.6 for f in grouped.following)   # and sees both well
    moved = [a != b for a, b in zip(grouped.cameras, scene_only.cameras)]
    assert moved.count(True) == 1   # the other camera keeps the scene stage's pose
    # With views of one pedestrian each (radius 0 only) a wide view covers both, but neither well.
    alone = solve(problem, "pq-vpf", init="current", iterations=0, pedestrian_iterations=1, group_radii=(0.0,))
    assert len({f.camera for f in alone.following}) == 1 and all(0.0 < f.qp <= 0.6 for f in alone.following)


def _value(rows_seen: np.ndarray, rows_q: np.ndarray, eps_p: float) -> tuple[int, int]:
    """(pedestrians seen, pedestrians seen at Q_p > eps_p) of a configuration."""
    seen = rows_seen.any(axis=0)
    good = (np.where(rows_seen, rows_q, 0.0) > eps_p).any(axis=0)
    return int(seen.sum()), int(good.sum())


def _instance(seed: int, n_cam: int = 3, n_ped: int = 6, per: int = 3):
    rng = np.random.default_rng(seed)
    owner = np.repeat(np.arange(n_cam), per)
    seen = rng.random((len(owner), n_ped)) < 0.35
    quality = rng.random((len(owner), n_ped))
    return owner, seen, quality


def _configuration(choice, owner, seen, quality, n_ped):
    rows = [seen[c] if c >= 0 else np.zeros(n_ped, dtype=bool) for c in choice]
    qs = [quality[c] if c >= 0 else np.zeros(n_ped) for c in choice]
    return np.array(rows), np.array(qs)


def _brute_force(owner, seen, quality, n_cam, n_ped, eps_p):
    options = [[NONE] + list(np.flatnonzero(owner == i)) for i in range(n_cam)]
    return max(_value(*_configuration(c, owner, seen, quality, n_ped), eps_p) for c in itertools.product(*options))


def test_greedy_cover_matches_brute_force_on_a_tiny_instance():
    n_cam, n_ped, eps_p = 3, 6, 0.6
    owner, seen, quality = _instance(seed=2)
    nobody = np.zeros((n_cam, n_ped), dtype=bool)
    choice = greedy_cover(nobody, np.zeros((n_cam, n_ped)), owner, seen, quality, seen, np.full(n_ped, NONE), eps_p)
    got = _value(*_configuration(choice, owner, seen, quality, n_ped), eps_p)
    assert got == _brute_force(owner, seen, quality, n_cam, n_ped, eps_p) == (6, 4)
    assert all(owner[c] == i for i, c in enumerate(choice) if c >= 0)   # one view per camera, its own


def test_greedy_cover_sees_at_least_half_of_the_optimum():
    # Greedy maximum coverage under one view per camera (a partition matroid) is a 1/2-approximation.
    n_cam, n_ped, eps_p = 3, 6, 0.6
    nobody = np.zeros((n_cam, n_ped), dtype=bool)
    optimal = 0
    for seed in range(30):
        owner, seen, quality = _instance(seed)
        choice = greedy_cover(nobody, np.zeros((n_cam, n_ped)), owner, seen, quality, seen, np.full(n_ped, NONE), eps_p)
        got = _value(*_configuration(choice, owner, seen, quality, n_ped), eps_p)[0]
        best = _brute_force(owner, seen, quality, n_cam, n_ped, eps_p)[0]
        assert 2 * got >= best
        optimal += got == best
    assert optimal >= 26   # measured: optimal on 27 of these 30 seeds


def test_a_camera_that_sees_nobody_stays_on_the_scene_for_quality_alone():
    # Camera 0 sees P1 badly; camera 1 sees nobody. Either could see P1 well: only camera 0 may move for it.
    stay_seen = np.array([[True], [False]])
    stay_q = np.array([[0.4], [0.0]])
    owner = np.array([0, 1])
    seen = np.array([[True], [True]])
    quality = np.array([[0.9], [0.95]])
    choice = greedy_cover(stay_seen, stay_q, owner, seen, quality, seen, np.array([NONE]), 0.6)
    assert choice.tolist() == [0, NONE]
    # A camera whose pedestrian is already well seen has nothing to gain: it stays put (Algorithm 2).
    choice = greedy_cover(stay_seen, np.array([[0.7], [0.0]]), owner, seen, quality, seen, np.array([NONE]), 0.6)
    assert choice.tolist() == [NONE, NONE]


def test_the_scene_share_decides_a_move_for_quality():
    stay_seen = np.array([[True, True]])
    stay_q = np.array([[0.4, 0.4]])
    owner, seen, quality = np.array([0]), np.array([[True, True]]), np.array([[0.9, 0.4]])
    args = (stay_seen, stay_q, owner, seen, quality, seen, np.array([NONE, NONE]), 0.6)
    # One of two pedestrians well seen is worth half the ground samples.
    assert greedy_cover(*args, [np.arange(10)], [np.arange(2)], 20).tolist() == [0]      # loses 8/20 < 1/2
    assert greedy_cover(*args, [np.arange(14)], [np.arange(2)], 20).tolist() == [NONE]   # loses 12/20 > 1/2
    assert greedy_cover(*args).tolist() == [0]   # without samples, the pedestrians alone decide


def test_a_pedestrian_keeps_its_previous_camera():
    # P1 followed by camera 1, which no longer sees it; camera 0 sees it well already. Camera 1 re-aims.
    stay_seen = np.array([[True], [False]])
    stay_q = np.array([[0.9], [0.0]])
    owner, seen, quality = np.array([0, 1]), np.array([[True], [True]]), np.array([[0.95], [0.8]])
    choice = greedy_cover(stay_seen, stay_q, owner, seen, quality, seen, np.array([1]), 0.6)
    assert choice.tolist() == [NONE, 1]
    members = np.array([[False], [True]])
    assert followers(np.array([[True], [True]]), np.array([[0.9], [0.8]]), np.array([1]), members).tolist() == [1]


def test_followers_keep_the_previous_camera_then_the_group_then_the_best():
    seen = np.array([[True, True, False], [True, True, False]])
    quality = np.array([[0.9, 0.3, 0.0], [0.5, 0.8, 0.0]])
    members = np.array([[False, False, False], [True, False, False]])
    previous = np.array([0, NONE, 1])
    # P1 keeps camera 0 (it sees it), P2 goes to its best camera, P3 is seen by none.
    assert followers(seen, quality, previous, members).tolist() == [0, 1, NONE]
    # Without a previous camera, P1 goes to the camera whose group it belongs to, not the best one.
    assert followers(seen, quality, np.full(3, NONE), members).tolist() == [1, 1, NONE]


def test_group_anchors_groups_the_pedestrians_near_each_anchor_once():
    ped_xy = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 0.0]])
    cam_xy = np.array([[0.0, -10.0]])
    reach = np.ones((1, 3), dtype=bool)
    nobody = np.zeros((1, 3), dtype=bool)
    g = group_anchors(ped_xy, cam_xy, reach, nobody, np.full(3, NONE), (0.0, 2.0), per_anchor=1)
    groups = {tuple(np.flatnonzero(m)) for m in g.members}
    assert groups == {(0,), (1,), (2,), (0, 1)}
    assert len(g.members) == len(groups)   # each once
    np.testing.assert_allclose(g.aims[[tuple(np.flatnonzero(m)) for m in g.members].index((0, 1))], [0.5, 0.0])
    # Unreachable pedestrians are never members.
    reach[0, 1] = False
    g = group_anchors(ped_xy, cam_xy, reach, nobody, np.full(3, NONE), (0.0, 2.0), per_anchor=1)
    assert not g.members[:, 1].any()
    # A camera that sees 0 and 1 now proposes only groups that cover more or hold both.
    seen = np.array([[True, True, False]])
    g = group_anchors(ped_xy, cam_xy, np.ones((1, 3), dtype=bool), seen, np.full(3, NONE), (0.0, 2.0), per_anchor=1)
    assert {tuple(np.flatnonzero(m)) for m in g.members} == {(2,), (0, 1)}


def test_greedy_cover_is_deterministic_and_leaves_empty_problems_alone():
    owner, seen, quality = _instance(seed=5)
    nobody = np.zeros((3, 6), dtype=bool)
    a = greedy_cover(nobody, np.zeros((3, 6)), owner, seen, quality, seen, np.full(6, NONE), 0.6)
    b = greedy_cover(nobody, np.zeros((3, 6)), owner, seen, quality, seen, np.full(6, NONE), 0.6)
    assert a.tolist() == b.tolist()
    empty = greedy_cover(nobody, np.zeros((3, 6)), np.zeros(0, dtype=int), np.zeros((0, 6), dtype=bool),
                         np.zeros((0, 6)), np.zeros((0, 6), dtype=bool), np.full(6, NONE), 0.6)
    assert empty.tolist() == [NONE] * 3


@pytest.mark.parametrize("n", [20])
def test_crowd_stage_is_deterministic_and_covers_the_crowd(n):
    scene = crowd_scene(n, seed=1)
    runs = [solve(Problem.from_scene(scene), "pq-vpf", iterations=10, pedestrian_iterations=10, seed=1, init="camera")
            for _ in range(2)]
    assert runs[0].cameras == runs[1].cameras and runs[0].following == runs[1].following
    problem = Problem.from_scene(scene)
    reachable = problem.pedestrian_reachable(runs[0].cameras).any(axis=0)
    seen = problem.pedestrian_views(runs[0].cameras).seen.any(axis=0)
    assert seen[reachable].all()   # every pedestrian some camera can see is seen
    stages = [h for h in runs[0].history if h.get("stage") == "pedestrians"]
    assert 1 <= len(stages) <= 2
