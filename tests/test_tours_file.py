""":mod:`ptz3d.files.tours`: reading a tours.json against its scene (degrees in, radians out), writing it back, and
each bad field refused with one line that names the file and the field."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from ptz3d.errors import SceneError
from ptz3d.files.scene_file import read_scene
from ptz3d.files.tours import (POSITION_TOL_M, CameraTour, TourStop, Tours, read_tours, tours_document,
                               tours_json)

SCENE = """version = 1
[scene]
name = "corner"
size = [40.0, 40.0]
interval = 1.0

[[cameras]]
name = "C1"
position = [5.0, 5.0, 8.0]
zoom_range = [1.0, 20.0]

[[cameras]]
name = "C2"
position = [30.0, 30.0, 8.0]
"""

DOC = {
    "cycle_s": 60.0,
    "scene": "/somewhere/scene.toml",
    "cameras": [
        {"name": "C1", "position": [5.0, 5.0, 8.0],
         "stops": [{"pan": 30.0, "tilt": 20.0, "zoom": 2.0, "dwell_s": 12.5, "move_s": 0.8},
                   {"pan": -90.0, "tilt": 45.0, "zoom": 1.0, "dwell_s": 20.0, "move_s": 1.2},
                   {"pan": 400.0, "tilt": 90.0, "zoom": 20.0, "dwell_s": 0.0, "move_s": 2.0}]},
        {"name": "C2", "position": [30.0, 30.0, 8.0],
         "stops": [{"pan": 200.0, "tilt": 60.0, "zoom": 2.0, "dwell_s": 60.0, "move_s": 0.0}]},
    ],
    "requirements": [{"name": "entrance", "time_share": 0.7, "seen_per_cycle": 0.95,
                      "gap_s": {"median": 10.0, "p95": 40.0, "max": 55.0}},
                     {"name": "never-seen", "time_share": 0.1, "seen_per_cycle": 0.5,
                      "gap_s": {"median": 20.0, "p95": None, "max": None}},
                     {"name": "unreachable", "time_share": 0.0, "seen_per_cycle": 0.0, "gap_s": None}],
    "method": "the patrol may add keys; they are ignored",
}


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE, encoding="utf-8")
    return read_scene(path)


def _write(tmp_path: Path, doc) -> Path:
    path = tmp_path / "tours.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return path


def test_read_converts_degrees_to_radians_and_keeps_the_order(tmp_path, scene):
    tours = read_tours(_write(tmp_path, DOC), scene)
    assert tours.cycle_s == 60.0 and tours.scene == "/somewhere/scene.toml" and tours.names == ("C1", "C2")
    c1 = tours.camera("C1")
    assert c1.position == (5.0, 5.0, 8.0)
    assert [s.pan for s in c1.stops] == pytest.approx([math.radians(30.0), math.radians(270.0), math.radians(40.0)])
    assert [s.tilt for s in c1.stops] == pytest.approx([math.radians(20.0), math.radians(45.0), math.radians(90.0)])
    assert [(s.zoom, s.dwell_s, s.move_s) for s in c1.stops] == [(2.0, 12.5, 0.8), (1.0, 20.0, 1.2), (20.0, 0.0, 2.0)]
    assert c1.duration_s == pytest.approx(36.5) and not c1.holds_still
    assert tours.camera("C2").holds_still
    gaps = {r.name: r.gap_s for r in tours.requirements}
    assert (gaps["entrance"].median, gaps["entrance"].p95, gaps["entrance"].max) == (10.0, 40.0, 55.0)
    assert gaps["never-seen"].median == 20.0 and gaps["never-seen"].max == math.inf  # null: a sample never seen
    assert gaps["unreachable"] is None
    with pytest.raises(KeyError):
        tours.camera("C3")


def test_written_tours_read_back_equal(tmp_path, scene):
    tours = read_tours(_write(tmp_path, DOC), scene)
    (tmp_path / "again").mkdir()
    again = read_tours(_write(tmp_path / "again", tours_json(tours)), scene)
    assert again.cameras == tours.cameras and again.requirements == tours.requirements
    assert (again.cycle_s, again.scene) == (tours.cycle_s, tours.scene)
    assert tours_document(again)["cameras"][0]["stops"][1]["pan"] == pytest.approx(270.0)


def test_a_position_within_a_centimetre_is_the_scene_camera(tmp_path, scene):
    doc = copy.deepcopy(DOC)
    doc["cameras"][0]["position"] = [5.0 + 0.6 * POSITION_TOL_M, 5.0, 8.0 - 0.6 * POSITION_TOL_M]  # 8.5 mm off
    assert read_tours(_write(tmp_path, doc), scene).camera("C1").position == (5.0, 5.0, 8.0)


def test_requirements_may_be_left_out_and_the_scene_null(tmp_path, scene):
    doc = copy.deepcopy(DOC)
    del doc["requirements"]
    doc["scene"] = None
    tours = read_tours(_write(tmp_path, doc), scene)
    assert tours.requirements == () and tours.scene is None


def test_a_share_a_rounding_past_one_is_one(tmp_path, scene):
    doc = copy.deepcopy(DOC)
    doc["requirements"][0]["seen_per_cycle"] = 1.0000000000000004  # a sum of floats, as ptz3d patrol may write it
    assert read_tours(_write(tmp_path, doc), scene).requirements[0].seen_per_cycle == 1.0


def test_a_subset_of_the_cameras_is_fine(tmp_path, scene):
    doc = copy.deepcopy(DOC)
    del doc["cameras"][1]
    assert read_tours(_write(tmp_path, doc), scene).names == ("C1",)


def _set(path, value):
    """A mutation of DOC: set the value at ``path`` (keys and indices)."""
    def apply(doc):
        obj = doc
        for key in path[:-1]:
            obj = obj[key]
        obj[path[-1]] = value
    return apply


def _delete(path):
    def apply(doc):
        obj = doc
        for key in path[:-1]:
            obj = obj[key]
        del obj[path[-1]]
    return apply


STOP = ("cameras", 0, "stops", 1)
BAD = {
    # another scene
    "unknown-camera": (_set(("cameras", 1, "name"), "C9"), "cameras[1].name", "not in"),
    "moved-2-cm": (_set(("cameras", 0, "position"), [5.02, 5.0, 8.0]), "cameras[0].position", "0.02 m"),
    "moved-up": (_set(("cameras", 1, "position"), [30.0, 30.0, 12.0]), "cameras[1].position", "over 1 cm"),
    # the timing
    "dwell-negative": (_set(STOP + ("dwell_s",), -1.0), "cameras[0].stops[1].dwell_s", "outside [0, cycle_s 60]"),
    "dwell-over-cycle": (_set(STOP + ("dwell_s",), 61.0), "cameras[0].stops[1].dwell_s", "outside [0, cycle_s 60]"),
    "move-negative": (_set(STOP + ("move_s",), -0.5), "cameras[0].stops[1].move_s", "below 0"),
    "tour-over-cycle": (_set(STOP + ("dwell_s",), 50.0), "cameras[0].stops", "longer than cycle_s"),
    "cycle-zero": (_set(("cycle_s",), 0.0), "cycle_s", "positive"),
    "cycle-string": (_set(("cycle_s",), "60"), "cycle_s", "not a finite number"),
    "cycle-missing": (_delete(("cycle_s",)), "cycle_s", "missing"),
    # the stops
    "pan-missing": (_delete(STOP + ("pan",)), "cameras[0].stops[1].pan", "missing"),
    "tilt-null": (_set(STOP + ("tilt",), None), "cameras[0].stops[1].tilt", "not a finite number"),
    "zoom-bool": (_set(STOP + ("zoom",), True), "cameras[0].stops[1].zoom", "not a finite number"),
    "tilt-outside-range": (_set(STOP + ("tilt",), 95.0), "cameras[0].stops[1].tilt", "tilt_range"),
    "zoom-outside-range": (_set(STOP + ("zoom",), 25.0), "cameras[0].stops[1].zoom", "zoom_range"),
    "stop-not-object": (_set(STOP, [1, 2, 3]), "cameras[0].stops[1]", "not an object"),
    "stops-empty": (_set(("cameras", 0, "stops"), []), "cameras[0].stops", "at least one stop"),
    "stops-not-list": (_set(("cameras", 0, "stops"), {"pan": 1}), "cameras[0].stops", "not a list"),
    # the cameras
    "camera-twice": (_set(("cameras", 1, "name"), "C1"), "cameras[1].name", "listed twice"),
    "name-number": (_set(("cameras", 0, "name"), 3), "cameras[0].name", "not a string"),
    "position-two-values": (_set(("cameras", 0, "position"), [5.0, 5.0]), "cameras[0].position", "[x, y, z]"),
    "position-nan-string": (_set(("cameras", 0, "position"), [5.0, "NaN", 8.0]), "cameras[0].position[1]", "finite"),
    "cameras-empty": (_set(("cameras",), []), "cameras", "empty"),
    "cameras-missing": (_delete(("cameras",)), "cameras", "missing"),
    "scene-not-string": (_set(("scene",), 1), "scene", "not a string"),
    # the requirements
    "requirements-not-list": (_set(("requirements",), {"name": "x"}), "requirements", "not a list"),
    "share-over-one": (_set(("requirements", 0, "time_share"), 1.5), "requirements[0].time_share", "[0, 1]"),
    "seen-missing": (_delete(("requirements", 0, "seen_per_cycle")), "requirements[0].seen_per_cycle", "missing"),
    "gap-negative": (_set(("requirements", 0, "gap_s", "p95"), -3.0), "requirements[0].gap_s.p95", "below 0"),
    "gap-missing": (_delete(("requirements", 0, "gap_s", "max")), "requirements[0].gap_s.max", "missing"),
    "gaps-not-object": (_set(("requirements", 0, "gap_s"), 3.0), "requirements[0].gap_s", "not an object"),
    "requirement-name-empty": (_set(("requirements", 1, "name"), ""), "requirements[1].name", "name"),
}


@pytest.mark.parametrize("bad", BAD)
def test_each_bad_field_is_one_line_naming_the_file_and_the_field(tmp_path, scene, bad):
    mutate, field, words = BAD[bad]
    doc = copy.deepcopy(DOC)
    mutate(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(SceneError) as err:
        read_tours(path, scene)
    text = str(err.value)
    assert text.startswith(f"{path}: {field}: "), text
    assert words in text and "\n" not in text and ";" in text  # problem; fix


@pytest.mark.parametrize("text, words", [("{not json", "not a JSON"), ("[1, 2]", "not an object"),
                                         ('{"cycle_s": NaN}', "not a finite number")])
def test_a_file_that_is_not_a_tours_object_is_refused(tmp_path, scene, text, words):
    with pytest.raises(SceneError, match=words):
        read_tours(_write(tmp_path, text), scene)


def test_a_missing_file_is_refused(tmp_path, scene):
    with pytest.raises(SceneError, match="no such file"):
        read_tours(tmp_path / "nope.json", scene)


def test_the_dataclasses_refuse_what_the_file_may_not_hold():
    with pytest.raises(ValueError):
        TourStop(pan=0.0, tilt=0.0, zoom=1.0, dwell_s=-1.0, move_s=0.0)
    with pytest.raises(ValueError):
        TourStop(pan=float("nan"), tilt=0.0, zoom=1.0, dwell_s=1.0, move_s=0.0)
    with pytest.raises(ValueError):
        CameraTour(name="C1", position=(0.0, 0.0, 1.0), stops=())
    with pytest.raises(ValueError):
        Tours(cycle_s=0.0, scene="s", cameras=())
    assert TourStop(pan=3 * math.pi, tilt=0.0, zoom=1.0, dwell_s=1.0, move_s=0.0).pan == pytest.approx(math.pi)
