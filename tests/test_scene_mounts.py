"""Scene files' camera models and mounts (``ptz3d plan``): round trips, and one test per class of bad input.

The bad-input tests start from a small valid document (degrees, as in a file),
change one thing, write it as JSON (the reader checks TOML and JSON alike once
parsed), and expect a SceneErrors with one error on the named field whose text
holds a fix (``problem; fix``).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.errors import SceneError, SceneErrors
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import scene_to_dict, write_scene
from ptz3d.scene import CameraModel, Mount

from conftest import run_main


def base_doc() -> dict[str, Any]:
    """20 m x 10 m, one box building (x 10-14, y 2-6, 5 m high), two models, two mounts, two cameras."""
    return {
        "version": 1,
        "scene": {"name": "mounts", "size": [20.0, 10.0], "interval": 1.0},
        "buildings": [{"corner": [10.0, 2.0], "size": [4.0, 4.0, 5.0]}],
        "camera_models": [
            {"name": "Wide", "hfov": 90.0, "resolution": [1920, 1080], "zoom_range": [1.0, 4.0],
             "tilt_range": [10.0, 90.0], "cost": 2.5},
            {"name": "Tele", "hfov": 40.0, "zoom_range": [1.0, 30.0]},
        ],
        "mounts": [
            {"name": "roof", "position": [12.0, 4.0, 6.0], "cost": 3.0, "models": ["Tele"]},
            {"name": "pole", "ground": [2.0, 8.0], "height": 8.0},
        ],
        "cameras": [
            {"name": "C1", "position": [2.0, 2.0, 6.0], "tilt": 30.0, "zoom": 2.0, "model": "Wide"},
            {"name": "C2", "position": [18.0, 8.0, 6.0], "pan": 180.0, "tilt": 45.0},
        ],
    }


def errors_of(tmp_path: Path, doc: dict[str, Any]) -> list[SceneError]:
    """Every error reading ``doc`` gives (it must give some)."""
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(SceneErrors) as info:
        read_scene(path)
    assert "\n" not in str(info.value)
    return info.value.errors


def only_error(tmp_path: Path, doc: dict[str, Any], field: str, *words: str) -> str:
    """The one error of ``doc``: on ``field``, with a fix after ``; ``, holding every word."""
    errors = errors_of(tmp_path, doc)
    assert [e.field for e in errors] == [field], [str(e) for e in errors]
    problem = errors[0].problem
    assert "; " in problem and problem.split("; ", 1)[1].strip(), problem
    for w in words:
        assert w in problem, problem
    return problem


def changed(*keys_and_value: Any) -> dict[str, Any]:
    """base_doc() with doc[k1][k2]... = value (or that key removed, for value ``...``)."""
    *keys, value = keys_and_value
    doc = base_doc()
    node = doc
    for k in keys[:-1]:
        node = node[k]
    if value is ...:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return doc


# --------------------------------------------------------------------------
# what is read, and round trips
# --------------------------------------------------------------------------

def test_models_mounts_and_a_camera_of_a_model_read_in_radians(tmp_path):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(base_doc()), encoding="utf-8")
    scene = read_scene(path)
    wide, tele = scene.camera_models
    assert wide == CameraModel("Wide", math.radians(90.0), (1920, 1080), (1.0, 4.0),
                               (math.radians(10.0), math.radians(90.0)), 2.5)
    # The keys a model leaves out take a camera's defaults.
    assert tele.resolution == defaults.RESOLUTION and tele.cost == 1.0
    assert tele.tilt_range == tuple(math.radians(t) for t in defaults.TILT_RANGE_DEG)
    assert scene.mounts == (Mount("roof", position=(12.0, 4.0, 6.0), cost=3.0, models=("Tele",)),
                            Mount("pole", ground=(2.0, 8.0), height=8.0))
    assert all(m.kind == "scene" for m in scene.mounts)
    c1, c2 = scene.cameras
    assert c1.model == "Wide" and c2.model is None
    assert (c1.hfov, c1.resolution, c1.zoom_range, c1.tilt_range) == (wide.hfov, wide.resolution, wide.zoom_range, wide.tilt_range)
    assert c2.hfov == math.radians(defaults.HFOV_DEG) and c2.zoom_range == defaults.ZOOM_RANGE


@pytest.mark.parametrize("suffix", ["toml", "json"])
def test_round_trip_of_models_mounts_and_a_camera_of_a_model(tmp_path, suffix):
    path = tmp_path / "in.json"
    path.write_text(json.dumps(base_doc()), encoding="utf-8")
    scene = read_scene(path)
    out = write_scene(scene, tmp_path / f"out.{suffix}")
    text = out.read_text(encoding="utf-8")
    doc = tomllib.loads(text) if suffix == "toml" else json.loads(text)
    c1, c2 = doc["cameras"]
    assert c1["model"] == "Wide" and not {"hfov", "resolution", "zoom_range", "tilt_range"} & set(c1)
    assert "model" not in c2 and c2["hfov"] == defaults.HFOV_DEG
    assert doc["mounts"][0] == {"name": "roof", "position": [12.0, 4.0, 6.0], "cost": 3.0, "models": ["Tele"]}
    assert doc["mounts"][1] == {"name": "pole", "ground": [2.0, 8.0], "height": 8.0, "cost": 1.0}
    assert doc["camera_models"][0]["hfov"] == 90.0 and doc["camera_models"][1]["cost"] == 1.0
    back = read_scene(out)
    assert back.camera_models == scene.camera_models
    assert back.mounts == scene.mounts
    assert back.cameras == scene.cameras


def test_a_scene_without_models_or_mounts_writes_neither_section():
    scene = read_scene(Path(__file__).resolve().parents[1] / "assets" / "sample_plaza.toml")
    doc = scene_to_dict(scene)
    assert "camera_models" not in doc and "mounts" not in doc
    assert all("model" not in c and "hfov" in c for c in doc["cameras"])


def test_a_camera_whose_lens_left_its_model_is_written_so_that_the_reader_refuses_it(tmp_path):
    path = tmp_path / "in.json"
    path.write_text(json.dumps(base_doc()), encoding="utf-8")
    scene = read_scene(path)
    c1 = scene.cameras[0]
    moved = PTZCamera(**{**{f: getattr(c1, f) for f in c1.__dataclass_fields__}, "hfov": math.radians(50.0)})
    doc = scene_to_dict(scene.with_cameras([moved, scene.cameras[1]]))
    assert doc["cameras"][0]["hfov"] == 50.0 and "resolution" not in doc["cameras"][0]
    only_error(tmp_path, doc, "cameras[0].hfov", "differs from camera_models[0] (Wide: 90)")


def test_mounts_and_no_cameras(tmp_path):
    doc = changed("cameras", ...)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    scene = read_scene(path)
    assert scene.cameras == () and len(scene.mounts) == 2


def test_a_camera_key_equal_to_its_models_is_accepted(tmp_path):
    doc = changed("cameras", 0, "hfov", 90.0)
    doc["cameras"][0]["resolution"] = [1920, 1080]
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert read_scene(path).cameras[0].hfov == math.radians(90.0)


def test_a_mount_may_share_a_cameras_name(tmp_path):
    doc = changed("mounts", 0, "name", "C1")
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert read_scene(path).mounts[0].name == "C1"


# --------------------------------------------------------------------------
# bad input: one test per class
# --------------------------------------------------------------------------

def test_a_camera_naming_an_unknown_model(tmp_path):
    only_error(tmp_path, changed("cameras", 0, "model", "Zoom"), "cameras[0].model",
               "unknown model 'Zoom'", "use one of: Wide, Tele")


def test_a_camera_naming_a_model_in_a_scene_without_models(tmp_path):
    doc = changed("camera_models", ...)
    del doc["mounts"][0]["models"]
    only_error(tmp_path, doc, "cameras[0].model", "unknown model 'Wide'", "add a [[camera_models]] entry")


def test_a_mount_listing_an_unknown_model(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "models", ["Tele", "Fish"]), "mounts[0].models",
               "unknown model 'Fish'", "use one of: Wide, Tele")


def test_a_mount_listing_a_model_twice(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "models", ["Tele", "Tele"]), "mounts[0].models", "twice")


def test_an_empty_models_list(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "models", []), "mounts[0].models", "is empty", "remove models")


def test_models_that_are_not_a_list_of_names(tmp_path):
    errors = errors_of(tmp_path, changed("mounts", 0, "models", "Tele"))
    assert [(e.field, e.problem) for e in errors] == [("mounts[0].models", 'expected a list of names (strings), got "Tele"')]


@pytest.mark.parametrize("second", ["roof", "ROOF"])
def test_duplicate_mount_names(tmp_path, second):
    only_error(tmp_path, changed("mounts", 1, "name", second), "mounts[1].name", "give every mount its own name")


def test_duplicate_model_names(tmp_path):
    doc = base_doc()
    doc["camera_models"].append({"name": "wide"})
    only_error(tmp_path, doc, "camera_models[2].name", "differs from camera_models[0].name 'Wide' only in case")


@pytest.mark.parametrize("section", ["mounts", "camera_models"])
def test_an_unsafe_name(tmp_path, section):
    # mounts[0] lists the model by its new name: a refused model is reported once, not again where it is named.
    doc = changed(section, 1, "name", "../x")
    doc["mounts"][0]["models"] = ["../x"] if section == "camera_models" else ["Tele"]
    only_error(tmp_path, doc, f"{section}[1].name", "..")


@pytest.mark.parametrize("section", ["mounts", "camera_models"])
def test_a_name_left_out(tmp_path, section):
    doc = changed(section, 1, "name", ...)
    del doc["mounts"][0]["models"]
    only_error(tmp_path, doc, f"{section}[1].name", "missing required field")


def test_position_and_ground_both(tmp_path):
    doc = changed("mounts", 0, "ground", [12.0, 4.0])
    only_error(tmp_path, doc, "mounts[0].ground", "not both", "remove ground, or remove position")


def test_neither_position_nor_ground(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "position", ...), "mounts[0].position",
               "give position = [x, y, z]", "or ground = [x, y] with height")


def test_height_without_ground(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "height", 4.0), "mounts[0].height", "applies to a pole", "remove it")


def test_ground_without_height(tmp_path):
    only_error(tmp_path, changed("mounts", 1, "height", ...), "mounts[1].height", "missing", "give the pole's height")


@pytest.mark.parametrize("height", [0.0, -2.0, defaults.MAX_CAMERA_HEIGHT + 1.0])
def test_a_pole_height_out_of_range(tmp_path, height):
    only_error(tmp_path, changed("mounts", 1, "height", height), "mounts[1].height", "is outside (0, 1000] m")


@pytest.mark.parametrize("key, value", [("position", [25.0, 4.0, 6.0]), ("ground", [2.0, -1.0])])
def test_a_mount_outside_the_roi(tmp_path, key, value):
    i = 0 if key == "position" else 1
    only_error(tmp_path, changed("mounts", i, key, value), f"mounts[{i}].{key}",
               "lies outside the ROI [0, 20] x [0, 10]", "move the mount inside")


def test_a_mount_position_inside_a_box_building(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "position", [12.0, 4.0, 3.0]), "mounts[0].position",
               "is inside buildings[0]", "above the roof (z > 5)")


def test_a_pole_foot_inside_a_buildings_footprint(tmp_path):
    only_error(tmp_path, changed("mounts", 1, "ground", [11.0, 3.0]), "mounts[1].ground",
               "inside buildings[0]'s footprint", "a pole stands on open ground", "move its foot")


@pytest.mark.parametrize("z", [0.0, -1.0])
def test_a_mount_at_or_below_the_flat_ground(tmp_path, z):
    only_error(tmp_path, changed("mounts", 0, "position", [2.0, 4.0, z]), "mounts[0].position",
               "is not above the ground", "give z > 0")


def test_a_mount_above_the_highest_mount_modelled(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "position", [2.0, 4.0, 1500.0]), "mounts[0].position",
               "above the highest mount")


def test_a_mount_at_or_below_a_heightmaps_top(tmp_path):
    heights = np.zeros((10, 20))
    heights[:, 0:3] = 4.0  # x in [0, 3): a 4 m bank along the west edge
    np.save(tmp_path / "ground.npy", heights)
    doc = changed("scene", "size", ...)
    doc["scene"]["heightmap"] = "ground.npy"
    doc["cameras"][0]["position"] = [5.0, 2.0, 6.0]
    doc["mounts"][0]["position"] = [1.0, 4.0, 3.0]
    only_error(tmp_path, doc, "mounts[0].position", "at or below the heightmap's top (4.00 m", "raise it above 4.00 m")
    # A pole's foot on the bank is fine: its height counts from the ground there.
    doc["mounts"][0]["position"] = [1.0, 4.0, 5.0]
    doc["mounts"][1]["ground"] = [1.0, 8.0]
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert read_scene(path).mounts[1].ground == (1.0, 8.0)


@pytest.mark.parametrize("section, i", [("camera_models", 0), ("mounts", 1)])
@pytest.mark.parametrize("cost", [0.0, -1.0])
def test_a_cost_that_is_not_positive(tmp_path, section, i, cost):
    only_error(tmp_path, changed(section, i, "cost", cost), f"{section}[{i}].cost", "is not positive", "> 0")


@pytest.mark.parametrize("key, value, shown", [
    ("hfov", 60.0, "60 differs from camera_models[0] (Wide: 90)"),
    ("resolution", [1280, 960], "[1280, 960] differs from camera_models[0] (Wide: [1920, 1080])"),
    ("zoom_range", [1.0, 20.0], "[1, 20] differs from camera_models[0] (Wide: [1, 4])"),
    ("tilt_range", [0.0, 90.0], "[0, 90] differs from camera_models[0] (Wide: [10, 90])"),
])
def test_a_camera_key_that_differs_from_its_model(tmp_path, key, value, shown):
    problem = only_error(tmp_path, changed("cameras", 0, key, value), f"cameras[0].{key}", shown)
    assert problem.endswith("remove it (the model gives it) or remove model")


def test_a_cameras_zoom_outside_its_models_range(tmp_path):
    only_error(tmp_path, changed("cameras", 0, "zoom", 6.0), "cameras[0].zoom", "outside zoom_range [1, 4]")


@pytest.mark.parametrize("key, value, words", [
    ("hfov", 200.0, "outside (0, 180) degrees"),
    ("zoom_range", [0.5, 4.0], "not an interval within [1, inf)"),
    ("tilt_range", [-100.0, 90.0], "not an interval within [-90, 90]"),
    ("resolution", [40000, 1080], "larger than 16384 pixels"),
])
def test_a_models_lens_is_checked_like_a_cameras_and_reported_once(tmp_path, key, value, words):
    # Camera C1 takes the refused model: it is skipped, not reported again.
    only_error(tmp_path, changed("camera_models", 0, key, value), f"camera_models[0].{key}", words)


def test_every_problem_comes_together(tmp_path):
    doc = base_doc()
    doc["mounts"][0]["cost"] = 0.0
    doc["mounts"][1]["ground"] = [30.0, 8.0]
    doc["camera_models"][1]["cost"] = -1.0
    doc["cameras"][1]["model"] = "Nope"
    fields = [e.field for e in errors_of(tmp_path, doc)]
    assert fields == ["camera_models[1].cost", "mounts[0].cost", "mounts[1].ground", "cameras[1].model"]


def test_unknown_keys_list_the_sections_keys(tmp_path):
    only_error(tmp_path, changed("mounts", 0, "z", 1.0), "mounts[0].z",
               "use one of: name, position, ground, height, cost, models")


# --------------------------------------------------------------------------
# the command line
# --------------------------------------------------------------------------

def test_scene_check_passes_a_scene_with_mounts_and_refuses_a_bad_one(tmp_path, capsys):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(base_doc()), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", good)
    assert rc == 0, err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(changed("mounts", 0, "models", ["Fish"])), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", bad)
    assert rc == 2
    assert "mounts[0].models" in out + err and "unknown model 'Fish'" in out + err
