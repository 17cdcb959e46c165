"""Preset tours: timing by hand, the cycle's score on a mirrored strip, the revisit gaps, the design's guarantees."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.errors import UsageError
from ptz3d.patrol import PatrolOptions, Stop, Tour, check_cycle, cycle_score, design_tours, events
from ptz3d.patrol.score import _cyclic_gaps
from ptz3d.scene import Scene
from ptz3d.site import Site

R = math.radians


def test_a_tour_times_its_dwells_and_moves():
    cam = PTZCamera("C", (0.0, 0.0, 10.0))                     # 120 deg/s pan
    tour = Tour(cam, (Stop(0.0, R(30), 1.0, 10.0), Stop(R(90), R(30), 1.0, 20.0)))
    assert tour.moves_s() == pytest.approx([0.75, 0.75])       # 90 degrees each way
    assert np.ravel(tour.windows()) == pytest.approx([0.0, 10.0, 10.75, 30.75])
    assert tour.length_s() == pytest.approx(31.5)
    assert [(round(t, 9), i, j) for t, i, j in events([tour], 31.5)] == [(0.0, 0, 0), (10.0, 0, None), (10.75, 0, 1),
                                                                          (30.75, 0, None)]


def test_cyclic_gaps_by_hand():
    # A 60 s cycle. Id 0 seen [0, 10) and [30, 40): gaps 20 and 20. Id 1 seen [5, 65): all the time.
    # Id 2 seen [50, 70), so [50, 60) and [0, 10): unseen 10..50, 40 s. Id 3 never seen.
    gaps = _cyclic_gaps(np.array([0, 0, 1, 2]), np.array([0.0, 30.0, 5.0, 50.0]), np.array([10.0, 40.0, 65.0, 70.0]),
                        4, 60.0)
    assert gaps[:3] == pytest.approx([20.0, 0.0, 40.0])
    assert gaps[3] == math.inf


@pytest.fixture(scope="module")
def strip():
    # A 7 m x 80 m strip and one camera in its middle, 8 m up: looking north (pan 90) and south (pan 270),
    # 25 degrees down, it sees mirrored footprints.
    site = Site.from_scene(Scene("strip", (7.0, 80.0), 1.0))
    cam = PTZCamera("C", (3.5, 40.0, 8.0), pan=R(90), tilt=R(25))
    return site, cam


def test_the_score_of_a_two_stop_tour_is_its_time_shares(strip):
    site, cam = strip
    problem = Problem(site, (cam,))
    north, south = (problem.coverage([cam.with_ptz(pan=R(p))]).counts > 0 for p in (90, 270))
    assert not (north & south).any() and north.sum() > 50
    # North 20 s, the 180 degree move 1.5 s, south 37 s, back 1.5 s: a 60 s cycle.
    tour = Tour(cam, (Stop(R(90), R(25), 1.0, 20.0), Stop(R(270), R(25), 1.0, 37.0)))
    assert tour.length_s() == pytest.approx(60.0)
    score = cycle_score(problem, [tour], 60.0)
    n = site.grid.n_samples
    expected = (20.0 * north.sum() + 37.0 * south.sum()) / (60.0 * n)
    (implicit,) = score.requirements
    assert implicit.time_share == pytest.approx(expected, rel=1e-9)
    assert score.score == pytest.approx(expected, rel=1e-9)   # the implicit requirement weighs samples alike here
    assert implicit.seen_per_cycle == pytest.approx((north.sum() + south.sum()) / n, rel=1e-9)
    # The camera could see the samples beneath it too, which neither stop does: their gap is infinite.
    assert implicit.gap_s["max"] == math.inf


def test_a_designed_tour_sees_every_reachable_sample_once_a_cycle(strip):
    site, cam = strip
    problem = Problem(site, (cam,))
    options = PatrolOptions(pan_step_deg=30.0, tilt_values_deg=(10.0, 25.0, 45.0, 70.0, 90.0), zooms=(1.0, 2.0),
                            max_stops=8)
    (tour,) = design_tours(problem, 60.0, options)
    assert tour.length_s() == pytest.approx(60.0)
    assert tour.stops[0].pose == pytest.approx((cam.pan, cam.tilt, cam.zoom))       # home first
    assert 2 <= len(tour.stops) <= 8
    assert all(s.dwell_s >= options.min_dwell_s - 1e-9 for s in tour.stops)
    score = cycle_score(problem, [tour], 60.0)
    home = cycle_score(problem, [Tour(cam, (Stop(cam.pan, cam.tilt, cam.zoom, 60.0),))], 60.0)
    assert score.requirements[0].seen_per_cycle > home.requirements[0].seen_per_cycle
    assert score.worst_gap_s <= 60.0


def test_without_a_cap_on_stops_the_design_adds_them_until_every_grid_reachable_sample_is_seen(strip):
    # Two stops cannot see both ends of the strip and the ground beneath the camera; the default
    # (no max_stops) keeps adding stops while one adds anything seen, within the 60 s cycle.
    site, cam = strip
    problem = Problem(site, (cam,))
    grid = dict(pan_step_deg=30.0, tilt_values_deg=(10.0, 25.0, 45.0, 70.0, 90.0), zooms=(1.0, 2.0))
    (capped,) = design_tours(problem, 60.0, PatrolOptions(**grid, max_stops=2))
    assert cycle_score(problem, [capped], 60.0).worst_gap_s == math.inf
    (free,) = design_tours(problem, 60.0, PatrolOptions(**grid))
    assert len(free.stops) > 2 and free.length_s() == pytest.approx(60.0)
    assert cycle_score(problem, [free], 60.0).worst_gap_s <= 60.0


def test_a_cycle_shorter_than_the_slowest_shortest_move_is_refused():
    slow = PTZCamera("slow", (0.0, 0.0, 8.0), pan_speed=R(1.0))          # 15 s for one 15 degree step
    fast = PTZCamera("fast", (5.0, 0.0, 8.0))
    with pytest.raises(UsageError, match=r"--cycle 10 is shorter than the slowest camera's shortest move \(slow: 15.00 s"):
        check_cycle([fast, slow], 10.0, PatrolOptions())
    check_cycle([fast, slow], 20.0, PatrolOptions())


@pytest.mark.parametrize("dwell", [-1.0, 61.0])
def test_a_dwell_outside_the_cycle_is_refused(dwell):
    with pytest.raises(UsageError, match=r"--min-dwell .* is outside \[0, the cycle 60 s\]"):
        check_cycle([PTZCamera("C", (0.0, 0.0, 8.0))], 60.0, PatrolOptions(min_dwell_s=dwell))
