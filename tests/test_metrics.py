"""Metrics (2026 eq. 1-5, ICME eq. 1) on hand-made coverages."""

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera
from ptz3d.coverage import Coverage
from ptz3d.grid import make_grid
from ptz3d.metrics import (
    camera_effectiveness,
    coverage_rate,
    evaluate,
    evaluate_coverage,
    objective,
    overlap_rate,
    pedestrian_coverage,
    pedestrian_samples,
    target_coverage,
    target_fractions,
    target_sets,
    target_successes,
)
from ptz3d.scene import Pedestrian, Scene, Target

N = 100  # a 10 m x 10 m scene at 1 m


def make_cov(*sets):
    sets = tuple(np.array(sorted(s), dtype=np.int64) for s in sets)
    counts = np.bincount(np.concatenate(sets), minlength=N) if sets else np.zeros(N, dtype=np.int64)
    return Coverage(sets, counts)


def test_coverage_and_overlap_rates():
    cov = make_cov(range(0, 30), range(20, 50))
    assert coverage_rate(cov) == pytest.approx(0.5)
    assert overlap_rate(cov) == pytest.approx(0.1)
    cov3 = make_cov(range(0, 10), range(0, 10), range(5, 10))
    assert overlap_rate(cov3) == pytest.approx(0.1)  # counted once however many cameras


def test_target_coverage_union_and_success_threshold():
    cov = make_cov(range(0, 48))
    sets = [np.arange(40, 60), np.arange(0, 20), np.arange(30, 50)]
    # Union 0..19 and 30..59 (50 samples), of which 0..19 and 30..47 are covered (38).
    assert target_coverage(cov, sets) == pytest.approx(38 / 50)
    np.testing.assert_allclose(target_fractions(cov, sets), [8 / 20, 1.0, 18 / 20])
    # 18 of 20 is exactly 90 %: a success (inclusive).
    np.testing.assert_array_equal(target_successes(cov, sets), [False, True, True])
    assert target_coverage(cov, []) == 0.0


def test_pedestrian_coverage_counts_people_on_covered_samples():
    grid = make_grid(Scene("s", (10.0, 10.0), 1.0))
    scene = Scene("s", (10.0, 10.0), 1.0, pedestrians=tuple(Pedestrian(f"P{i}", xy) for i, xy in enumerate([(0.5, 0.5), (3.2, 0.9), (9.99, 9.99), (5.0, 5.0)])))
    samples = pedestrian_samples(grid, scene)
    np.testing.assert_array_equal(samples, [0, 3, 99, 55])
    assert pedestrian_coverage(make_cov([0, 3, 99]), samples) == pytest.approx(0.75)
    assert pedestrian_coverage(make_cov([0]), np.zeros(0, dtype=np.int64)) == 0.0


def test_objective_rho_weights():
    assert objective(0.8, 0.3, 0.5, 0.25) == pytest.approx(0.5 + 0.5 + 0.25)
    assert objective(0.8, 0.3, 0.5, 0.25, weights=(2.0, 0.0, 4.0)) == pytest.approx(1.0 + 1.0)


def test_camera_effectiveness_by_hand():
    grid = make_grid(Scene("s", (10.0, 10.0), 1.0))
    # Camera a straight above sample 0 covers it alone: gamma 0, p = omega = 1/100.
    # Camera b covers samples 0..9 of row 0 from 5 m above (9.5, 0.5), sharing sample 0.
    a = PTZCamera("a", (0.5, 0.5, 5.0))
    b = PTZCamera("b", (9.5, 0.5, 5.0))
    cov = make_cov([0], list(range(0, 10)))
    g = camera_effectiveness(cov, grid, [a, b])
    # a shares its only sample: omega_a = 0, g_a = p cos 0 = 1/100.
    assert g[0] == pytest.approx(0.01)
    dx = np.arange(10) - 9.0
    gamma = np.arctan2(np.abs(dx), 5.0).mean()
    assert g[1] == pytest.approx(0.1 * math.cos(gamma) / (1 - 0.09))
    assert camera_effectiveness(make_cov([]), grid, [a])[0] == 0.0


def test_evaluate_reports_every_key_for_a_scene():
    scene = Scene(
        "s", (20.0, 20.0), 0.5,
        targets=(Target((10.0, 10.0), 2.0),),
        pedestrians=(Pedestrian("P1", (10.0, 10.0)), Pedestrian("P2", (1.0, 19.0))),
        cameras=(PTZCamera("c", (10.0, 10.0, 10.0)),),
    )
    ev = evaluate(scene)
    d = ev.to_dict()
    for key in ("coverage", "overlap", "target_coverage", "target_successes", "targets", "pedestrian_coverage", "rho", "samples", "cameras"):
        assert key in d
    assert d["samples"] == 1600 and d["targets"] == 1 and d["target_successes"] == 1
    assert d["pedestrian_coverage"] == 0.5
    # Nadir footprint x in [5.67, 14.33], y in [4.23, 15.77]: cell centres
    # 5.75..14.25 (18 columns) by 4.25..15.75 (24 rows) of 1600 samples.
    assert d["coverage"] == pytest.approx(18 * 24 / 1600)
    assert d["rho"] == pytest.approx(d["coverage"] - d["overlap"] + 1.0 + 0.5)
    assert d["cameras"][0] | {"effectiveness": 0} == {"name": "c", "pan": 0.0, "tilt": 90.0, "zoom": 1.0, "covered": d["cameras"][0]["covered"], "effectiveness": 0}
    grid = make_grid(scene)
    assert [len(s) for s in target_sets(grid, scene)] == [len(grid.samples_in_disk((10.0, 10.0), 2.0))]


def test_evaluate_without_cameras_is_all_zero():
    ev = evaluate_coverage(Scene("s", (10.0, 10.0), 1.0), make_grid(Scene("s", (10.0, 10.0), 1.0)), make_cov())
    assert (ev.coverage, ev.overlap, ev.rho, ev.samples, ev.cameras) == (0.0, 0.0, 0.0, 100, ())
