"""``ptz3d scene check`` reports every error of a file at once; other commands report the first in one line.

A hand-written file with several independent mistakes: ``scene check`` prints
one ``ptz3d: error: <file>: <field>: <problem>; <fix>`` line per mistake, in
file order, and exits 2. A refused field is not reported again by the checks
that depend on it. Past :data:`ptz3d.defaults.MAX_SCENE_ERRORS` the check stops.
Also here: the bounds that turn silently wrong values into errors (camera
height, zoom range, an integer too long to parse).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import run_main
from ptz3d import defaults
from ptz3d.errors import SceneError, SceneErrors
from ptz3d.files.scene_file import read_scene

HEAD = 'version = 1\n[scene]\nname = "all"\nsize = [20.0, 10.0]\ninterval = 1.0\n'

# Six independent mistakes, one per section of the file.
SIX_MISTAKES = """version = 1
[scene]
name = "six"
size = [20.0, 10.0]
interval = 1.0
colour = "red"

[[buildings]]
corner = [10.0, 2.0]
size = [4.0, 0.0, 5.0]

[[targets]]
position = [30.0, 5.0]
radius = 1.0

[[cameras]]
name = "C1"
position = [2.0, 2.0, 6.0]
tilt = 95.0

[[cameras]]
name = "C2"
position = [18.0, 8.0, 6.0]
zoom_range = [1.0, 1e9]

[[cameras]]
name = "c2"
position = [3.0, 8.0, 6.0]
"""
SIX_FIELDS = ["scene.colour", "buildings[0].size", "targets[0].position", "cameras[0].tilt",
              "cameras[1].zoom_range", "cameras[2].name"]


def error_fields(err: str, path: Path) -> list[str]:
    """The field of each ``ptz3d: error: <path>: <field>: ...`` line of stderr."""
    prefix = f"ptz3d: error: {path}: "
    lines = err.splitlines()
    assert all(line.startswith(prefix) for line in lines), err
    return [line[len(prefix):].split(": ", 1)[0] for line in lines]


def test_scene_check_lists_every_error_in_file_order(tmp_path, capsys):
    path = tmp_path / "six.toml"
    path.write_text(SIX_MISTAKES, encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert rc == 2 and out == ""
    assert error_fields(err, path) == SIX_FIELDS
    assert "'c2' differs from cameras[1].name 'C2' only in case" in err
    assert "the maximum zoom 1e+09 is above 1000" in err


@pytest.mark.parametrize("command", [["evaluate"], ["evaluate", "--json"], ["scene", "check", "--json"]])
def test_other_commands_print_the_first_error_and_the_count(tmp_path, capsys, command):
    path = tmp_path / "six.toml"
    path.write_text(SIX_MISTAKES, encoding="utf-8")
    rc, out, err = run_main(capsys, *command[:2], path, *command[2:]) if command[0] == "scene" else \
        run_main(capsys, command[0], path, *command[1:])
    assert rc == 2 and out == ""
    if command[0] == "scene":
        assert len(err.splitlines()) == 6
    else:
        assert err.count("\n") == 1
        assert err.startswith(f"ptz3d: error: {path}: scene.colour: unknown key")
        assert err.endswith(f"(and 5 more; run ptz3d scene check {path})\n"), err


def test_the_exception_holds_the_list_and_keeps_the_first_field(tmp_path):
    path = tmp_path / "six.toml"
    path.write_text(SIX_MISTAKES, encoding="utf-8")
    with pytest.raises(SceneErrors) as info:
        read_scene(path)
    err = info.value
    assert isinstance(err, SceneError) and err.field == "scene.colour" and not err.truncated
    assert [e.field for e in err.errors] == SIX_FIELDS
    assert all(isinstance(e, SceneError) and "\n" not in str(e) for e in err.errors)


@pytest.mark.parametrize("text, fields", [
    # An ROI refused: no "outside the ROI" for the target, pedestrian and camera that lie in [0, 20] x [0, 10].
    pytest.param(HEAD.replace("size = [20.0, 10.0]", "size = [20.0, -10.0]")
                 + "[[targets]]\nposition = [5.0, 5.0]\nradius = 1.0\n[[pedestrians]]\nposition = [30.0, 5.0]\n"
                 + '[[cameras]]\nname = "C1"\nposition = [25.0, 5.0, 6.0]\n',
                 ["scene.size"], id="size-refused"),
    # A zoom_range refused: the zoom is not compared with it.
    pytest.param(HEAD + '[[cameras]]\nname = "C1"\nposition = [2.0, 2.0, 6.0]\nzoom = 3.0\nzoom_range = [5.0, 2.0]\n',
                 ["cameras[0].zoom_range"], id="zoom-range-refused"),
    # A position of the wrong type: no ROI, height or building check of it.
    pytest.param(HEAD + "[[buildings]]\ncorner = [0.0, 0.0]\nsize = [5.0, 5.0, 5.0]\n"
                 + '[[cameras]]\nname = "C1"\nposition = "up there"\n',
                 ["cameras[0].position"], id="position-wrong-type"),
    # A building refused: a camera inside its (bad) box is not reported against it.
    pytest.param(HEAD + "[[buildings]]\ncorner = [0.0, 0.0]\nsize = [5.0, 5.0, -5.0]\n"
                 + '[[cameras]]\nname = "C1"\nposition = [2.0, 2.0, 3.0]\n',
                 ["buildings[0].size"], id="building-refused"),
    # Two bad camera names: reported once each, and not compared for duplicates.
    pytest.param(HEAD + '[[cameras]]\nname = "a/b"\nposition = [2.0, 2.0, 6.0]\n'
                 '[[cameras]]\nname = "a/b"\nposition = [3.0, 2.0, 6.0]\n',
                 ["cameras[0].name", "cameras[1].name"], id="names-refused"),
])
def test_no_cascade_from_a_refused_field(tmp_path, capsys, text, fields):
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert rc == 2
    assert error_fields(err, path) == fields, err


def test_the_check_stops_at_the_limit(tmp_path, capsys):
    n = defaults.MAX_SCENE_ERRORS + 5
    path = tmp_path / "many.toml"
    path.write_text(HEAD + "".join(f'[[cameras]]\nname = "../C{i}"\nposition = [2.0, 2.0, 6.0]\n' for i in range(n)),
                    encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert rc == 2
    lines = err.splitlines()
    assert len(lines) == defaults.MAX_SCENE_ERRORS + 1
    assert error_fields("\n".join(lines[:-1]), path) == [f"cameras[{i}].name" for i in range(defaults.MAX_SCENE_ERRORS)]
    assert lines[-1] == f"ptz3d: error: {path}: stopped after {defaults.MAX_SCENE_ERRORS} errors; fix these and check again"
    rc, out, err = run_main(capsys, "evaluate", path)
    assert err.count("\n") == 1 and f"(and {defaults.MAX_SCENE_ERRORS - 1}+ more; run ptz3d scene check" in err


# --------------------------------------------------------------------------
# silently wrong values, now refused
# --------------------------------------------------------------------------

@pytest.mark.parametrize("camera, field, words", [
    pytest.param("position = [2.0, 2.0, 1e7]", "cameras[0].position", f"above the highest mount ptz3d models ({defaults.MAX_CAMERA_HEIGHT:g} m)",
                 id="camera-1e7-m-up"),
    pytest.param("position = [2.0, 2.0, 6.0]\nzoom_range = [1.0, 1e9]", "cameras[0].zoom_range",
                 f"the maximum zoom 1e+09 is above {defaults.MAX_ZOOM:g}", id="zoom-range-1e9"),
])
def test_implausible_mounts_and_lenses_are_refused(tmp_path, capsys, camera, field, words):
    path = tmp_path / "scene.toml"
    path.write_text(HEAD + f'[[cameras]]\nname = "C1"\n{camera}\n', encoding="utf-8")
    rc, out, err = run_main(capsys, "evaluate", path)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"ptz3d: error: {path}: {field}: ") and words in err, err


def test_the_bounds_themselves_are_allowed(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(HEAD + f'[[cameras]]\nname = "C1"\nposition = [2.0, 2.0, {defaults.MAX_CAMERA_HEIGHT!r}]\n'
                    f"zoom_range = [1.0, {defaults.MAX_ZOOM!r}]\n", encoding="utf-8")
    cam = read_scene(path).cameras[0]
    assert cam.position[2] == defaults.MAX_CAMERA_HEIGHT and cam.zoom_range[1] == defaults.MAX_ZOOM


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_a_5001_digit_integer_is_one_line(tmp_path, capsys, suffix):
    """json.loads and tomllib raise a bare ValueError past Python's 4,300-digit limit."""
    path = tmp_path / f"scene{suffix}"
    digits = "9" * 5001
    if suffix == ".json":
        path.write_text('{"version": 1, "scene": {"size": [20.0, 10.0], "interval": %s}}' % digits, encoding="utf-8")
    else:
        path.write_text(HEAD.replace("interval = 1.0", f"interval = {digits}"), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"ptz3d: error: {path}: not valid ") and "an integer has too many digits" in err, err
    assert len(err) < 400


def test_json_names_with_escapes_round_trip_the_check(tmp_path, capsys):
    """A JSON scene whose names are valid but not ASCII passes (the rule refuses only what it states)."""
    path = tmp_path / "scene.json"
    path.write_text(json.dumps({"version": 1, "scene": {"name": "Süd", "size": [20.0, 10.0], "interval": 1.0},
                                "cameras": [{"name": "Kamera-Süd", "position": [2.0, 2.0, 6.0]}]}), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert rc == 0, err
