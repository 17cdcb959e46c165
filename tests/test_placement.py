"""Placement (``ptz3d plan``): the exact MILP on a hand-solved case, the heuristic against it, the goals' refusals.

The hand-solved case: a flat strip 7 m x 40 m sampled every metre (7 x 40 =
280 samples), and four mounts on its centre line (x = 3.5) with one nadir
pose each (pan 0, tilt 90). At pan 0 the image's width lies along y, so a
default camera (hfov 60 at zoom 1, 4:3) at height h covers |y - y0| <= h
tan 30 and |x - x0| <= h tan 30 * 3/4. Heights 10 / tan 30 (17.32 m) and
5 / tan 30 (8.66 m) give half-lengths 10 m and 5 m along y, and 7.5 m and
3.75 m along x (the whole strip's width, 7 columns):

    A at y = 10, 17.32 m: y in [0, 20], 140 samples, cost 2 + 1
    B at y = 25,  8.66 m: y in [20, 30], 70 samples, cost 1 + 1
    C at y = 35,  8.66 m: y in [30, 40], 70 samples, cost 1 + 1
    D at y = 30, 17.32 m: y in [20, 40], 140 samples, cost 2 + 1

(no sample centre lies on a border: they are at half metres). So the best
one camera scores 1/2 (A or D), the best two 1 (A and D, the only pair that
sees everything), the fewest for score 1 are two, and within a cost of 5
the best is A with B or C: 3/4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from ptz3d import placement as P
from ptz3d.errors import UsageError
from ptz3d.mounts import mount_positions
from ptz3d.scene import Building, CameraModel, Mount, Scene
from ptz3d.site import Site

TALL = 10.0 / math.tan(math.radians(30.0))
LOW = 5.0 / math.tan(math.radians(30.0))
NADIR = P.PlanOptions(pan_step_deg=360.0, tilt_values_deg=(90.0,), zooms=(1.0,), refine=False)


@pytest.fixture(scope="module")
def strip():
    site = Site.from_scene(Scene("strip", (7.0, 40.0), 1.0))
    mounts = [Mount("A", position=(3.5, 10.0, TALL), cost=2.0), Mount("B", position=(3.5, 25.0, LOW)),
              Mount("C", position=(3.5, 35.0, LOW)), Mount("D", position=(3.5, 30.0, TALL), cost=2.0)]
    _, cands = P.make_candidates(mounts, mount_positions(mounts, site.grid), ())
    prepared = P.prepare(site, cands, NADIR)
    mount = np.array([c.mount for c in cands])
    cost = np.array([c.cost for c in cands])
    return site, cands, prepared, mount, cost


def names(cands, prepared, rows):
    return sorted(cands[prepared[1].set.camera[r]].camera.name for r in rows)


def test_the_strips_footprints_are_the_hand_counted_ones(strip):
    site, cands, prepared, _, _ = strip
    a = prepared[1].set.incidence
    assert site.grid.n_samples == 280
    assert [int(a[r].nnz) for r in range(a.shape[0])] == [140, 70, 70, 140]
    assert [c.cost for c in cands] == [3.0, 2.0, 2.0, 3.0]


@pytest.mark.parametrize("goal, score, chosen", [
    (P.Goal(cameras=1), 0.5, None),
    (P.Goal(cameras=2), 1.0, ["A", "D"]),
    (P.Goal(budget=5.0), 0.75, None),
    (P.Goal(budget=4.0), 0.5, None),
])
def test_exact_plan_matches_the_hand_solution(strip, goal, score, chosen):
    site, cands, prepared, mount, cost = strip
    exact = P.exact_plan(prepared[0], prepared[1], mount, cost, goal)
    assert exact.optimal
    assert exact.score == pytest.approx(score, abs=1e-9)
    if chosen is not None:
        assert names(cands, prepared, exact.rows) == chosen
    if goal.kind == "budget":
        assert sum(cost[prepared[1].set.camera[r]] for r in exact.rows) <= goal.budget


def test_exact_fewest_cameras_for_full_coverage_is_the_pair_a_d(strip):
    site, cands, prepared, mount, cost = strip
    exact = P.exact_fewest(prepared[0], prepared[1], mount, cost, 1.0, start=4)
    assert exact.optimal and exact.cameras == 2
    assert names(cands, prepared, exact.rows) == ["A", "D"]


def test_plan_finds_the_optimum_on_the_strip(strip):
    site, cands, prepared, _, _ = strip
    plan = P.plan(site, cands, P.Goal(score=1.0), NADIR, prepared=prepared)
    assert sorted(c.name for c in plan.cameras) == ["A", "D"]
    assert plan.score == pytest.approx(1.0)
    best = P.plan(site, cands, P.Goal(cameras=1), NADIR, prepared=prepared)
    assert best.score == pytest.approx(0.5)
    # The curve: 1/2 with one camera, everything with two; the ceiling is everything.
    assert [p["score"] for p in plan.curve][:2] == pytest.approx([0.5, 1.0])
    assert plan.ceiling == pytest.approx(1.0)


def test_a_budget_plan_stays_within_it(strip):
    site, cands, prepared, _, _ = strip
    plan = P.plan(site, cands, P.Goal(budget=5.0), NADIR, prepared=prepared)
    assert plan.cost <= 5.0
    assert plan.score == pytest.approx(0.75)


@pytest.mark.parametrize("goal, text", [
    (P.Goal(cameras=5), "above the 4 candidate mounts"),
    (P.Goal(budget=1.5), "below the cheapest camera (2"),
])
def test_goals_no_choice_can_meet_are_refused(strip, goal, text):
    site, cands, prepared, _, _ = strip
    with pytest.raises(UsageError, match=text.replace("(", r"\(")):
        P.plan(site, cands, goal, NADIR, prepared=prepared)


def test_a_score_above_the_ceiling_names_the_ceiling():
    # One mount sees half the strip at most: its ceiling is 1/2 (every pose of the grid at once).
    site = Site.from_scene(Scene("strip", (7.0, 40.0), 1.0))
    mounts = [Mount("A", position=(3.5, 10.0, TALL))]
    _, cands = P.make_candidates(mounts, mount_positions(mounts, site.grid), ())
    with pytest.raises(UsageError, match=r"above what every candidate together reaches \(0\.5000"):
        P.plan(site, cands, P.Goal(score=0.9), NADIR)


def test_models_multiply_the_candidates_and_a_mount_takes_one():
    site = Site.from_scene(Scene("flat", (40.0, 40.0), 2.0))
    wide = CameraModel("wide", math.radians(90.0), (1280, 960), (1.0, 1.0), (0.0, math.radians(90.0)), cost=1.0)
    tele = CameraModel("tele", math.radians(30.0), (1920, 1080), (1.0, 10.0), (0.0, math.radians(90.0)), cost=3.0)
    mounts = [Mount("M1", ground=(10.0, 10.0), height=8.0), Mount("M2", ground=(30.0, 30.0), height=8.0, models=("tele",))]
    all_mounts, cands = P.make_candidates(mounts, mount_positions(mounts, site.grid), (wide, tele))
    assert [(c.camera.name, c.model, c.cost) for c in cands] == [("M1", "wide", 2.0), ("M1", "tele", 4.0), ("M2", "tele", 4.0)]
    assert cands[0].camera.hfov == pytest.approx(math.radians(90.0)) and cands[0].camera.model == "wide"
    plan = P.plan(site, cands, P.Goal(cameras=2), P.PlanOptions(pan_step_deg=45.0, tilt_values_deg=(30.0, 60.0, 90.0)))
    assert sorted(c.name for c in plan.cameras) == ["M1", "M2"]      # one camera per mount


def test_plan_never_needs_more_cameras_than_the_set_cover_baseline():
    # Seeded random poles round one building; the heuristic starts from greedy and only improves it.
    scene = Scene("t", (60.0, 40.0), 1.0, buildings=(Building((20.0, 10.0), (10.0, 10.0, 12.0)),))
    site = Site.from_scene(scene)
    rng = np.random.default_rng(0)
    mounts = []
    while len(mounts) < 10:
        x, y = rng.uniform(0, 60), rng.uniform(0, 40)
        if not (20 <= x <= 30 and 10 <= y <= 20):
            mounts.append(Mount(f"M{len(mounts)}", ground=(x, y), height=6.0))
    _, cands = P.make_candidates(mounts, mount_positions(mounts, site.grid), ())
    options = P.PlanOptions(pan_step_deg=30.0)
    prepared = P.prepare(site, cands, options)
    for score in (0.6, 0.85):
        plan = P.plan(site, cands, P.Goal(score=score), options, prepared=prepared)
        base = P.set_cover_greedy(site, cands, P.Goal(score=score), options, prepared=prepared)
        assert plan.score >= score - P.SCORE_TOL
        assert base.score >= score - P.SCORE_TOL
        assert len(plan.cameras) <= len(base.cameras)


def test_knee_of_a_curve():
    # Scores rise fast to 3 cameras, then flatten: the knee is 3.
    assert P.knee_of([1, 2, 3, 4, 5, 6], [0.3, 0.6, 0.9, 0.92, 0.93, 0.94]) == 3
    assert P.knee_of([1, 2], [0.1, 0.2]) is None


def test_row_gains_kept_by_re_scoring_the_rows_near_each_move_are_exact():
    # Ten seeded poles on an open 80 m yard: the kept gains after moves equal a full re-scoring.
    site = Site.from_scene(Scene("yard", (80.0, 60.0), 2.0))
    rng = np.random.default_rng(3)
    mounts = [Mount(f"M{i}", ground=(float(x), float(y)), height=6.0)
              for i, (x, y) in enumerate(rng.uniform((0, 0), (80, 60), size=(10, 2)))]
    _, cands = P.make_candidates(mounts, mount_positions(mounts, site.grid), ())
    options = P.PlanOptions(pan_step_deg=45.0, tilt_values_deg=(10.0, 30.0, 60.0), zooms=(1.0, 2.0))
    problem, lc = P.prepare(site, cands, options)
    choice = P.Choice(problem, lc, np.arange(len(cands)), np.ones(len(cands)), 0.0)
    kept = P.RowGains(choice)
    kept.now()                                        # every row scored once; the moves below re-score near ones
    for r in rng.choice(lc.set.incidence.shape[0], 12, replace=False):
        if not choice.mount_used[choice.row_mount[r]]:
            choice.add(int(r))
            kept.moved([int(r)])
    assert kept._linear()
    full = choice.state.row_gains(lc, 0, lc.set.incidence.shape[0])
    np.testing.assert_allclose(kept.now(), full, rtol=0, atol=1e-12)
    out = choice.remove(choice.order[0])
    np.testing.assert_allclose(kept.now([out]), choice.state.row_gains(lc, 0, lc.set.incidence.shape[0]), rtol=0, atol=1e-12)


def test_a_score_below_the_ceiling_that_one_camera_a_mount_cannot_reach_is_refused():
    # One pole in the middle of a 40 m yard: its poses together see the whole yard round it (the
    # ceiling), but its one camera sees a 60 degree sector at a time.
    site = Site.from_scene(Scene("yard", (40.0, 40.0), 2.0))
    mounts = [Mount("P", ground=(20.0, 20.0), height=6.0)]
    _, cands = P.make_candidates(mounts, mount_positions(mounts, site.grid), ())
    options = P.PlanOptions(pan_step_deg=30.0, tilt_values_deg=(20.0, 40.0, 60.0), zooms=(1.0,))
    prepared = P.prepare(site, cands, options)
    assert P.ceiling_score(*prepared) > 0.9
    with pytest.raises(UsageError, match=r"--score 0.9 is not reached: the best plan found, 1 camera on 1 mount, scores 0\."):
        P.plan(site, cands, P.Goal(score=0.9), options, prepared=prepared)


def test_a_zone_narrower_than_the_coarser_step_is_grown_to_its_nearest_open_sample(monkeypatch):
    # A 40 m yard at 1 m with a pole in its middle. A strip 0.8 m wide, x in [10.1, 10.9], holds the 1 m
    # grid's centres at x = 10.5 but none of a 2 m grid's (x = 9, 11). For the choice on the 2 m grid it
    # is grown by 0.1 m (the distance to x = 11) and 1 % of the step, so it holds the 2 m column at x = 11
    # (18 centres, y = 3 ... 37) and not the one at x = 9 (1.1 m away). A 4 m wide strip, x in [10, 14],
    # already holds the columns x = 11 and 13 and stays as it is.
    from ptz3d import defaults
    from ptz3d.control.base import Problem
    from ptz3d.scene import Requirement

    monkeypatch.setattr(defaults, "PLAN_MAX_NONZEROS", 0)
    pole = (Mount("P", ground=(20.0, 20.0), height=6.0),)
    for x0, x1, grown in ((10.1, 10.9, True), (10.0, 14.0, False)):
        zone = Requirement("strip", 62.5, level="observe", polygon=((x0, 2.0), (x1, 2.0), (x1, 38.0), (x0, 38.0)))
        site = Site.from_scene(Scene("yard", (40.0, 40.0), 1.0, requirements=(zone,), mounts=pole))
        (planned,) = P.grown_zones(site.at_interval(2.0))
        assert (planned != zone) == grown
        if grown:
            assert shapely.Polygon(planned.polygon).bounds == pytest.approx((9.98, 1.88, 11.02, 38.12), abs=1e-3)
        _, candidates = P.plan_candidates(site, "scene")
        interval, _ = P.planning_interval(site, candidates, P.PlanOptions())
        assert interval > 1.0
        coarse = P.planning_site(site, 2.0, candidates)
        assert coarse.scene.interval == 2.0
        samples = coarse.grid.points[Problem(coarse).requirements.samples[0]]
        assert sorted(set(samples[:, 0])) == ([11.0] if grown else [11.0, 13.0])
        assert len(samples) == 18 * (1 if grown else 2)


def test_the_choice_stays_on_a_grid_where_a_zone_has_no_open_sample_within_a_cell(monkeypatch):
    # A 5 m courtyard, x and y in [18, 23], closed by four 9 m blocks that cover [2, 38]^2 around it,
    # with a 0.8 m zone in it, x and y in [20.1, 20.9]. At 2 m the nearest open centre, (21, 21), is
    # 0.1 m away and the zone grows to hold it. At 16 m the centres within a cell of the zone are
    # (8 | 24, 8 | 24), all under the blocks: the zone cannot be kept, and the choice stays at 8 m at most
    # (PLAN_MAX_COARSENING = 3 doublings, each checked).
    from ptz3d import defaults
    from ptz3d.scene import Requirement

    monkeypatch.setattr(defaults, "PLAN_MAX_NONZEROS", 0)
    zone = Requirement("spot", 62.5, level="observe", polygon=((20.1, 20.1), (20.9, 20.1), (20.9, 20.9), (20.1, 20.9)))
    blocks = (Building((2.0, 2.0), (36.0, 16.0, 9.0)), Building((2.0, 23.0), (36.0, 15.0, 9.0)),
              Building((2.0, 18.0), (16.0, 5.0, 9.0)), Building((23.0, 18.0), (15.0, 5.0, 9.0)))
    site = Site.from_scene(Scene("court", (40.0, 40.0), 1.0, buildings=blocks, requirements=(zone,),
                                 mounts=(Mount("P", ground=(22.0, 19.0), height=6.0),)))
    (planned,) = P.grown_zones(site.at_interval(2.0))
    assert shapely.intersects_xy(shapely.Polygon(planned.polygon), 21.0, 21.0)
    assert P.grown_zones(site.at_interval(16.0)) is None
    _, candidates = P.plan_candidates(site, "scene")
    assert P.planning_interval(site, candidates, P.PlanOptions())[0] == 8.0
    with pytest.raises(UsageError, match="no open ground within 16 m of it on a 16 m grid"):
        P.planning_site(site, 16.0, candidates)
