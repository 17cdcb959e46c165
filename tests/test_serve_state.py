"""The state behind ``ptz3d serve``: one moved camera recomputed alone, metrics equal to ``ptz3d evaluate``, undo, save."""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path

import numpy as np
import pytest

from ptz3d.coverage import covered_samples
from ptz3d.errors import UsageError
from ptz3d.files.results import cameras_from_result
from ptz3d.files.scene_file import read_scene
from ptz3d.metrics import evaluate
from ptz3d.serve.state import ServeState
from ptz3d.site import Site

ASSETS = Path(__file__).resolve().parents[1] / "assets"


@pytest.fixture(scope="module")
def site() -> Site:
    return Site.from_scene(read_scene(ASSETS / "intersection.toml"))


def full(state: ServeState):
    """The coverage of the state's cameras computed from scratch, every camera (the pedestrians' shadows included)."""
    from ptz3d.control import Problem

    return covered_samples(state.cameras, state.site.grid, Problem(state.site).visibility, state.site.rho_min)


def assert_same_coverage(state: ServeState) -> None:
    cov, ref = state.coverage(), full(state)
    assert all(np.array_equal(a, b) for a, b in zip(cov.indices, ref.indices))
    assert np.array_equal(cov.counts, ref.counts)


def test_the_starting_metrics_are_those_of_evaluate(site):
    state = ServeState(site)
    ev, ref = state.evaluation(), evaluate(site.scene, site)
    assert ev.to_dict() == ref.to_dict()
    assert state.recomputed == len(site.scene.cameras) and state.selected == "C1"


def test_a_move_recomputes_that_camera_alone_and_matches_a_full_recomputation(site):
    state = ServeState(site)
    before = state.recomputed
    state.move("C2", pan=200.0, tilt=20.0, zoom=3.0)
    assert state.recomputed == before + 1
    assert_same_coverage(state)
    cam = state.camera("C2")
    assert math.isclose(math.degrees(cam.pan), 200.0) and math.isclose(math.degrees(cam.tilt), 20.0) and cam.zoom == 3.0
    assert state.evaluation().to_dict() == evaluate(site.scene.with_cameras(state.cameras), site).to_dict()
    state.move("C2", pan=200.0)  # no change: nothing recomputed, no undo step
    assert state.recomputed == before + 1


def test_values_are_clamped_to_the_cameras_limits_and_pan_wraps(site):
    state = ServeState(site)
    cam = state.move("C1", pan=370.0, tilt=120.0, zoom=1e6)
    lo, hi = cam.tilt_range
    assert math.isclose(cam.pan, math.radians(10.0)) and cam.tilt == hi and cam.zoom == cam.zoom_range[1]
    cam = state.move("C1", tilt=-120.0, zoom=0.0)
    assert cam.tilt == lo and cam.zoom == cam.zoom_range[0]
    assert state.limits("C1") == {"pan": (0.0, 360.0), "tilt": (math.degrees(lo), math.degrees(hi)), "zoom": cam.zoom_range}


@pytest.mark.parametrize("value", [float("nan"), float("inf"), "10", None])
def test_a_value_that_is_not_a_finite_number_is_refused(site, value):
    state = ServeState(site)
    if value is None:  # None keeps the value: not an error
        assert state.move("C1", pan=value) == state.camera("C1")
        return
    with pytest.raises(UsageError, match="pan"):
        state.move("C1", pan=value)


def test_an_unknown_camera_is_refused(site):
    state = ServeState(site)
    with pytest.raises(UsageError, match="no camera 'C9'; the scene has C1, C2, C3, C4"):
        state.move("C9", pan=0.0)
    with pytest.raises(UsageError):
        state.select("../C1")


def test_undo_and_reset(site):
    state = ServeState(site)
    start = state.evaluation().to_dict()
    state.move("C1", pan=10.0)
    after_one = state.evaluation().to_dict()
    state.move("C3", tilt=5.0)
    assert state.undo() and state.evaluation().to_dict() == after_one
    assert state.undo() and state.evaluation().to_dict() == start
    assert not state.undo()
    state.move("C4", zoom=4.0)
    state.reset()
    assert state.cameras == tuple(site.scene.cameras) and state.evaluation().to_dict() == start
    assert state.undo() and state.camera("C4").zoom == 4.0  # the reset is one step too
    assert_same_coverage(state)


def test_apply_needs_this_scenes_cameras(site):
    state = ServeState(site)
    with pytest.raises(UsageError, match="names differ"):
        state.apply(state.cameras[:2])


def test_save_writes_what_evaluate_and_render_read_back(site, tmp_path):
    state = ServeState(site)
    state.move("C1", pan=30.0, zoom=2.5)
    state.move("C2", tilt=15.0)
    scene_path, result_path = state.save(tmp_path / "out")
    saved = read_scene(scene_path)
    assert evaluate(saved).to_dict() == state.evaluation().to_dict()
    doc = json.loads(result_path.read_text())
    assert doc["coverage"] == state.evaluation().coverage and doc["method"] == "serve"
    applied = cameras_from_result(read_scene(ASSETS / "intersection.toml"), result_path)
    assert [(c.name, round(c.pan, 9), round(c.tilt, 9), c.zoom) for c in applied] == \
        [(c.name, round(c.pan, 9), round(c.tilt, 9), c.zoom) for c in state.cameras]


def test_moves_from_several_threads_leave_a_consistent_state(site):
    state = ServeState(site)
    rng = np.random.default_rng(0)
    plans = [[(name, float(p)) for p in rng.uniform(0.0, 360.0, 15)] for name in state.names]

    def worker(plan):
        for name, pan in plan:
            state.move(name, pan=pan)

    threads = [threading.Thread(target=worker, args=(plan,)) for plan in plans]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for name, plan in zip(state.names, plans):
        assert math.isclose(state.camera(name).pan, math.radians(plan[-1][1] % 360.0))
    assert_same_coverage(state)


def test_the_pedestrians_walk_their_paths_with_time():
    """street_line: one pedestrian from x = 0.5 m at 0.5 m/s along +x; at 4 s it stands at x = 2.5 m."""
    site = Site.from_scene(read_scene(ASSETS / "street_line.toml"))
    state = ServeState(site)
    start = state.pedestrians_now()[0].position
    assert start == site.scene.pedestrians[0].position
    state.set_time(4.0)
    x, y = state.pedestrians_now()[0].position
    assert x == pytest.approx(start[0] + 0.5 * 4.0) and y == pytest.approx(start[1])
    assert state.evaluation().to_dict() == evaluate(site.scene, site).to_dict()  # the metrics stay the file's
    for bad in (float("nan"), -1.0, "4"):
        with pytest.raises(UsageError, match="time"):
            state.set_time(bad)
