"""``ptz3d serve`` and the operational requirements: shares kept move by move, the panel's rows, the zones on the ground."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from ptz3d.camera import look_at
from ptz3d.cli import main
from ptz3d.control import Problem
from ptz3d.files.scene_file import read_scene
from ptz3d.scene import Requirement
from ptz3d.serve.app import (SAMPLE_LIFT, ZONE_MET, ZONE_UNMET, ServeApp, metrics_markdown, zone_fill,
                             zone_lift, zone_outline, zone_shape)
from ptz3d.serve.state import ServeState
from ptz3d.site import Site

ASSETS = Path(__file__).resolve().parents[1] / "assets"
REQUIREMENTS = ASSETS / "intersection_requirements.toml"
# The door zone's middle, and the zoom at which C4, looking at it, meets the door's identify level (80 % of it).
DOOR = (43.5, 51.5, 0.0)
DOOR_ZOOM = 3.0


@pytest.fixture(scope="module")
def site() -> Site:
    return Site.from_scene(read_scene(REQUIREMENTS))


@pytest.fixture(scope="module")
def app(site, tmp_path_factory):
    from ptz3d.serve.app import free_port

    page = ServeApp(ServeState(site), tmp_path_factory.mktemp("serve") / "out", port=free_port(), views=False)
    yield page
    page.close()


def assert_same_report(state: ServeState, tol: float = 1e-9) -> None:
    """The state's shares and score against :meth:`Problem.requirement_score` computed from scratch."""
    got, ref = state.requirement_report(), Problem(state.site).requirement_score(state.cameras)
    assert got.requirements == ref.requirements and got.samples == ref.samples and got.implicit == ref.implicit
    assert np.allclose(got.shares, ref.shares, rtol=0.0, atol=tol)
    assert got.score == pytest.approx(ref.score, abs=tol)
    assert got.met == ref.met


def door_pose(state: ServeState) -> dict[str, float]:
    """C4's pan, tilt (degrees) and zoom looking at the door."""
    pan, tilt = look_at(state.camera("C4").center, np.array(DOOR))
    return {"pan": math.degrees(pan), "tilt": math.degrees(tilt), "zoom": DOOR_ZOOM}


def test_the_shares_after_random_moves_equal_the_requirement_score_of_the_cameras(site):
    """Seeded random moves of one camera at a time, then undo, reset and a whole pointing applied: equal to 1e-9."""
    state = ServeState(site)
    assert_same_report(state)
    rng = np.random.default_rng(21)
    for _ in range(25):
        name = state.names[rng.integers(len(state.names))]
        before = state.recomputed
        state.move(name, pan=float(rng.uniform(0.0, 360.0)), tilt=float(rng.uniform(5.0, 60.0)),
                   zoom=float(rng.uniform(1.0, 4.0)))
        assert state.recomputed == before + 1  # that camera alone, its requirement footprint with its coverage
        assert_same_report(state)
    state.move("C4", **door_pose(state))
    assert state.requirement_report().met[1]  # the door: identify met
    assert_same_report(state)
    for _ in range(3):
        assert state.undo()
        assert_same_report(state)
    moved = tuple(c.with_ptz(pan=c.pan + 0.3) for c in state.cameras)
    state.apply(moved)
    assert_same_report(state)
    state.reset()
    assert_same_report(state)


def test_an_explicit_share_is_exactly_a_count_over_the_area(site):
    state = ServeState(site)
    rng = np.random.default_rng(3)
    for _ in range(10):
        state.move(state.names[rng.integers(4)], pan=float(rng.uniform(0.0, 360.0)), tilt=float(rng.uniform(5.0, 40.0)))
    report = state.requirement_report()
    for n, share in zip(report.samples, report.shares):
        assert share * n == round(share * n)


def test_without_requirements_the_implicit_one_is_one_line_and_no_zone():
    site = Site.from_scene(read_scene(ASSETS / "intersection.toml"))
    state = ServeState(site)
    state.move("C2", pan=200.0, tilt=20.0, zoom=2.0)
    report = state.requirement_report()
    ref = Problem(site).requirement_score(state.cameras, state.coverage())
    assert report.implicit and len(report.shares) == 1
    assert report.shares[0] == pytest.approx(ref.shares[0], abs=1e-12) and report.score == pytest.approx(ref.score, abs=1e-12)
    text = metrics_markdown(state)
    assert f"**requirement score** {ref.score:.4f} (implicit: detect over the ROI, weighted as rho)" in text
    assert "| requirement |" not in text


def test_a_requirement_below_rho_min_keeps_the_coverage_that_of_the_model():
    """A zone at 10 px/m: the footprints reach further than X_ci, which is computed at rho_min on its own."""
    scene = read_scene(REQUIREMENTS)
    low = Requirement(name="far", px_per_m=10.0, polygon=((0.0, 0.0), (70.0, 0.0), (70.0, 20.0), (0.0, 20.0)))
    site = Site.from_scene(dataclasses.replace(scene, requirements=scene.requirements + (low,)))
    state = ServeState(site)
    state.move("C1", pan=250.0, tilt=10.0)
    assert_same_report(state)
    ref = Problem(site).coverage(state.cameras)
    assert all(np.array_equal(a, b) for a, b in zip(state.coverage().indices, ref.indices))


def test_the_panel_shows_each_requirement_as_evaluate_json_does(app, capsys):
    app.state.reset()
    app.select("C4")
    app.move(**door_pose(app.state))
    scene_path, _ = app.save()
    capsys.readouterr()
    assert main(["evaluate", str(scene_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = doc["requirements"]
    assert len(rows) == 5 and any(r["met"] for r in rows) and not all(r["met"] for r in rows)
    text = app._metrics.content
    assert f"**requirement score** {doc['requirement_score']:.4f} ({sum(r['met'] for r in rows)} of 5 met)" in text
    for r in rows:
        mark = "✓" if r["met"] else "✗"
        row = f"| {r['name']} | {r['level']} | {100 * r['share']:.2f} % | {100 * r['min_share']:g} % | {mark} |"
        assert row in text


def test_each_zone_is_drawn_coloured_by_met_and_labelled(app):
    app.state.reset()
    app.redraw()
    names = [r.name for r in app.state.site.scene.requirements if r.polygon]
    assert list(app.zone_colours()) == names == ["crossing", "door", "north-street", "east-street"]  # not the pedestrians'
    assert set(app.zone_colours().values()) == {ZONE_UNMET}  # nothing is met at the installed pointing
    fill, outline, label = app._zones[1]
    assert label.text == "door · identify ✗" and 0 < fill.opacity < 1
    app.select("C4")
    app.move(**door_pose(app.state))
    report = app.state.requirement_report()
    assert app.zone_colours()["door"] == ZONE_MET
    assert np.all(outline.colors == np.array(ZONE_MET, dtype=np.uint8))
    assert label.text == "door · identify ✓"
    for (name, colour), met in zip(app.zone_colours().items(), report.met[:4]):
        assert colour == (ZONE_MET if met else ZONE_UNMET), name


def test_past_max_zone_labels_the_zones_are_drawn_without_labels(app, site, tmp_path):
    from ptz3d.defaults import MAX_NAMED_ZONES
    from ptz3d.serve.app import free_port

    assert all(label.visible for _, _, label in app._zones.values())          # four zones: labelled
    # A city's worth of zones (OSM's crossings): 2 m squares tiling the open crossing at [30, 40] x [30, 40].
    corners = [(30.0 + 2.0 * (k % 5), 30.0 + 2.0 * (k // 5)) for k in range(MAX_NAMED_ZONES + 1)]
    assert max(y for _, y in corners) <= 38.0
    squares = tuple(Requirement(f"z{k}", 62.5, level="observe", polygon=((x, y), (x + 2.0, y), (x + 2.0, y + 2.0), (x, y + 2.0)))
                    for k, (x, y) in enumerate(corners))
    many = Site.from_scene(dataclasses.replace(site.scene, requirements=squares))
    page = ServeApp(ServeState(many), tmp_path / "out", port=free_port(), views=False)
    try:
        assert len(page._zones) == MAX_NAMED_ZONES + 1
        assert not any(label.visible for _, _, label in page._zones.values())
        assert all(fill.visible for fill, _, _ in page._zones.values())
    finally:
        page.close()


def _area(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k], :2] for k in range(3))
    u, v = b - a, c - a
    return float(np.sum(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])) / 2)


def test_a_zone_is_draped_on_the_terrain_and_filled_with_its_area():
    """The campus (a 0-6 m heightmap): an L-shaped zone, partly outside the ROI, is filled with its clipped area
    and every vertex of its fill and outline stands its lift over the ground under it."""
    site = Site.from_scene(read_scene(ASSETS / "campus" / "campus.toml"))
    grid, size = site.grid, site.scene.size
    lo, hi = grid.height_range
    assert hi - lo > 1.0  # a real terrain
    polygon = [(-20.0, 40.0), (150.0, 40.0), (150.0, 90.0), (60.0, 90.0), (60.0, 200.0), (-20.0, 200.0)]
    shape = zone_shape(polygon, size)
    expected = shapely.Polygon(polygon).intersection(shapely.box(0, 0, *size)).area
    assert shape.area == pytest.approx(expected, rel=1e-12)
    vertices, faces = zone_fill(shape, grid)
    assert faces.dtype == np.int32 and faces.max() < len(vertices)
    assert _area(vertices, faces) == pytest.approx(expected, rel=1e-9)
    assert np.allclose(vertices[:, 2], grid.ground_height(vertices[:, :2]) + zone_lift(grid))
    assert np.ptp(vertices[:, 2]) > 1.0  # it follows the hills
    segments = zone_outline(shape, grid)
    pts = segments.reshape(-1, 3)
    assert np.allclose(pts[:, 2], grid.ground_height(pts[:, :2]) + zone_lift(grid) + SAMPLE_LIFT)
    assert np.allclose(segments[1:, 0], segments[:-1, 1])  # one closed ring, in order
    length = np.linalg.norm(segments[:, 1, :2] - segments[:, 0, :2], axis=1).sum()
    assert length == pytest.approx(shape.length, rel=1e-9)


def test_a_zone_on_flat_ground_is_a_few_triangles_a_little_above_it():
    site = Site.from_scene(read_scene(ASSETS / "sample_plaza.toml"))
    square = zone_shape([(10.0, 10.0), (20.0, 10.0), (20.0, 20.0), (10.0, 20.0)], site.scene.size)
    vertices, faces = zone_fill(square, site.grid)
    assert _area(vertices, faces) == pytest.approx(100.0, rel=1e-9)
    assert np.allclose(vertices[:, 2], site.grid.ground_height(vertices[:, :2]) + zone_lift(site.grid))


def test_a_solve_from_the_page_updates_the_shares_the_zones_and_says_the_score(app):
    app.state.reset()
    app.redraw()
    before = app.state.cameras
    app.start_solve("greedy", 10).join(timeout=120)
    assert app.state.cameras != before
    assert_same_report(app.state)
    report = app.state.requirement_report()
    met = sum(report.met)
    assert met > 0 and f"requirement score {report.score:.4f} ({met} of 5 met)" in app._status.content
    assert f"**requirement score** {report.score:.4f} ({met} of 5 met)" in app._metrics.content
    for (name, colour), ok in zip(app.zone_colours().items(), report.met[:4]):
        assert colour == (ZONE_MET if ok else ZONE_UNMET), name
    assert app.state.undo()  # the solve is one undo step; the counts follow it back
    assert_same_report(app.state)
