"""Scene files: round trips, atomic writes, and one test per class of bad input.

The bad-input tests start from a small valid document (a Python dict, degrees as
in a file), change one thing, write it as TOML or JSON text with the helpers
below (independent of ptz3d's own writer), and expect a one-line SceneError that
names the file and the field.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path
from typing import Any, Callable

import pytest

from ptz3d.experiments.protocol import protocol_scene
from ptz3d.errors import SceneError
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import write_scene
from ptz3d.scene import Scene

ASSET = Path(__file__).resolve().parents[1] / "assets" / "sample_plaza.toml"

CAMERA_FLOAT_FIELDS = ("pan", "tilt", "zoom", "hfov")
CAMERA_VECTOR_FIELDS = ("position", "zoom_range", "tilt_range")


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------

def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v).__name__)


def to_toml(doc: dict[str, Any]) -> str:
    """A scene document as TOML text: top-level scalars, [tables], [[arrays of tables]]."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, (dict, list))]
    for key, value in doc.items():
        if isinstance(value, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list):
            for table in value:
                lines += ["", f"[[{key}]]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def to_json(doc: dict[str, Any]) -> str:
    """JSON text; NaN and inf are written as the non-standard NaN / Infinity tokens."""
    return json.dumps(doc, indent=2, allow_nan=True) + "\n"


def write_doc(tmp_path: Path, doc: dict[str, Any], fmt: str, stem: str = "scene") -> Path:
    path = tmp_path / f"{stem}.{fmt}"
    path.write_text(to_toml(doc) if fmt == "toml" else to_json(doc), encoding="utf-8")
    return path


def base_doc() -> dict[str, Any]:
    """A small valid scene: 20 m x 10 m, one building, one target, one pedestrian, two cameras."""
    return {
        "version": 1,
        "scene": {"name": "base", "size": [20.0, 10.0], "interval": 1.0},
        "buildings": [{"corner": [10.0, 2.0], "size": [4.0, 4.0, 5.0]}],
        "targets": [{"position": [5.0, 5.0], "radius": 2.0}],
        "pedestrians": [{"position": [6.0, 8.0]}],
        "cameras": [
            {"name": "C1", "position": [2.0, 2.0, 6.0], "pan": 0.0, "tilt": 30.0, "zoom": 2.0},
            {"name": "C2", "position": [18.0, 8.0, 6.0], "pan": 180.0, "tilt": 45.0},
        ],
    }


def setv(*keys_and_value: Any) -> Callable[[dict], None]:
    """A mutation that sets doc[k1][k2]... = value."""
    *keys, value = keys_and_value

    def mutate(doc: dict) -> None:
        node = doc
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return mutate


def delete(*keys: Any) -> Callable[[dict], None]:
    """A mutation that removes doc[k1][k2]...."""
    def mutate(doc: dict) -> None:
        node = doc
        for k in keys[:-1]:
            node = node[k]
        del node[keys[-1]]
    return mutate


def setv_doc(*keys_and_value: Any) -> dict[str, Any]:
    doc = base_doc()
    setv(*keys_and_value)(doc)
    return doc


def assert_one_line_error(err: SceneError, path: Path) -> str:
    text = str(err)
    assert "\n" not in text and "\r" not in text, f"error text is not one line: {text!r}"
    assert path.name in text, text
    assert text.startswith(str(path)), text
    return text


def assert_close(a: Any, b: Any, what: str) -> None:
    if isinstance(a, (tuple, list)):
        assert len(a) == len(b), what
        for i, (x, y) in enumerate(zip(a, b)):
            assert math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12), f"{what}[{i}]: {x!r} != {y!r}"
    else:
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12), f"{what}: {a!r} != {b!r}"


def assert_scenes_equal(a: Scene, b: Scene) -> None:
    """Field by field; `source` (where each was read from) is left out."""
    assert a.name == b.name
    assert_close(a.size, b.size, "size")
    assert_close(a.interval, b.interval, "interval")
    assert a.mesh == b.mesh
    assert a.up == b.up
    assert a.units == b.units
    assert_close(a.origin, b.origin, "origin")
    assert a.buildings == b.buildings
    assert a.targets == b.targets
    assert a.pedestrians == b.pedestrians
    assert len(a.cameras) == len(b.cameras)
    for ca, cb in zip(a.cameras, b.cameras):
        assert ca.name == cb.name
        for f in CAMERA_FLOAT_FIELDS:
            assert_close(getattr(ca, f), getattr(cb, f), f"{ca.name}.{f}")
        for f in CAMERA_VECTOR_FIELDS:
            assert_close(getattr(ca, f), getattr(cb, f), f"{ca.name}.{f}")
        assert tuple(ca.resolution) == tuple(cb.resolution)
        assert ca.panorama == cb.panorama
        assert_close(ca.pano_yaw_offset, cb.pano_yaw_offset, f"{ca.name}.pano_yaw_offset")


# --------------------------------------------------------------------------
# round trips and atomic writes
# --------------------------------------------------------------------------

def test_sample_plaza_reads():
    scene = read_scene(ASSET)
    assert scene.name == "sample-plaza"
    assert scene.size == (80.0, 60.0)
    assert (len(scene.buildings), len(scene.targets), len(scene.pedestrians), len(scene.cameras)) == (2, 2, 3, 6)
    c6 = scene.cameras[5]
    assert c6.name == "C6" and c6.zoom == 1.5
    assert math.isclose(c6.pan, math.radians(270.0)) and math.isclose(c6.tilt, math.radians(45.0))
    assert scene.pedestrians[0].name == "P1" and scene.pedestrians[1].heading == 180.0


@pytest.mark.parametrize("suffix", ["toml", "json"])
def test_round_trip_sample_plaza(tmp_path, suffix):
    original = read_scene(ASSET)
    out = write_scene(original, tmp_path / f"plaza.{suffix}")
    if suffix == "json":
        json.loads(out.read_text(encoding="utf-8"))  # really JSON
    back = read_scene(out)
    assert_scenes_equal(original, back)
    assert back.source == out


def test_round_trip_sample_plaza_toml_and_json_agree(tmp_path):
    original = read_scene(ASSET)
    a = read_scene(write_scene(original, tmp_path / "a.toml"))
    b = read_scene(write_scene(original, tmp_path / "b.json"))
    assert_scenes_equal(a, b)


@pytest.mark.parametrize("suffix", ["toml", "json"])
def test_round_trip_protocol_scene(tmp_path, suffix):
    original = protocol_scene("buildings", 7)
    back = read_scene(write_scene(original, tmp_path / f"protocol.{suffix}"))
    assert len(back.buildings) == 3 and len(back.cameras) == 20
    assert_scenes_equal(original, back)


def test_round_trip_mesh_scene_written_elsewhere(tmp_path):
    """A mesh scene written to another folder takes its mesh and panoramas along (hard
    links at their paths relative to the original scene), and is read back the same;
    one written beside the mesh keeps a relative path and brings nothing."""
    original = read_scene(ASSET.parent / "intersection.toml")
    out = tmp_path / "out"
    elsewhere = write_scene(original, out / "scene.toml")
    back = read_scene(elsewhere)
    assert back.mesh == out / "intersection.glb" and Path(back.mesh).read_bytes() == Path(original.mesh).read_bytes()
    text = elsewhere.read_text(encoding="utf-8")
    assert 'mesh = "intersection.glb"' in text and str(ASSET.parent) not in text  # no absolute path
    for old, new in zip(original.cameras, back.cameras):
        rel = Path(old.panorama).relative_to(ASSET.parent)  # intersection_panoramas/C1.jpg
        assert Path(new.panorama) == out / rel
        assert Path(new.panorama).read_bytes() == Path(old.panorama).read_bytes()
    assert dataclasses.replace(back, mesh=original.mesh, source=original.source,
                               cameras=original.cameras) == original  # nothing else changed
    again = write_scene(back, out / "again.toml")  # its files already lie in the folder: nothing is brought twice
    assert read_scene(again).mesh == back.mesh
    copy_of_mesh = tmp_path / "meshes" / "intersection.glb"
    copy_of_mesh.parent.mkdir()
    copy_of_mesh.write_bytes(Path(original.mesh).read_bytes())
    beside = write_scene(dataclasses.replace(original, mesh=str(copy_of_mesh), cameras=()), tmp_path / "beside.toml")
    assert 'mesh = "meshes/intersection.glb"' in beside.read_text(encoding="utf-8")
    assert Path(read_scene(beside).mesh) == copy_of_mesh.resolve()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["beside.toml", "meshes", "out"]


def test_a_gltf_written_elsewhere_brings_its_buffers(tmp_path):
    """A .gltf names its buffers: written to another folder, they come along, at the same place relative to it."""
    import trimesh

    src = tmp_path / "src"
    (src / "m").mkdir(parents=True)
    box = trimesh.creation.box(extents=(4.0, 4.0, 4.0))
    box.apply_translation((10.0, 10.0, 2.0))
    box.export(src / "m" / "box.gltf")  # writes m/gltf_buffer_*.bin beside it
    buffers = sorted(p.name for p in (src / "m").iterdir() if p.suffix == ".bin")
    assert buffers
    (src / "scene.toml").write_text('version = 1\n[scene]\nsize = [20.0, 20.0]\ninterval = 1.0\nmesh = "m/box.gltf"\n')
    written = write_scene(read_scene(src / "scene.toml"), tmp_path / "out" / "scene.toml")
    assert sorted(p.name for p in (tmp_path / "out" / "m").iterdir()) == sorted(["box.gltf", *buffers])
    back = read_scene(written)
    from ptz3d.mesh import load_mesh

    assert load_mesh(back.mesh).volume == pytest.approx(64.0)  # the buffers were found: 4 m cube
    # The mesh just loaded: its resources are known without a second load.
    import ptz3d.mesh

    def no_second_load(*args, **kwargs):
        raise AssertionError("the mesh was loaded again")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ptz3d.mesh.trimesh, "load", no_second_load)
        assert sorted(p.name for p in ptz3d.mesh.mesh_resources(back.mesh)) == sorted(buffers)


def test_write_is_atomic_no_temp_files(tmp_path):
    scene = read_scene(ASSET)
    for name in ("plaza.toml", "plaza.json"):
        write_scene(scene, tmp_path / name)
        write_scene(scene, tmp_path / name)  # overwriting an existing file too
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plaza.json", "plaza.toml"]


def test_failed_write_leaves_no_temp_files(tmp_path):
    target = tmp_path / "scene.toml"
    target.mkdir()  # a directory where the file should go: the final rename fails
    with pytest.raises(OSError):
        write_scene(read_scene(ASSET), target)
    assert [p.name for p in tmp_path.iterdir()] == ["scene.toml"]
    assert target.is_dir() and not any(target.iterdir())


# --------------------------------------------------------------------------
# valid edge cases
# --------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_base_document_is_valid(tmp_path, fmt):
    scene = read_scene(write_doc(tmp_path, base_doc(), fmt))
    assert [c.name for c in scene.cameras] == ["C1", "C2"]
    assert math.isclose(scene.cameras[0].tilt, math.radians(30.0))


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_camera_on_building_roof_is_valid(tmp_path, fmt):
    doc = base_doc()
    doc["cameras"][0]["position"] = [12.0, 4.0, 5.5]  # footprint [10, 14] x [2, 6], height 5
    scene = read_scene(write_doc(tmp_path, doc, fmt))
    assert scene.cameras[0].position == (12.0, 4.0, 5.5)


def test_sample_plaza_roof_camera_is_valid():
    scene = read_scene(ASSET)
    town_hall = scene.buildings[0]
    c6 = scene.cameras[5]
    assert town_hall.contains_xy(c6.position[0], c6.position[1])
    assert c6.position[2] > town_hall.size[2]


# --------------------------------------------------------------------------
# bad input: one case per class, each with the field it must name
# --------------------------------------------------------------------------

BAD_DOCS = [
    # unknown keys
    pytest.param("toml", setv("colour", "red"), "colour", "unknown key", id="unknown-key-top-level"),
    pytest.param("toml", setv("scene", "colour", "red"), "scene.colour", "unknown key", id="unknown-key-scene"),
    pytest.param("json", setv("cameras", 0, "focus", 1.0), "cameras[0].focus", "unknown key", id="unknown-key-camera"),
    # wrong types
    pytest.param("toml", setv("cameras", 0, "tilt", "30"), "cameras[0].tilt", "expected a number", id="wrong-type-string-for-number"),
    pytest.param("json", setv("scene", "interval", True), "scene.interval", "expected a number", id="wrong-type-bool-for-number"),
    # missing required fields
    pytest.param("toml", delete("scene", "size"), "scene.size", "missing required", id="missing-scene-size"),
    pytest.param("json", delete("cameras", 0, "position"), "cameras[0].position", "missing required", id="missing-camera-position"),
    # non-finite numbers
    pytest.param("toml", setv("cameras", 0, "pan", float("nan")), "cameras[0].pan", "not a finite number", id="nan-toml"),
    pytest.param("json", setv("cameras", 0, "position", [2.0, float("nan"), 6.0]), "cameras[0].position", "not a finite number", id="nan-json"),
    pytest.param("toml", setv("scene", "size", [float("inf"), 10.0]), "scene.size", "not a finite number", id="inf-toml"),
    pytest.param("json", setv("scene", "interval", float("inf")), "scene.interval", "not a finite number", id="inf-json"),
    # sizes and intervals
    pytest.param("toml", setv("scene", "size", [-20.0, 10.0]), "scene.size", "negative size", id="negative-size"),
    pytest.param("toml", setv("scene", "interval", -1.0), "scene.interval", "not positive", id="negative-interval"),
    pytest.param("json", setv("scene", "interval", 0.0), "scene.interval", "not positive", id="zero-interval"),
    pytest.param("toml", setv("scene", "size", [20.0, 0.0]), "scene.size", "ROI is empty", id="empty-roi-size-zero"),
    pytest.param("json", setv("scene", "size", [20.0, 0.5]), "scene.size", "holds no sample", id="empty-roi-smaller-than-interval"),
    # cameras
    pytest.param("toml", setv("cameras", 0, "position", [12.0, 4.0, 3.0]), "cameras[0].position", "inside buildings[0]", id="camera-inside-building"),
    pytest.param("toml", setv("cameras", 0, "position", [12.0, 4.0, 5.0]), "cameras[0].position", "inside buildings[0]", id="camera-on-roof-surface"),
    pytest.param("json", setv("cameras", 1, "position", [25.0, 8.0, 6.0]), "cameras[1].position", "outside the ROI", id="camera-outside-roi"),
    pytest.param("toml", setv("cameras", 0, "position", [2.0, 2.0, 0.0]), "cameras[0].position", "not above the ground", id="camera-at-ground-z0"),
    pytest.param("json", setv("cameras", 0, "position", [2.0, 2.0, -1.0]), "cameras[0].position", "not above the ground", id="camera-below-ground"),
    pytest.param("toml", setv("cameras", 0, "tilt", 95.0), "cameras[0].tilt", "outside tilt_range", id="tilt-outside-default-range"),
    pytest.param("json", setv("cameras", 0, "tilt_range", [40.0, 60.0]), "cameras[0].tilt", "outside tilt_range", id="tilt-outside-given-range"),
    pytest.param("toml", setv("cameras", 0, "zoom", 25.0), "cameras[0].zoom", "outside zoom_range", id="zoom-above-range"),
    pytest.param("json", setv("cameras", 0, "zoom", 0.5), "cameras[0].zoom", "outside zoom_range", id="zoom-below-range"),
    pytest.param("toml", setv("cameras", 1, "name", "C1"), "cameras[1].name", "used twice", id="duplicate-camera-names"),
    pytest.param("json", setv("cameras", 1, "name", "c1"), "cameras[1].name", "only in case", id="camera-names-equal-but-for-case"),
    pytest.param("toml", setv("cameras", 0, "name", "../C1"), "cameras[0].name", "not a safe file name", id="camera-name-is-a-path"),
    pytest.param("json", setv("pedestrians", 0, "name", ""), "pedestrians[0].name", "not a safe file name", id="pedestrian-name-empty"),
    pytest.param("json", setv("scene", "name", "a\u0007b"), "scene.name", "control character", id="scene-name-control-character"),
    pytest.param("toml", setv("cameras", 0, "position", [2.0, 2.0, 1e7]), "cameras[0].position", "highest mount", id="camera-too-high"),
    pytest.param("json", setv("cameras", 0, "zoom_range", [1.0, 1e9]), "cameras[0].zoom_range", "maximum zoom", id="zoom-range-too-large"),
    pytest.param("toml", setv("cameras", 0, "panorama", "../../../../etc/passwd"), "cameras[0].panorama", "leaves the scene file's folder", id="panorama-leaves-folder"),
    pytest.param("toml", setv("cameras", 0, "panorama", "gone.jpg"), "cameras[0].panorama", "does not exist", id="panorama-missing"),
    # files the scene points to
    pytest.param("toml", setv("scene", "mesh", "no_such_mesh.glb"), "scene.mesh", "does not exist", id="mesh-missing"),
    # versions
    pytest.param("toml", setv("version", 2), "version", "unsupported version", id="unsupported-version"),
    pytest.param("json", delete("version"), "version", "missing required", id="missing-version"),
    # targets and buildings
    pytest.param("toml", setv("targets", 0, "radius", 0.0), "targets[0].radius", "not positive", id="target-radius-zero"),
    pytest.param("json", setv("targets", 0, "radius", -1.0), "targets[0].radius", "not positive", id="target-radius-negative"),
    pytest.param("toml", setv("buildings", 0, "size", [4.0, 0.0, 5.0]), "buildings[0].size", "size <= 0", id="building-size-zero"),
    pytest.param("json", setv("buildings", 0, "size", [4.0, 4.0, -5.0]), "buildings[0].size", "size <= 0", id="building-height-negative"),
]


@pytest.mark.parametrize("fmt, mutate, field, problem", BAD_DOCS)
def test_bad_document(tmp_path, fmt, mutate, field, problem):
    doc = copy.deepcopy(base_doc())
    mutate(doc)
    path = write_doc(tmp_path, doc, fmt)
    with pytest.raises(SceneError) as info:
        read_scene(path)
    err = info.value
    text = assert_one_line_error(err, path)
    assert err.field == field, text
    assert f": {field}: " in text, text
    assert problem in text, text


BAD_FILES = [
    pytest.param("garbage.toml", "this is := not toml {\n", "not valid TOML", id="garbage-toml"),
    pytest.param("garbage.json", "{not json, [\n", "not valid JSON", id="garbage-json"),
    pytest.param("toml-in.json", 'version = 1\n[scene]\nsize = [20.0, 10.0]\ninterval = 1.0\n', "not valid JSON", id="toml-text-with-json-suffix"),
    pytest.param("empty.toml", "", "empty", id="empty-file"),
    pytest.param("blank.json", "  \n\t\n   \n", "empty", id="whitespace-only-file"),
    pytest.param("list.json", "[1, 2, 3]\n", "top level must be a table", id="json-top-level-not-object"),
    pytest.param("missing.toml", None, "no such file", id="missing-file"),
]


@pytest.mark.parametrize("name, text, problem", BAD_FILES)
def test_bad_file(tmp_path, name, text, problem):
    path = tmp_path / name
    if text is not None:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    err = info.value
    text_ = assert_one_line_error(err, path)
    assert err.field == "", text_
    assert problem in text_, text_


def test_binary_file_is_a_scene_error(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert "not a text file" in assert_one_line_error(info.value, path)


def test_directory_is_not_a_scene_file(tmp_path):
    path = tmp_path / "dir.toml"
    path.mkdir()
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert "no such file" in assert_one_line_error(info.value, path)


# --------------------------------------------------------------------------
# inputs that once slipped through as tracebacks or broken files
# --------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_huge_integer_is_a_scene_error(tmp_path, fmt):
    path = write_doc(tmp_path, setv_doc("scene", "interval", 10 ** 400), fmt)
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert info.value.field == "scene.interval"


def test_unknown_key_with_newline_is_one_line(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text('version = 1\n[scene]\nsize = [20.0, 10.0]\ninterval = 1.0\n"a\\nb" = 1\n', encoding="utf-8")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert "\n" not in str(info.value)


def test_toml_round_trip_of_non_bmp_characters_and_quotes(tmp_path):
    """Names with control characters are refused (tests/test_untrusted_names.py); quotes and
    characters beyond the BMP are fine in a scene name, and a camera name takes the latter."""
    doc = base_doc()
    doc["scene"]["name"] = "plaza \U0001F4F7 \"q\" \\ 'a'"
    doc["cameras"][0]["name"] = "C\U0001F4F7"
    original = read_scene(write_doc(tmp_path, doc, "json"))
    back = read_scene(write_scene(original, tmp_path / "out.toml"))
    assert back.name == "plaza \U0001F4F7 \"q\" \\ 'a'"
    assert back.cameras[0].name == "C\U0001F4F7"


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_deeply_nested_input_is_a_scene_error(tmp_path, suffix):
    path = tmp_path / f"deep{suffix}"
    path.write_text("[" * 100_000 if suffix == ".json" else "a = " + "[" * 100_000, encoding="utf-8")
    with pytest.raises(SceneError, match="not valid"):
        read_scene(path)


def test_float_version_is_refused(tmp_path):
    with pytest.raises(SceneError) as info:
        read_scene(write_doc(tmp_path, base_doc() | {"version": 1.0}, "json"))
    assert info.value.field == "version"


# --------------------------------------------------------------------------
# heightmap scenes and ROI masks
# --------------------------------------------------------------------------

def heightmap_doc(tmp_path: Path) -> dict[str, Any]:
    """The base document on a heightmap: 10 x 20 cells of 1 m (as its size says),
    flat at 0 m but for a 3 m block in the north-west; an ROI mask beside it."""
    import numpy as np

    heights = np.zeros((10, 20))
    heights[0:2, 0:3] = 3.0  # file rows 0-1: the north edge, y in [8, 10)
    np.save(tmp_path / "ground.npy", heights)
    np.save(tmp_path / "roi.npy", np.ones((10, 20), dtype=bool))
    doc = base_doc()
    doc["scene"].update(heightmap="ground.npy", roi_mask="roi.npy")
    return doc


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_heightmap_scene_reads_and_round_trips(tmp_path, fmt):
    doc = heightmap_doc(tmp_path)
    del doc["scene"]["size"]  # derived from the heightmap's cells
    scene = read_scene(write_doc(tmp_path, doc, fmt))
    assert scene.size == (20.0, 10.0)
    assert scene.heightmap == (tmp_path / "ground.npy").resolve() and scene.mesh is None and scene.has_terrain
    assert scene.roi_mask == (tmp_path / "roi.npy").resolve() and scene.height_scale == 1.0
    out = write_scene(scene, tmp_path / f"out.{fmt}")
    text = out.read_text(encoding="utf-8")
    assert '"ground.npy"' in text and '"roi.npy"' in text and "mesh" not in text and "units" not in text
    back = read_scene(out)
    assert_scenes_equal(scene, back)
    assert (back.heightmap, back.height_scale, back.roi_mask) == (scene.heightmap, scene.height_scale, scene.roi_mask)
    # Written elsewhere: the files come along (hard links), named relative to the new file.
    far_dir = tmp_path / "sub" / "far"
    far = read_scene(write_scene(scene, far_dir / f"s.{fmt}"))
    assert (far.heightmap, far.roi_mask) == (far_dir / "ground.npy", far_dir / "roi.npy")
    assert far.heightmap.read_bytes() == scene.heightmap.read_bytes() and far.roi_mask.read_bytes() == scene.roi_mask.read_bytes()


def test_png_heightmap_with_height_scale(tmp_path):
    import numpy as np
    from PIL import Image

    Image.fromarray(np.full((10, 20), 150, dtype=np.uint16)).save(tmp_path / "h.png")
    doc = base_doc()
    doc["scene"].update(heightmap="h.png", height_scale=0.01)
    doc["cameras"][0]["position"] = [2.0, 2.0, 2.0]  # above the 1.5 m ground
    scene = read_scene(write_doc(tmp_path, doc, "toml"))
    assert scene.height_scale == 0.01
    assert "height_scale = 0.01" in write_scene(scene, tmp_path / "out.toml").read_text(encoding="utf-8")


def test_roi_mask_on_a_flat_scene_round_trips(tmp_path):
    import numpy as np

    np.save(tmp_path / "roi.npy", np.ones((10, 20)))
    doc = setv_doc("scene", "roi_mask", "roi.npy")
    scene = read_scene(write_doc(tmp_path, doc, "toml"))
    assert scene.roi_mask == (tmp_path / "roi.npy").resolve() and scene.heightmap is None and scene.mesh is None
    assert read_scene(write_scene(scene, tmp_path / "out.toml")).roi_mask == scene.roi_mask


def _write(name: str, make: Callable[[Path], None]) -> Callable[[Path, dict], None]:
    """A heightmap case: write the file ``name`` with ``make`` and point the heightmap at it."""
    def mutate(tmp_path: Path, doc: dict) -> None:
        make(tmp_path / name)
        doc["scene"]["heightmap"] = name
    return mutate


def _doc(*keys_and_value: Any) -> Callable[[Path, dict], None]:
    change = setv(*keys_and_value)
    return lambda tmp_path, doc: change(doc)


def _colour_png(p: Path) -> None:
    from PIL import Image

    Image.new("RGB", (20, 10), (200, 10, 10)).save(p)


def _nan_npy(p: Path) -> None:
    import numpy as np

    h = np.zeros((10, 20))
    h[4, 7] = np.nan
    np.save(p, h)


def _roi(shape: tuple[int, int], value: int = 1) -> Callable[[Path, dict], None]:
    def mutate(tmp_path: Path, doc: dict) -> None:
        import numpy as np

        np.save(tmp_path / "roi_bad.npy", np.full(shape, value))
        doc["scene"]["roi_mask"] = "roi_bad.npy"
    return mutate


def _outside(key: str, absolute: bool = False) -> Callable[[Path, dict], None]:
    def mutate(tmp_path: Path, doc: dict) -> None:
        # The scene file goes to inner/, with a copy of the other file beside it; ``key`` names the one outside.
        inner = tmp_path / "inner"
        inner.mkdir()
        for name in ("ground.npy", "roi.npy"):
            (inner / name).write_bytes((tmp_path / name).read_bytes())
        name = f"{'ground' if key == 'heightmap' else 'roi'}.npy"
        doc["scene"][key] = str(tmp_path / name) if absolute else f"../{name}"
    return mutate


BAD_HEIGHTMAP_DOCS = [
    pytest.param(_doc("scene", "heightmap", "no_such.npy"), "scene.heightmap", "does not exist", id="heightmap-missing"),
    pytest.param(_write("junk.png", lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n broken")), "scene.heightmap", "cannot read", id="heightmap-unreadable"),
    pytest.param(_write("colour.png", _colour_png), "scene.heightmap", "colour PNG", id="heightmap-colour-png"),
    pytest.param(_write("nan.npy", _nan_npy), "scene.heightmap", "NaN", id="heightmap-nan"),
    pytest.param(_doc("scene", "size", [20.0, 12.0]), "scene.size", "disagrees with the heightmap's 20 x 10 cells", id="heightmap-size-mismatch"),
    pytest.param(_doc("scene", "mesh", "ground.npy"), "scene.heightmap", "not both", id="heightmap-and-mesh"),
    pytest.param(_roi((9, 20)), "scene.roi_mask", "is 9 x 20 cells (rows x columns) but the grid is 10 x 20", id="roi-shape-mismatch"),
    pytest.param(_roi((10, 20), 0), "scene.roi_mask", "marks no cell", id="roi-empty"),
    pytest.param(_outside("heightmap"), "scene.heightmap", "leaves the scene file's folder", id="heightmap-leaves-folder"),
    pytest.param(_outside("roi_mask"), "scene.roi_mask", "leaves the scene file's folder", id="roi-leaves-folder"),
    pytest.param(_outside("heightmap", absolute=True), "scene.heightmap", "is an absolute path", id="heightmap-absolute"),
    pytest.param(_outside("roi_mask", absolute=True), "scene.roi_mask", "is an absolute path", id="roi-absolute"),
    pytest.param(_doc("scene", "height_scale", 0.0), "scene.height_scale", "not positive", id="height-scale-zero"),
    pytest.param(_doc("scene", "units", 0.01), "scene.units", "applies to a mesh file only", id="mesh-key-with-heightmap"),
    pytest.param(_doc("cameras", 0, "position", [1.0, 9.0, 2.5]), "cameras[0].position", "at or below the heightmap's top (3.00 m", id="camera-inside-heightmap-block"),
]


@pytest.mark.parametrize("mutate, field, problem", BAD_HEIGHTMAP_DOCS)
def test_bad_heightmap_document(tmp_path, mutate, field, problem):
    doc = heightmap_doc(tmp_path)
    mutate(tmp_path, doc)
    where = tmp_path / "inner" if (tmp_path / "inner").is_dir() else tmp_path
    path = write_doc(where, doc, "toml")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    err = info.value
    text = assert_one_line_error(err, path)
    assert err.field == field, text
    assert problem in text, text


def test_height_scale_without_heightmap_is_refused(tmp_path):
    path = write_doc(tmp_path, setv_doc("scene", "height_scale", 0.01), "json")
    with pytest.raises(SceneError) as info:
        read_scene(path)
    assert info.value.field == "scene.height_scale" and "applies to a heightmap only" in str(info.value)


def test_missing_size_without_heightmap_says_so(tmp_path):
    doc = base_doc()
    del doc["scene"]["size"]
    with pytest.raises(SceneError, match="missing required field.*heightmap"):
        read_scene(write_doc(tmp_path, doc, "toml"))
