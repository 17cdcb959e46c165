"""``ptz3d render --detect hog``: detections matched one to one, written with the views (marked slow: OpenGL)."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest

from ptz3d.camera import look_at
from ptz3d.render.detectors import MIN_IOU, assign_detections, box_iou

pytestmark = pytest.mark.slow

# A small view (320 x 400) of two pedestrians about 220 px tall, 18 m from a camera 2.5 m high.
SCENE = """version = 1
[scene]
name = "detect"
size = [60.0, 60.0]
interval = 1.0
[[pedestrians]]
name = "P1"
position = [30.0, 30.0]
heading = 180.0
[[pedestrians]]
name = "P2"
position = [30.0, 31.2]
heading = 150.0
[[pedestrians]]
name = "Far"
position = [55.0, 5.0]
[[cameras]]
name = "C1"
position = [12.0, 30.6, 2.5]
pan = {pan}
tilt = {tilt}
zoom = 9.0
resolution = [320, 400]
"""


@pytest.fixture(scope="module")
def detected(tmp_path_factory):
    from ptz3d.cli import main

    pan, tilt = look_at(np.array([12.0, 30.6, 2.5]), np.array([30.0, 30.6, 0.9]))
    folder = tmp_path_factory.mktemp("detect")
    scene = folder / "scene.toml"
    scene.write_text(SCENE.format(pan=math.degrees(pan) % 360.0, tilt=math.degrees(tilt)))
    out = folder / "out"
    assert main(["render", str(scene), "-o", str(out), "--detect", "hog"]) == 0
    return out


def test_detections_json_has_its_fields_and_types(detected):
    doc = json.loads((detected / "C1.detections.json").read_text())
    assert doc["camera"] == "C1" and doc["detector"] == "hog"
    names = [p["name"] for p in doc["pedestrians"]]
    assert names == ["P1", "P2", "Far"]
    for p in doc["pedestrians"]:
        assert isinstance(p["visible_fraction"], float) and 0.0 <= p["visible_fraction"] <= 1.0
        assert p["box"] is None or (len(p["box"]) == 4 and all(isinstance(x, float) for x in p["box"]))
    by_name = {p["name"]: p for p in doc["pedestrians"]}
    assert by_name["Far"]["box"] is None and by_name["Far"]["visible_fraction"] == 0.0   # outside the image
    assert by_name["P1"]["box"] is not None and by_name["P1"]["visible_fraction"] > 0.9  # nothing in front of it
    assert by_name["P2"]["visible_fraction"] > 0.0
    for d in doc["detections"]:
        x0, y0, x1, y1 = d["box"]
        assert x1 > x0 and y1 > y0
        assert isinstance(d["score"], float) and isinstance(d["iou"], float)
        assert d["pedestrian"] is None or d["pedestrian"] in names
        if d["pedestrian"] is not None:
            assert d["iou"] >= MIN_IOU
    # One to one: no pedestrian is given two detections.
    matched = [d["pedestrian"] for d in doc["detections"] if d["pedestrian"] is not None]
    assert len(matched) == len(set(matched))
    assert matched, "the detector should find one of two people 220 px tall"


def test_detections_png_is_the_view_size(detected):
    from PIL import Image

    with Image.open(detected / "C1.detections.png") as im:
        assert im.format == "PNG" and im.size == (320, 400) and im.mode == "RGB"
    with Image.open(detected / "C1.png") as view:
        assert view.size == (320, 400)
    listed = (detected / ".ptz3d-set-render.txt").read_text().split()
    assert {"C1.png", "C1.detections.json", "C1.detections.png"} <= set(listed)   # one output set


def test_assign_detections_is_one_to_one_by_iou():
    boxes = np.array([[0.0, 0.0, 10.0, 20.0], [30.0, 0.0, 10.0, 20.0]])
    detections = np.array([[1.0, 0.0, 10.0, 20.0],     # pedestrian 0, IoU 0.82
                           [0.0, 1.0, 10.0, 20.0],     # pedestrian 0 as well, IoU 0.90: it wins
                           [100.0, 0.0, 10.0, 20.0]])  # nobody
    pick = assign_detections(boxes, detections)
    assert pick.tolist() == [1, -1]
    iou = box_iou(boxes, detections)
    assert iou[0, 1] > iou[0, 0] > MIN_IOU and iou[1].max() == 0.0
    # Two pedestrians that both overlap one detection best: it goes to the closer one only.
    pick = assign_detections(np.array([[0.0, 0.0, 10.0, 20.0], [2.0, 0.0, 10.0, 20.0]]), detections[:1])
    assert sorted(pick.tolist()) == [-1, 0]


def test_without_opencv_detect_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    from ptz3d.cli import main

    pan, tilt = look_at(np.array([12.0, 30.6, 2.5]), np.array([30.0, 30.6, 0.9]))
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE.format(pan=math.degrees(pan) % 360.0, tilt=math.degrees(tilt)))
    monkeypatch.setitem(sys.modules, "cv2", None)     # import cv2 now raises ImportError
    assert main(["render", str(scene), "-o", str(tmp_path / "out"), "--detect", "hog"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--detect" in err and "pip install" in err and "opencv" in err.lower()
    assert not (tmp_path / "out").exists()


def test_detect_takes_only_hog(tmp_path, capsys):
    from ptz3d.cli import main

    assert main(["render", "x.toml", "-o", str(tmp_path / "out"), "--detect", "yolo"]) == 2
    assert "invalid choice: 'yolo' (choose from 'hog')" in capsys.readouterr().err
