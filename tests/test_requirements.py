"""Operational requirements: the scene schema, the shares against hand-derived truth, and the objective.

Hand-derived cases (flat ground, no occluders):

* a nadir camera of very wide lens low over the ground reaches density rho out
  to ``d = f_px / rho``, so on the ground a disk of radius
  ``r = sqrt((f_px / rho)^2 - h^2)``; where the image holds the disk, an
  ROI-wide requirement at rho has share ``pi r^2 / area`` (within 1 %);
* a zone half inside a nadir footprint (whose edge is at ``h tan(vfov / 2)``)
  has share 1/2, exactly the zone's samples on the inner side of the edge;
* a pedestrian straight ahead of a level camera at its body's middle height
  has a box ``f_px H / (d - w/2)`` tall (the near face): met exactly at
  ``d = f_px / rho + w/2``, not met a centimetre farther.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import numpy as np
import pytest

from conftest import assert_bad_input, run_main
from test_io import assert_one_line_error, base_doc, write_doc

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, solve
from ptz3d.control.requirement_counts import RequirementCounts
from ptz3d.errors import SceneError
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import write_scene
from ptz3d.scene import Pedestrian, Requirement, Scene
from ptz3d.site import Site

INTERSECTION = "assets/intersection_requirements.toml"


def _problem(scene: Scene) -> Problem:
    return Problem(Site.from_scene(scene))


# --------------------------------------------------------------------------
# hand-derived shares
# --------------------------------------------------------------------------

def test_nadir_level_disks_have_radius_sqrt_f_over_rho_squared_minus_h_squared():
    h, hfov = 0.5, math.radians(160.0)
    cam = PTZCamera(name="C", position=(5.0, 5.0, h), tilt=math.pi / 2, hfov=hfov)
    f = cam.focal_px
    size, interval = 10.0, 0.02
    for level, rho in (("observe", 62.5), ("recognise", 125.0)):
        r = math.sqrt((f / rho) ** 2 - h ** 2)
        # The image's half-extents on the ground hold the disk, so the density alone bounds it.
        assert r < h * math.tan(hfov / 2) * 0.75
        req = Requirement(name="all", px_per_m=rho, level=level)
        scene = Scene("disk", (size, size), interval, cameras=(cam,), requirements=(req,))
        report = _problem(scene).requirement_score(scene.cameras)
        area = report.shares[0] * report.samples[0] * interval ** 2
        assert math.sqrt(area / math.pi) == pytest.approx(r, rel=0.01), level


def test_zone_half_inside_a_nadir_footprint_has_share_one_half():
    h = 10.0
    cam = PTZCamera(name="C", position=(20.0, 20.0, h), tilt=math.pi / 2)
    # At pan 0 the image's rows run along x: the footprint's east edge is h tan(vfov / 2) = 4.33 m out.
    edge = 20.0 + h * math.tan(cam.hfov / 2) * cam.resolution[1] / cam.resolution[0]
    zone = ((edge - 2.0, 19.0), (edge + 2.0, 19.0), (edge + 2.0, 21.0), (edge - 2.0, 21.0))
    req = Requirement(name="half", px_per_m=25.0, level="detect", polygon=zone)
    scene = Scene("half", (40.0, 40.0), 0.1, cameras=(cam,), requirements=(req,))
    problem = _problem(scene)
    share = problem.requirement_score(scene.cameras).shares[0]
    xs = problem.grid.points[problem.requirements.samples[0], 0]
    assert share == pytest.approx(np.count_nonzero(xs <= edge) / len(xs), abs=1e-12)
    assert share == pytest.approx(0.5, abs=0.1 / 4.0)          # one column of samples at most


@pytest.mark.parametrize("farther, met", [(0.0, True), (0.01, False)])
def test_pedestrian_whose_box_is_exactly_the_levels_height(farther, met):
    height, width, rho = 1.8, 0.4, 60.0
    cam = PTZCamera(name="C", position=(1.0, 10.0, height / 2), pan=0.0, tilt=0.0)
    d = cam.focal_px / rho + width / 2 + farther                  # box height f H / (d - w/2) = rho H at farther 0
    ped = Pedestrian(name="P", position=(1.0 + d, 10.0), heading=0.0, height=height, width=width)
    req = Requirement(name="people", px_per_m=rho, pedestrians=True)
    scene = Scene("ped", (60.0, 20.0), 0.5, pedestrians=(ped,), cameras=(cam,), requirements=(req,))
    problem = _problem(scene)
    density = problem.pedestrian_densities(scene.cameras)[0, 0]
    assert density == pytest.approx(cam.focal_px / (d - width / 2), rel=1e-12)
    assert problem.requirement_score(scene.cameras).shares[0] == (1.0 if met else 0.0)


def test_pedestrian_behind_a_wall_or_out_of_the_image_is_not_met():
    from ptz3d.scene import Building

    cam = PTZCamera(name="C", position=(1.0, 10.0, 0.9), pan=0.0, tilt=0.0)
    peds = (Pedestrian(name="P1", position=(10.0, 10.0)), Pedestrian(name="P2", position=(10.0, 19.0)))
    wall = Building(corner=(5.0, 9.0), size=(0.5, 2.0, 3.0))
    req = Requirement(name="people", px_per_m=25.0, pedestrians=True)
    open_ = _problem(Scene("ped", (30.0, 20.0), 0.5, pedestrians=peds, cameras=(cam,), requirements=(req,)))
    walled = _problem(Scene("ped", (30.0, 20.0), 0.5, buildings=(wall,), pedestrians=peds, cameras=(cam,),
                            requirements=(req,)))
    # P2 is 45 degrees off the axis of a 60 degree lens: its box leaves the image.
    assert open_.requirement_met(open_.cameras)[0].tolist() == [True, False]
    assert walled.requirement_met(walled.cameras)[0].tolist() == [False, False]


def test_implicit_requirement_is_the_rho_weighted_coverage():
    scene = read_scene("assets/intersection.toml")
    problem = _problem(scene)
    report = problem.requirement_score(scene.cameras)
    assert report.implicit and [r.name for r in report.requirements] == ["roi"]
    w = problem.rho_weights()
    cov = problem.coverage(scene.cameras)
    assert report.score == pytest.approx(float(w @ cov.covered) / w.sum(), rel=1e-12)
    # The same with the coverage given and without.
    assert problem.requirement_score(scene.cameras, cov).score == pytest.approx(report.score, rel=1e-12)


def test_shares_and_score_of_the_intersection_agree_with_the_met_masks():
    scene = read_scene(INTERSECTION)
    problem = _problem(scene)
    report = problem.requirement_score(scene.cameras)
    masks = problem.requirement_met(scene.cameras)
    assert report.shares == pytest.approx([m.mean() for m in masks], abs=1e-12)
    w = np.array([r.weight for r in scene.requirements])
    m = np.array([r.min_share for r in scene.requirements])
    assert report.score == pytest.approx(float(w @ np.minimum(np.array(report.shares) / m, 1.0) / w.sum()), rel=1e-12)


# --------------------------------------------------------------------------
# the objective kept move by move
# --------------------------------------------------------------------------

def test_requirement_counts_follow_the_score_through_random_moves():
    scene = read_scene(INTERSECTION)
    problem = _problem(scene)
    rng = np.random.default_rng(3)
    cams = list(scene.cameras)
    state = RequirementCounts(problem, [None] * len(cams), 0.5)
    for i, c in enumerate(cams):
        state.place(i, state.cover(c))
    for _ in range(12):
        i = int(rng.integers(len(cams)))
        cams[i] = cams[i].with_ptz(pan=rng.uniform(0, 2 * np.pi), tilt=rng.uniform(0.05, 1.4), zoom=rng.uniform(1, 6))
        state.lift(i)
        fp = state.cover(cams[i])
        predicted = state.objective() + state.gain(fp)
        state.place(i, fp)
        report = problem.requirement_score(cams)
        overlap = problem.evaluate(cams).overlap
        assert state.objective() == pytest.approx(predicted, abs=1e-9)
        assert state.objective() == pytest.approx(report.score - 0.5 * overlap, abs=1e-9)
        assert np.allclose(state.met, report.shares, atol=1e-9)


def test_zones_that_share_no_sample_share_a_layer_and_the_counts_stay_exact():
    # Twenty-five 2 m squares tiling the open crossing [30, 40] x [30, 40] at observe share no sample: one
    # layer; the whole crossing at observe too overlaps them all: a second; the door at identify: a third.
    # Through random moves the shares, F, the gains and the row gains of the grid's candidates stay those
    # computed from scratch.
    from ptz3d.control.candidates import CandidateOptions
    from ptz3d.control.requirement_counts import level_candidates

    scene = read_scene(INTERSECTION)
    squares = tuple(Requirement(f"s{k}", 62.5, level="observe",
                                polygon=((x, y), (x + 2.0, y), (x + 2.0, y + 2.0), (x, y + 2.0)))
                    for k, (x, y) in enumerate((30.0 + 2.0 * (k % 5), 30.0 + 2.0 * (k // 5)) for k in range(25)))
    whole = Requirement("crossing", 62.5, level="observe", min_share=0.5,
                        polygon=((30.0, 30.0), (40.0, 30.0), (40.0, 40.0), (30.0, 40.0)))
    door = next(r for r in scene.requirements if r.name == "door")
    scene = dataclasses.replace(scene, requirements=squares + (whole, door))
    problem = _problem(scene)
    cams = list(scene.cameras)
    state = RequirementCounts(problem, [None] * len(cams), 0.5)
    assert len(state.members) == 3 and sorted(len(m) for m in state.members) == [1, 1, 25]
    cands = level_candidates(problem, state, CandidateOptions(pan_step_deg=45.0, tilt_values_deg=(20.0, 45.0),
                                                             zooms=(1.0, 3.0)))
    for i, c in enumerate(cams):
        state.place(i, state.cover(c))
    rng = np.random.default_rng(5)
    for _ in range(8):
        i = int(rng.integers(len(cams)))
        state.lift(i)
        rows = state.row_gains(cands, 0, cands.set.incidence.shape[0])
        some = rng.choice(len(rows), size=12, replace=False)
        np.testing.assert_allclose(rows[some], [state.gain(cands.footprint(int(r))) for r in some], atol=1e-12)
        np.testing.assert_allclose(state.gains_of_rows(cands, some), rows[some], atol=1e-12)
        cams[i] = cams[i].with_ptz(pan=rng.uniform(0, 2 * np.pi), tilt=rng.uniform(0.05, 1.4), zoom=rng.uniform(1, 6))
        fp = state.cover(cams[i])
        predicted = state.objective() + state.gain(fp)
        state.place(i, fp)
        report = problem.requirement_score(cams)
        assert state.objective() == pytest.approx(predicted, abs=1e-9)
        assert state.objective() == pytest.approx(report.score - 0.5 * problem.evaluate(cams).overlap, abs=1e-9)
        assert np.allclose(state.met, report.shares, atol=1e-9)


def test_local_search_on_requirements_beats_todays_pointing_and_greedy():
    scene = read_scene(INTERSECTION)
    problem = _problem(scene)
    today = solve(Problem(Site.from_scene(dataclasses.replace(scene, requirements=()), mesh=problem.site.mesh)),
                  "local-search")
    ours = solve(problem, "local-search")
    greedy = solve(problem, "greedy")
    score = lambda r: problem.requirement_score(r.cameras).score  # noqa: E731
    assert ours.requirements.score == pytest.approx(score(ours), abs=1e-12)
    assert score(ours) >= 1.2 * score(today)
    assert score(ours) >= score(greedy) - 1e-12
    # F never falls over the sweeps.
    f = [h["objective_f"] for h in ours.history]
    assert all(b >= a - 1e-12 for a, b in zip(f, f[1:]))


def test_skipping_settled_cameras_is_exact_with_requirements():
    scene = read_scene(INTERSECTION)
    problem = _problem(scene)
    a = solve(problem, "local-search", iterations=6)
    b = solve(problem, "local-search", iterations=6, skip_settled=False)
    assert [(c.pan, c.tilt, c.zoom) for c in a.cameras] == [(c.pan, c.tilt, c.zoom) for c in b.cameras]


def test_every_method_reports_its_requirement_score():
    problem = _problem(read_scene(INTERSECTION))
    result = solve(problem, "pq-vpf", iterations=3)
    doc = result.to_dict()
    assert doc["requirement_score"] == pytest.approx(problem.requirement_score(result.cameras).score, abs=1e-12)
    assert [r["name"] for r in doc["requirements"]] == ["crossing", "door", "north-street", "east-street", "pedestrians"]


# --------------------------------------------------------------------------
# the scene schema
# --------------------------------------------------------------------------

def _req_doc(**req):
    doc = copy.deepcopy(base_doc())
    doc["requirements"] = [{"name": "zone", "level": "observe", "polygon": [[1.0, 1.0], [8.0, 1.0], [8.0, 8.0]]} | req]
    return doc


def test_requirements_read_and_round_trip(tmp_path):
    doc = _req_doc(weight=2.0, min_share=0.5)
    doc["requirements"] += [{"name": "people", "level": 80, "pedestrians": True},
                            {"name": "all", "level": "Recognize"}]
    scene = read_scene(write_doc(tmp_path, doc, "toml"))
    zone, people, everything = scene.requirements
    assert (zone.level, zone.px_per_m, zone.weight, zone.min_share, zone.area) == ("observe", 62.5, 2.0, 0.5, "polygon")
    assert (people.level, people.px_per_m, people.area) == (None, 80.0, "pedestrians")
    assert (everything.level, everything.px_per_m, everything.area) == ("recognise", 125.0, "roi")
    write_scene(scene, tmp_path / "out" / "scene.toml")
    assert read_scene(tmp_path / "out" / "scene.toml").requirements == scene.requirements


BAD_REQUIREMENTS = [
    pytest.param(dict(level="spot"), "requirements[0].level", "not a DORI level", id="unknown-level"),
    pytest.param(dict(level=0), "requirements[0].level", "not a positive finite density", id="level-zero"),
    pytest.param(dict(level=-25.0), "requirements[0].level", "not a positive finite density", id="level-negative"),
    pytest.param(dict(level=float("nan")), "requirements[0].level", "not a positive finite density", id="level-nan"),
    pytest.param(dict(level=float("inf")), "requirements[0].level", "not a positive finite density", id="level-inf"),
    pytest.param(dict(level=True), "requirements[0].level", "expected a DORI level", id="level-bool"),
    pytest.param(dict(polygon=[[1.0, 1.0], [8.0, 1.0]]), "requirements[0].polygon", "at least 3", id="polygon-two-points"),
    pytest.param(dict(polygon=[[0.0, 0.0], [5.0, 5.0], [5.0, 0.0], [0.0, 5.0]]), "requirements[0].polygon",
                 "crosses itself", id="polygon-self-intersecting"),
    pytest.param(dict(polygon=[[30.0, 1.0], [40.0, 1.0], [40.0, 8.0]]), "requirements[0].polygon",
                 "wholly outside the ROI", id="polygon-outside-roi"),
    pytest.param(dict(weight=0.0), "requirements[0].weight", "not positive", id="weight-zero"),
    pytest.param(dict(weight=-1.0), "requirements[0].weight", "not positive", id="weight-negative"),
    pytest.param(dict(min_share=0.0), "requirements[0].min_share", "outside (0, 1]", id="min-share-zero"),
    pytest.param(dict(min_share=1.5), "requirements[0].min_share", "outside (0, 1]", id="min-share-above-one"),
    pytest.param(dict(pedestrians=True), "requirements[0].pedestrians", "not both", id="polygon-and-pedestrians"),
    pytest.param(dict(name="../zone"), "requirements[0].name", "not a safe file name", id="name-is-a-path"),
    pytest.param(dict(colour="red"), "requirements[0].colour", "unknown key", id="unknown-key"),
]


@pytest.mark.parametrize("fmt", ["toml", "json"])
@pytest.mark.parametrize("req, field, problem", BAD_REQUIREMENTS)
def test_bad_requirement(tmp_path, fmt, req, field, problem):
    path = write_doc(tmp_path, _req_doc(**req), fmt)
    with pytest.raises(SceneError) as info:
        read_scene(path)
    text = assert_one_line_error(info.value, path)
    assert info.value.field == field, text
    assert problem in text, text


def test_duplicate_requirement_names(tmp_path):
    doc = _req_doc()
    doc["requirements"].append({"name": "Zone", "level": "detect"})
    path = write_doc(tmp_path, doc, "toml")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert info.value.field == "requirements[1].name" and "only in case" in str(info.value)


def test_pedestrians_requirement_without_pedestrians(tmp_path):
    doc = copy.deepcopy(base_doc())
    del doc["pedestrians"]
    doc["requirements"] = [{"name": "people", "level": "recognise", "pedestrians": True}]
    path = write_doc(tmp_path, doc, "toml")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert info.value.field == "requirements[0].pedestrians" and "no pedestrians" in str(info.value)


def test_missing_level(tmp_path):
    doc = _req_doc()
    del doc["requirements"][0]["level"]
    path = write_doc(tmp_path, doc, "toml")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert info.value.field == "requirements[0].level" and "missing required" in str(info.value)


def test_zone_with_no_ground_sample_is_one_line_exit_2(tmp_path, capsys):
    # Wholly on the building's roof (buildings[0] covers x 10-14, y 2-6): no ground sample to meet.
    path = write_doc(tmp_path, _req_doc(polygon=[[10.5, 2.5], [13.5, 2.5], [13.5, 5.5]]), "toml")
    rc, out, err = run_main(capsys, "evaluate", path)
    assert_bad_input(rc, err, "requirements[0].polygon", "no ground sample")
    assert out == ""


def test_bad_requirement_on_the_command_line_is_exit_2(tmp_path, capsys):
    path = write_doc(tmp_path, _req_doc(level="spot"), "toml")
    for command in (["evaluate", path], ["solve", path]):
        rc, out, err = run_main(capsys, *command)
        assert_bad_input(rc, err, "requirements[0].level", "not a DORI level")


def test_evaluate_json_lists_every_requirement(capsys):
    import json

    rc, out, _ = run_main(capsys, "evaluate", INTERSECTION, "--json")
    assert rc == 0
    doc = json.loads(out)
    rows = doc["requirements"]
    assert [r["name"] for r in rows] == ["crossing", "door", "north-street", "east-street", "pedestrians"]
    assert set(rows[0]) >= {"name", "level", "px_per_m", "weight", "min_share", "samples", "share", "met", "reachable"}
    assert rows[4]["samples"] == 4 and rows[1]["level"] == "identify" and rows[1]["px_per_m"] == 250.0
    assert all(0.0 <= r["share"] <= r["reachable"] + 1e-12 <= 1.0 + 1e-12 for r in rows)
    assert all(r["met"] == (r["share"] >= r["min_share"]) for r in rows)


# --------------------------------------------------------------------------
# the experiment (reduced; docs/results/requirements is the full run)
# --------------------------------------------------------------------------

def test_protocol_zones_are_seeded_and_off_the_buildings():
    from ptz3d.experiments.protocol import protocol_scene
    from ptz3d.experiments.requirements import protocol_requirements

    scene = protocol_scene("buildings", 3)
    zones = protocol_requirements(scene, 3)
    assert zones == protocol_requirements(scene, 3)
    assert [z.level for z in zones] == ["identify", "recognise", "observe", "detect"]
    for z in zones[:3]:
        (x0, y0), (x1, y1) = z.polygon[0], z.polygon[2]
        for b in scene.buildings:
            bx, by = b.corner
            assert x1 <= bx or bx + b.size[0] <= x0 or y1 <= by or by + b.size[1] <= y0, z.name


@pytest.mark.slow
def test_experiment_requirements_writes_its_tables(tmp_path, capsys):
    import csv

    out = tmp_path / "req"
    rc, stdout, _ = run_main(capsys, "experiment", "requirements", "--kinds", "empty", "--seeds", "1",
                             "--iterations", "2", "-o", out)
    assert rc == 0 and "local-search / today" in stdout
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} == {"runs.csv", "tables.md", "scores.png"}
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["scene"], r["method"]) for r in rows] == [
        (s, m) for s in ("sample-intersection-requirements", "protocol-empty-0")
        for m in ("today", "local-search", "greedy", "pq-vpf")]
    for r in rows:
        shares = [float(v) for k, v in r.items() if k.startswith("share:") and v]
        assert shares and all(0.0 <= x <= 1.0 for x in shares)
    tables = (out / "tables.md").read_text()
    assert "## Each requirement against its ceiling" in tables and "| protocol-empty-0 | gate | identify |" in tables


def test_scene_check_lists_the_requirements_and_refuses_an_empty_zone(tmp_path, capsys):
    rc, out, _ = run_main(capsys, "scene", "check", INTERSECTION)
    assert rc == 0
    assert ("5 requirements: crossing (recognise, 400 samples), door (identify, 36 samples), north-street "
            "(observe, 1200 samples), east-street (detect, 2000 samples), pedestrians (recognise, 4 pedestrians)") in out
    path = write_doc(tmp_path, _req_doc(polygon=[[10.5, 2.5], [13.5, 2.5], [13.5, 5.5]]), "toml")
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert_bad_input(rc, err, "requirements[0].polygon", "no ground sample")



def test_scene_check_counts_the_requirements_by_level_past_the_named_zones(tmp_path, capsys):
    # 30 zones on the base scene's 1 m grid (past MAX_NAMED_ZONES = 24): 20 one-cell squares at recognise,
    # x in [i + 0.1, i + 0.9] (each holds the centre i + 0.5), and 10 two-cell strips at observe.
    doc = base_doc()
    doc["requirements"] = (
        [{"name": f"r{i}", "level": "recognise", "polygon": [[i + 0.1, 0.1], [i + 0.9, 0.1], [i + 0.9, 0.9], [i + 0.1, 0.9]]}
         for i in range(20)]
        + [{"name": f"o{i}", "level": "observe", "polygon": [[i + 0.1, 8.1], [i + 1.9, 8.1], [i + 1.9, 8.9], [i + 0.1, 8.9]]}
           for i in range(0, 20, 2)])
    rc, out, _ = run_main(capsys, "scene", "check", write_doc(tmp_path, doc, "toml"))
    assert rc == 0
    assert "30 requirements: 20 at recognise (1 sample each), 10 at observe (2 samples each); --json lists each" in out
    rc, out, _ = run_main(capsys, "scene", "check", write_doc(tmp_path, doc, "toml"), "--json")
    assert len(json.loads(out)["requirements"]) == 30

def _long_street(seed: int = 0) -> Scene:
    """Six cameras 55 m apart along a 480 m street: far enough that most cannot see each other's ground."""
    rng = np.random.default_rng(seed)
    cams = tuple(PTZCamera(name=f"C{i}", position=(20.0 + 55.0 * i, float(rng.uniform(5, 35)), 6.0),
                           tilt=math.radians(30), pan=float(rng.uniform(0, 2 * np.pi))) for i in range(6))
    reqs = (Requirement(name="all", px_per_m=25.0, level="detect", min_share=0.32),
            Requirement(name="a", px_per_m=62.5, level="observe", polygon=((100, 5), (180, 5), (180, 30), (100, 30))),
            Requirement(name="b", px_per_m=125.0, level="recognise", polygon=((300, 10), (330, 10), (330, 30), (300, 30))))
    return Scene("long", (480.0, 40.0), 1.0, cameras=cams, requirements=reqs)


def test_share_reach_bounds_what_any_pose_of_a_camera_adds():
    problem = _problem(_long_street())
    state = RequirementCounts(problem, [None] * len(problem.cameras), 0.5)
    bound = state.share_reach(problem.cameras)
    rng = np.random.default_rng(1)
    for i, cam in enumerate(problem.cameras):
        for _ in range(8):
            pose = cam.with_ptz(pan=rng.uniform(0, 2 * np.pi), tilt=rng.uniform(0.02, 1.5), zoom=rng.uniform(1, 20))
            shares = problem.requirement_score([pose]).shares
            assert np.all(np.array(shares) <= bound[i] + 1e-12), (cam.name, shares, bound[i])
    # C1 at x = 20 m, full zoom: detect reaches 886 m (the whole street), observe 354 m (zone a), recognise 177 m (not zone b).
    assert bound[0].tolist() == [1.0, 1.0, 0.0]


def test_skipping_settled_cameras_is_exact_on_a_long_street():
    problem = _problem(_long_street())
    a = solve(problem, "local-search")
    b = solve(problem, "local-search", skip_settled=False)
    assert [(c.pan, c.tilt, c.zoom) for c in a.cameras] == [(c.pan, c.tilt, c.zoom) for c in b.cameras]
