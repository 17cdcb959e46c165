"""Camera speeds: a move's time by hand (the slowest axis), the scene file's keys, their defaults and refusals."""

from __future__ import annotations

import math

import pytest

from ptz3d import defaults
from ptz3d.camera import PTZCamera, move_time
from ptz3d.errors import SceneErrors
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import scene_to_dict, write_scene

R = math.radians


def camera(**kw) -> PTZCamera:
    return PTZCamera("C", (0.0, 0.0, 10.0), **kw)


def test_a_move_takes_its_slowest_axis():
    cam = camera()                       # 120 deg/s pan, 90 deg/s tilt, 4 s through zoom 1-20
    # Pan 350 -> 10 is 20 degrees the short way round: 1/6 s; tilt 30 -> 60: 1/3 s; zoom 1 -> 1.
    assert move_time(cam, (R(350), R(30), 1.0), (R(10), R(60), 1.0)) == pytest.approx(1.0 / 3.0)
    # Pan 0 -> 180: 1.5 s beats tilt and a zoom of a quarter of the range (1 s).
    assert move_time(cam, (0.0, R(30), 1.0), (R(180), R(30), 5.75)) == pytest.approx(1.5)
    # The whole zoom range: 4 s.
    assert move_time(cam, (0.0, R(30), 1.0), (0.0, R(30), 20.0)) == pytest.approx(4.0)
    assert move_time(cam, (R(5), R(30), 3.0), (R(5), R(30), 3.0)) == 0.0


def test_a_fixed_lens_has_no_zoom_time():
    cam = camera(zoom_range=(2.0, 2.0), zoom=2.0, pan_speed=R(50), tilt_speed=R(25))
    assert move_time(cam, (0.0, R(10), 2.0), (R(100), R(20), 2.0)) == pytest.approx(2.0)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_a_camera_refuses_speeds_that_are_not_positive_and_finite(value):
    with pytest.raises(ValueError, match="pan_speed must be a positive finite number"):
        camera(pan_speed=value)


SCENE = """version = 1
[scene]
size = [50.0, 50.0]
interval = 1.0
[[camera_models]]
name = "fast"
pan_speed = 300.0
tilt_speed = 200.0
zoom_time = 2.5
[[cameras]]
name = "A"
position = [10.0, 10.0, 8.0]
model = "fast"
[[cameras]]
name = "B"
position = [20.0, 10.0, 8.0]
{extra}
"""


def test_speeds_are_read_in_degrees_and_a_model_gives_them(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.format(extra="pan_speed = 45.0"))
    scene = read_scene(path)
    a, b = scene.cameras
    assert (a.pan_speed, a.tilt_speed, a.zoom_time) == pytest.approx((R(300), R(200), 2.5))
    assert b.pan_speed == pytest.approx(R(45))
    assert (b.tilt_speed, b.zoom_time) == pytest.approx((R(defaults.TILT_SPEED_DEG_S), defaults.ZOOM_TIME_S))
    doc = scene_to_dict(scene)
    assert doc["camera_models"][0]["pan_speed"] == pytest.approx(300.0)
    assert doc["cameras"][1]["pan_speed"] == pytest.approx(45.0)
    assert "tilt_speed" not in doc["cameras"][1]          # the defaults are not written
    write_scene(scene, tmp_path / "back.toml")
    back = read_scene(tmp_path / "back.toml")
    for c, d in zip(back.cameras, scene.cameras):
        assert (c.pan_speed, c.tilt_speed, c.zoom_time) == pytest.approx((d.pan_speed, d.tilt_speed, d.zoom_time))


@pytest.mark.parametrize("line, field, words", [
    ("pan_speed = 0.0", "cameras[1].pan_speed", "is not positive"),
    ("tilt_speed = -5.0", "cameras[1].tilt_speed", "is not positive"),
    ("zoom_time = nan", "cameras[1].zoom_time", "not a finite number"),
    ("pan_speed = inf", "cameras[1].pan_speed", "not a finite number"),
])
def test_a_bad_speed_names_its_field(tmp_path, line, field, words):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.format(extra=line))
    with pytest.raises(SceneErrors) as err:
        read_scene(path)
    text = str(err.value)
    assert field in text and words in text


def test_a_camera_speed_that_differs_from_its_model_is_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.format(extra="").replace('model = "fast"', 'model = "fast"\npan_speed = 100.0'))
    with pytest.raises(SceneErrors, match=r"cameras\[0\].pan_speed: 100 differs from camera_models\[0\]"):
        read_scene(path)
