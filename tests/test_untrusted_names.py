"""Names that become file names: one rule (ptz3d.files.names), applied where names are read.

Camera and pedestrian names of scene files, and the view names of ``pano extract
--poses``, become ``<name>.png``. Each hostile name below is refused where it is
read: exit code 2, one line on stderr naming the file and the field, and nothing
written anywhere (the files are built in ``tmp_path``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import run_main
from ptz3d import defaults
from ptz3d.files.names import check_file_name, first_case_clash

SCENE = (
    'version = 1\n[scene]\nname = "names"\nsize = [20.0, 10.0]\ninterval = 1.0\n'
    '[[cameras]]\nname = {c1}\nposition = [2.0, 2.0, 6.0]\n'
    '[[cameras]]\nname = {c2}\nposition = [18.0, 8.0, 6.0]\n'
)


def files_under(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def assert_refused(rc: int, out: str, err: str, path: Path, field: str, *words: str) -> None:
    """Exit 2, nothing on stdout, one stderr line ``ptz3d: error: <file>: <field>: ...`` holding ``words``."""
    assert rc == 2, err
    assert out == ""
    assert err.startswith(f"ptz3d: error: {path}: {field}: ") and err.count("\n") == 1, err
    assert "\x1b" not in err and "\x07" not in err, "a control character reached the terminal"
    for w in words:
        assert w in err, err


# --------------------------------------------------------------------------
# the rule itself: one hand-written name per class
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name, words", [
    pytest.param("", "empty", id="empty"),
    pytest.param("a" * (defaults.MAX_NAME_LENGTH + 1), f"over the limit of {defaults.MAX_NAME_LENGTH}", id="too-long"),
    pytest.param("/tmp/x/ABS", "separator '/'", id="absolute-path"),
    pytest.param("../../../tmp/x/escaped", "separator '/'", id="climbs-out"),
    pytest.param("a\\b", "separator '\\\\'", id="backslash"),
    pytest.param("..", "'..'", id="dot-dot"),
    pytest.param("a..b", "'..'", id="dot-dot-inside"),
    pytest.param(".", "'..' or is '.'", id="dot"),
    pytest.param(".hidden", "starts with '.'", id="hidden"),
    pytest.param("C1\n", "control character '\\n'", id="newline"),
    pytest.param("C\x1b[31m1", "control character '\\x1b'", id="escape-sequence"),
    pytest.param("C\u200b1", "control character '\\u200b'", id="zero-width-format-char"),
    pytest.param("a:b", "Windows forbids", id="colon"),
    pytest.param('a"b', "Windows forbids", id="quote"),
    pytest.param("a?", "Windows forbids", id="question-mark"),
    pytest.param("C1 ", "ends in a space", id="trailing-space"),
    pytest.param("C1.", "ends in a space or a dot", id="trailing-dot"),
    pytest.param("NUL", "device name", id="windows-device"),
    pytest.param("com1.cam", "device name", id="windows-device-with-suffix"),
])
def test_unsafe_names_are_refused_with_their_reason(name, words):
    problem = check_file_name(name)
    assert problem is not None and words in problem, problem


@pytest.mark.parametrize("name", ["C1", "cam-07_north", "P1.entrance", "C\U0001F4F7", "Kamera Süd 2",
                                  "a" * defaults.MAX_NAME_LENGTH])
def test_safe_names_pass(name):
    assert check_file_name(name) is None


def test_case_clash_finds_the_first_pair():
    assert first_case_clash(["C1", "C2", "c1", "C2"]) == (0, 2)
    assert first_case_clash(["Straße", "STRASSE"]) == (0, 1)  # casefold, not lower()
    assert first_case_clash(["C1", "C2"]) is None


# --------------------------------------------------------------------------
# scene files: camera, pedestrian and scene names
# --------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [
    pytest.param("/tmp/x/ABS", id="absolute"),
    pytest.param("../../../tmp/x/escaped", id="climbs-out"),
    pytest.param("", id="empty"),
])
def test_render_refuses_a_camera_name_that_is_a_path(tmp_path, capsys, bad):
    """The names that made render write /tmp/x/ABS.png, ../../../tmp/x/escaped.png and views/.png."""
    scene = tmp_path / "in" / "scene.toml"
    scene.parent.mkdir()
    scene.write_text(SCENE.format(c1=json.dumps(bad), c2='"C2"'), encoding="utf-8")
    for argv in (["render", scene, "-o", tmp_path / "out"], ["views", scene, "-o", tmp_path / "out"],
                 ["scene", "check", scene]):
        rc, out, err = run_main(capsys, *argv)
        assert_refused(rc, out, err, scene, "cameras[0].name", "not a safe file name")
    assert files_under(tmp_path) == ["in", "in/scene.toml"]
    assert not Path("/tmp/x/ABS.png").exists()


def test_camera_names_equal_but_for_case_are_refused(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE.format(c1='"Gate"', c2='"gATE"'), encoding="utf-8")
    rc, out, err = run_main(capsys, "evaluate", scene)
    assert_refused(rc, out, err, scene, "cameras[1].name", "differs from cameras[0].name 'Gate' only in case")
    assert files_under(tmp_path) == ["scene.toml"]


def test_pedestrian_names_are_checked_and_clash_with_defaults(tmp_path, capsys):
    """A pedestrian named 'p2' and the unnamed second one (default P2) would share files."""
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE.format(c1='"C1"', c2='"C2"')
                     + '[[pedestrians]]\nname = "p2"\nposition = [5.0, 5.0]\n[[pedestrians]]\nposition = [6.0, 5.0]\n',
                     encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert_refused(rc, out, err, scene, "pedestrians[1].name", "'P2' differs from pedestrians[0].name 'p2' only in case")
    scene.write_text(SCENE.format(c1='"C1"', c2='"C2"') + '[[pedestrians]]\nname = "a/b"\nposition = [5.0, 5.0]\n',
                     encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert_refused(rc, out, err, scene, "pedestrians[0].name", "separator '/'")
    assert files_under(tmp_path) == ["scene.toml"]


def test_scene_name_with_control_characters_is_refused_and_not_echoed_raw(tmp_path, capsys):
    scene = tmp_path / "scene.json"
    doc = {"version": 1, "scene": {"name": "plaza\x1b[2J\x07", "size": [20.0, 10.0], "interval": 1.0}}
    scene.write_text(json.dumps(doc), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert_refused(rc, out, err, scene, "scene.name", "control character '\\x1b'", "shown in titles")


# --------------------------------------------------------------------------
# poses files of pano extract
# --------------------------------------------------------------------------

@pytest.mark.parametrize("names, index, words", [
    pytest.param(["ok", "../../escaped"], 1, "separator '/'", id="climbs-out"),
    pytest.param(["ok", "bad\x1b"], 1, "control character", id="control-character"),
    pytest.param(["View", "view"], 1, "used twice", id="case-clash"),
    pytest.param([".hidden"], 0, "starts with '.'", id="hidden"),
])
def test_pano_extract_refuses_unsafe_pose_names(tmp_path, capsys, names, index, words):
    Image.fromarray(np.zeros((32, 64, 3), np.uint8)).save(tmp_path / "pano.png")
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps([{"name": n, "pan": 0.0, "tilt": 0.0, "size": [8, 6]} for n in names]), encoding="utf-8")
    rc, out, err = run_main(capsys, "pano", "extract", tmp_path / "pano.png", "--poses", poses, "-o", tmp_path / "views")
    assert rc == 2 and out == ""
    assert err.startswith(f"ptz3d: error: {poses}: [{index}]: name: ") and err.count("\n") == 1, err
    assert words in err and "\x1b" not in err, err
    assert files_under(tmp_path) == ["pano.png", "poses.json"]
