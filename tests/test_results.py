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
     "cameras[0].zoom: missing"),
    ('{"cameras": [{"name": "A", "pan": "x", "tilt": 2, "zoom": 1}, {"name": "B", "pan": 1, "tilt": 2, "zoom": 1}]}',
     'cameras[0].pan: "x" is not a finite number'),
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


# --------------------------------------------------------------------------
# a result is applied only to the scene it was made for, and only with sane values
# --------------------------------------------------------------------------

SCENE_TEXT = ('version = 1\n[scene]\nname = "r"\nsize = [20.0, 20.0]\ninterval = 1.0\n'
              '[[cameras]]\nname = "C1"\nposition = [{x}, 5.0, 3.0]\nresolution = [16, 12]\npanorama = "c1.png"\n')


def _views_site(folder, x: float = 5.0):
    """A scene with one camera and its (flat grey) panorama, in ``folder``."""
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((32, 64, 3), 128, np.uint8)).save(folder / "c1.png")
    path = folder / "scene.toml"
    path.write_text(SCENE_TEXT.format(x=x), encoding="utf-8")
    return path


def _run(capsys, *argv):
    from ptz3d.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_the_result_of_a_solve_applies_to_its_scene_and_to_the_solved_copy(tmp_path, capsys):
    """`render OUT/scene.toml --result OUT/result.json` after `solve -o OUT`: the paths differ, the cameras do not."""
    from ptz3d.files.scene_file import read_scene

    scene = _views_site(tmp_path / "site")
    rc, _, err = _run(capsys, "solve", scene, "--method", "initial", "-o", tmp_path / "out")
    assert rc == 0, err
    for given in (scene, tmp_path / "out" / "scene.toml"):
        cams = cameras_from_result(read_scene(given), tmp_path / "out" / "result.json")
        assert [c.name for c in cams] == ["C1"]
        rc, _, err = _run(capsys, "views", given, "--result", tmp_path / "out" / "result.json", "-o", tmp_path / "views")
        assert rc == 0, err


def test_a_result_of_another_scene_is_refused(tmp_path, capsys):
    """Same camera names, another place: applying it silently gave wrong views."""
    other = _views_site(tmp_path / "other", x=15.0)
    rc, _, err = _run(capsys, "solve", other, "--method", "initial", "-o", tmp_path / "out")
    assert rc == 0, err
    scene = _views_site(tmp_path / "site", x=5.0)
    result = tmp_path / "out" / "result.json"
    rc, out, err = _run(capsys, "views", scene, "--result", result, "-o", tmp_path / "views")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"ptz3d: error: --result: {result}: scene_file: made for {other.resolve()}"), err
    assert "solve this scene again, or pass the scene the result was made for" in err
    assert not (tmp_path / "views").exists()


def test_a_result_with_other_cameras_is_refused(tmp_path):
    path = tmp_path / "r.json"
    path.write_text(json.dumps({"cameras": [{"name": n, "pan": 0, "tilt": 45, "zoom": 1} for n in ("A", "B", "Z")]}))
    with pytest.raises(SceneError, match="camera 'Z' is not in the scene; solve this scene again"):
        cameras_from_result(_scene(), path)


@pytest.mark.parametrize("row, field, words", [
    pytest.param({"pan": 0, "tilt": "high", "zoom": 1}, "cameras[0].tilt", '"high" is not a finite number', id="tilt-high"),
    pytest.param({"pan": 0, "tilt": 200, "zoom": 1}, "cameras[0].tilt", "200 is outside camera C1's tilt_range [0, 90]", id="tilt-200"),
    pytest.param({"pan": float("nan"), "tilt": 45, "zoom": 1}, "cameras[0].pan", "nan is not a finite number", id="pan-nan"),
    pytest.param({"pan": 0, "tilt": 45, "zoom": 1e6}, "cameras[0].zoom", "outside camera C1's zoom_range [1, 20]", id="zoom-1e6"),
    pytest.param({"pan": 0, "tilt": True, "zoom": 1}, "cameras[0].tilt", "true is not a finite number", id="tilt-bool"),
])
def test_bad_values_in_a_result_name_their_field(tmp_path, capsys, row, field, words):
    scene = _views_site(tmp_path / "site")
    result = tmp_path / "result.json"
    result.write_text(json.dumps({"scene_file": str(scene), "cameras": [{"name": "C1"} | row]}), encoding="utf-8")
    rc, out, err = _run(capsys, "views", scene, "--result", result, "-o", tmp_path / "views")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"ptz3d: error: --result: {result}: {field}: ") and words in err, err
    assert not (tmp_path / "views").exists()
