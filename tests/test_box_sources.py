"""Box sources behind Problem.measured_views: who is asked, what is counted, and the named sources."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera, look_at
from ptz3d.control import Problem
from ptz3d.pedestrians import camera_pedestrian_quality
from ptz3d.render.sources import TalliedDetections, make_box_source, source_tally
from ptz3d.scene import Pedestrian, Scene
from ptz3d.site import Site


def two_camera_scene() -> Scene:
    """C1 looks at two pedestrians 18 m away (about 220 px tall); C2 looks at empty ground far from them."""
    eye = np.array([12.0, 30.6, 2.5])
    pan, tilt = look_at(eye, np.array([30.0, 30.6, 0.9]))
    c1 = PTZCamera("C1", tuple(eye), pan=pan, tilt=tilt, zoom=9.0, resolution=(320, 400))
    c2 = PTZCamera("C2", (50.0, 50.0, 5.0), pan=math.radians(45.0), tilt=math.radians(60.0), resolution=(320, 400))
    peds = (Pedestrian("P1", (30.0, 30.0), heading=180.0), Pedestrian("P2", (30.0, 31.2), heading=150.0))
    return Scene("sources", (60.0, 60.0), 1.0, pedestrians=peds, cameras=(c1, c2), pedestrians_occlude=False)


class Recorder:
    """A box source that returns fixed boxes and records what it was asked."""

    def __init__(self, box):
        self.box = np.asarray(box, dtype=float)
        self.calls = []

    def __call__(self, cameras, pedestrians, ground_z=0.0, time=0.0):
        self.calls.append(([c.name for c in cameras], time))
        return np.broadcast_to(self.box, (len(cameras), len(pedestrians), 4)).copy()


@pytest.fixture(scope="module")
def site() -> Site:
    return Site.from_scene(two_camera_scene())


def test_without_a_source_the_measured_views_are_the_predicted_ones(site):
    problem = Problem(site)
    assert make_box_source("analytic", site) is None and source_tally(None) is None
    a, b = problem.pedestrian_views(site.scene.cameras), problem.measured_views(site.scene.cameras)
    assert np.array_equal(a.seen, b.seen) and np.array_equal(a.quality, b.quality)
    assert a.seen[0].all() and not a.seen[1].any()  # C1 sees both, C2 neither


def test_only_cameras_that_see_someone_are_asked_at_the_problem_s_time(site):
    box = [140.0, 100.0, 40.0, 200.0]
    source = Recorder(box)
    problem = Problem(site, box_source=source, time=12.5)
    views = problem.measured_views(site.scene.cameras)
    assert source.calls == [(["C1"], 12.5)]
    # Q_p comes from the source's box, where the coverage model sees the pedestrian; 0 elsewhere.
    expected = camera_pedestrian_quality(site.scene.cameras[:1], np.broadcast_to(np.array(box), (1, 2, 4)))
    assert np.allclose(views.quality[0], expected[0]) and not views.quality[1].any()
    assert problem.with_cameras(site.scene.cameras).time == 12.5


def test_a_source_without_a_box_takes_the_pedestrian_out_of_view(site):
    views = Problem(site, box_source=Recorder([np.nan] * 4)).measured_views(site.scene.cameras)
    assert not views.seen.any() and not views.quality.any()


def test_unknown_source_names_are_refused(site):
    with pytest.raises(ValueError, match="unknown box source"):
        make_box_source("yolo", site)


@pytest.mark.slow
def test_the_render_source_boxes_lie_in_the_analytic_ones(site):
    problem = Problem(site, box_source=make_box_source("render", site))
    measured, predicted = problem.measured_views(site.scene.cameras), problem.pedestrian_views(site.scene.cameras)
    assert measured.seen[0].all()
    m, p = measured.boxes[0], predicted.boxes[0]
    # The rendered body lies inside its analytic box, to a pixel (tests/test_boxes.py states the rule).
    assert np.all(m[:, :2] >= p[:, :2] - 1.0) and np.all(m[:, :2] + m[:, 2:] <= p[:, :2] + p[:, 2:] + 1.0)


@pytest.mark.slow
def test_the_hog_source_counts_what_it_found(site):
    pytest.importorskip("cv2")
    source = make_box_source("hog", site)
    assert isinstance(source, TalliedDetections)
    problem = Problem(site, box_source=source)
    views = problem.measured_views(site.scene.cameras)
    tally = source_tally(source)
    assert tally["images"] == 1 and tally["in_image"] == 2  # C1 alone is asked; both are in its image
    assert tally["found"] == int(views.seen.sum()) <= tally["detections"]
    assert tally["recall"] == tally["found"] / 2
    if tally["detections"]:
        assert tally["precision"] == tally["found"] / tally["detections"]
