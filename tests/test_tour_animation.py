"""``tour.gif``: one cycle of preset tours as coverage maps, a frame a second, the network's view counted once per set
of stops; ``ptz3d patrol -o`` writes it beside tours.json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image, ImageSequence

from conftest import PATROL_YARD, run_main
from ptz3d.animation import TOUR_MAX_FRAMES, tour_frame, tour_frame_times, tour_frames, tour_views, write_tour_animation
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.patrol import Stop, Tour
from ptz3d.scene import Building, Scene
from ptz3d.site import Site

R = math.radians


@pytest.fixture(scope="module")
def yard():
    """A 40 m x 30 m yard at 1 m with one building; C1 tours two stops, C2 holds still.

    C1 pans at 120 deg/s (the default): 90 degrees each way is 0.75 s. Its stop 1 holds [0, 10) s, it moves
    [10, 10.75), holds stop 2 [10.75, 29.25) and moves back [29.25, 30): a 30 s cycle.
    """
    scene = Scene("yard", (40.0, 30.0), 1.0, buildings=(Building((18.0, 12.0), (4.0, 4.0, 8.0)),))
    site = Site.from_scene(scene)
    c1 = PTZCamera("C1", (5.0, 5.0, 8.0), tilt=R(35))
    c2 = PTZCamera("C2", (35.0, 25.0, 8.0), pan=R(225), tilt=R(40))
    tours = [Tour(c1, (Stop(0.0, R(35), 1.0, 10.0), Stop(R(90), R(35), 1.0, 18.5))),
             Tour(c2, (Stop(R(225), R(40), 1.0, 30.0),))]
    assert tours[0].length_s() == pytest.approx(30.0)
    return Problem(site), tours


def test_a_frame_a_second_up_to_the_cap_then_evenly_spaced():
    assert np.array_equal(tour_frame_times(30.0), np.arange(30.0))
    assert np.array_equal(tour_frame_times(30.5), np.arange(31.0))     # 30 s is still inside the cycle
    assert np.array_equal(tour_frame_times(0.4), [0.0])
    long = tour_frame_times(600.0)
    assert len(long) == TOUR_MAX_FRAMES and long[0] == 0.0
    assert np.diff(long) == pytest.approx(np.full(TOUR_MAX_FRAMES - 1, 5.0))
    assert len(tour_frame_times(600.0, max_frames=7)) == 7
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="cycle"):
            tour_frame_times(bad)
    with pytest.raises(ValueError, match="max_frames"):
        tour_frame_times(10.0, max_frames=0)


def test_each_view_is_the_coverage_of_the_cameras_at_their_stops_counted_once_per_set(yard):
    problem, tours = yard
    times = tour_frame_times(30.0)
    views = tour_views(problem, tours, 30.0, times)
    # By hand: stop 1 for t = 0..9, moving at t = 10, stop 2 for t = 11..29 (its dwell ends at 29.25).
    assert [v.stops for v in views] == [(0, 0)] * 10 + [(None, 0)] + [(1, 0)] * 19
    assert len({id(v) for v in views}) == 3                        # three sets of stops, three views
    c1, c2 = tours[0].camera, tours[1].camera
    for k, cams in ((0, [c1.with_ptz(pan=0.0), c2]), (10, [c2]), (20, [c1.with_ptz(pan=R(90)), c2])):
        truth = problem.coverage(cams).counts                       # the one coverage function, from scratch
        assert np.array_equal(views[k].coverage.counts, truth), k
    assert views[10].cameras[0] is None and views[10].coverage.counts.sum() < views[0].coverage.counts.sum()


def test_the_gif_has_a_frame_a_second_and_pillow_reads_it(yard, tmp_path):
    problem, tours = yard
    path = write_tour_animation(problem, tours, 30.0, tmp_path / "tour.gif")
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 30 and gif.info["loop"] == 0
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(gif)]
    assert len({f.shape for f in frames}) == 1 and frames[0].shape[2] == 3
    assert all(f.std() > 10 for f in frames)                        # maps, not blank frames


def test_frames_of_one_set_of_stops_differ_by_their_title_alone(yard):
    problem, tours = yard
    frames = list(tour_frames(problem, tours, 30.0, [1.0, 2.0, 10.0, 20.0]))

    def rows(a, b):
        return np.flatnonzero(np.any(a != b, axis=(1, 2)))

    title = rows(frames[0], frames[1])                               # t = 1 s and 2 s: the title's time alone
    assert 0 < title.max() - title.min() < 30                        # a band of two lines of text, 10 pt at 80 dpi
    assert len(rows(frames[1], frames[2])) > 100                      # C1 leaves stop 1: its cells go
    assert len(rows(frames[2], frames[3])) > 100                      # and it holds stop 2
    assert np.array_equal(frames[3], tour_frame(problem, tours, 30.0, 20.0))


def test_a_frame_is_a_map_not_a_blank_image(yard):
    problem, tours = yard
    image = tour_frame(problem, tours, 30.0, 20.0)
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    green = (np.abs(image.astype(int) - (76, 175, 80)).max(axis=-1) < 10).mean()    # "covered by one camera"
    assert green > 0.01 and len(np.unique(image.reshape(-1, 3), axis=0)) > 20


def test_a_long_cycle_is_capped(yard, tmp_path):
    problem, tours = yard
    long = [Tour(t.camera, tuple(Stop(*s.pose, s.dwell_s * 10) for s in t.stops)) for t in tours[1:]]   # one 300 s stop
    path = write_tour_animation(problem, long, 300.0, tmp_path / "tour.gif", max_frames=6)
    with Image.open(path) as gif:
        assert gif.n_frames == 6


def test_no_tours_is_refused(yard, tmp_path):
    problem, _ = yard
    with pytest.raises(ValueError, match="tours"):
        write_tour_animation(problem, [], 30.0, tmp_path / "tour.gif")
    assert not (tmp_path / "tour.gif").exists()


def test_patrol_writes_tour_gif_beside_tours_json(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(PATROL_YARD)
    rc, out, err = run_main(capsys, "patrol", scene, "--cycle", "20", "--max-stops", "3", "-o", tmp_path / "out")
    assert rc == 0, err
    assert "tours.json, tour.gif" in out
    doc = json.loads((tmp_path / "out" / "tours.json").read_text())
    with Image.open(tmp_path / "out" / "tour.gif") as gif:
        assert gif.n_frames == len(tour_frame_times(doc["cycle_s"])) == 20
