"""ptz3d.files.results: result.json written, and its PTZ read back onto a scene's cameras."""

import json
import math

import numpy as np
import pytest

from ptz3d.camera import PTZCamera
from ptz3d.errors import SceneError
from ptz3d.files.results import cameras_from_result, read_result, to_jsonable, write_result
from ptz3d.scene import Scene


def _scene():
    return Scene("s", (20.0, 20.0), 1.0, cameras=(PTZCamera("A", (1.0, 1.0, 10.0)), PTZCamera("B", (5.0, 5.0, 10.0))))


def test_to_jsonable_makes_numpy_plain():
    doc = to_jsonable({"a": np.float32(0.5), "b": (np.int64(2), np.arange(2)), "c": [np.bool_(True)]})
    assert doc == {"a": 0.5, "b": [2, [0, 1]], "c": [True]}
    assert json.dumps(doc)


def test_round_trip(tmp_path):
    rows = [{"name": "A", "pan": 45.0, "tilt": 30.0, "zoom": np.float64(2.0)}, {"name": "B", "pan": 90.0, "tilt": 60.0, "zoom": 1.0}]
    path = write_result(tmp_path / "out" / "result.json", {"cameras": rows, "coverage": np.float32(0.25)})
    assert path.read_text().endswith("}\n")
    assert set(read_result(path)) == {"A", "B"}
    a, b = cameras_from_result(_scene(), path)
    assert (a.name, b.name) == ("A", "B")
    assert math.isclose(a.pan, math.radians(45.0)) and math.isclose(a.tilt, math.radians(30.0)) and a.zoom == 2.0
    assert a.position == (1.0, 1.0, 10.0)


@pytest.mark.parametrize("text, problem", [
    ("{", "not a ptz3d result.json (JSONDecodeError)"),
    ('{"cams": []}', "not a ptz3d result.json (KeyError)"),
    ('{"cameras": [{"name": "A", "pan": 1, "tilt": 2, "zoom": 1}]}', "no camera 'B'"),
    ('{"cameras": [{"name": "A", "pan": 1, "tilt": 2}, {"name": "B", "pan": 1, "tilt": 2, "zoom": 1}]}',
     "not a ptz3d result.json (KeyError)"),
    ('{"cameras": [{"name": "A", "pan": "x", "tilt": 2, "zoom": 1}, {"name": "B", "pan": 1, "tilt": 2, "zoom": 1}]}',
     "not a ptz3d result.json (ValueError)"),
])
def test_bad_files_are_one_line_scene_errors(tmp_path, text, problem):
    path = tmp_path / "r.json"
    path.write_text(text)
    with pytest.raises(SceneError) as err:
        cameras_from_result(_scene(), path)
    assert str(err.value).startswith(f"{path}: {problem}") and "\n" not in str(err.value)


def test_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError, match="not a ptz3d result.json"):
        read_result(tmp_path / "nope.json")
