"""``ptz3d export`` and :mod:`ptz3d.export`: the ONVIF mapping, its round trip, the files, and bad mapping keys."""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conftest import assert_bad_input, run_main
from ptz3d import export
from ptz3d.camera import OnvifMapping, PTZCamera
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import write_scene

ASSET = Path(__file__).resolve().parents[1] / "assets" / "sample_plaza.toml"
NS = {"s": "http://www.w3.org/2003/05/soap-envelope", "tptz": "http://www.onvif.org/ver20/ptz/wsdl",
      "tt": "http://www.onvif.org/ver10/schema"}

SCENE = """version = 1
[scene]
name = "corner"
size = [40.0, 40.0]
interval = 1.0

[[cameras]]
name = "C1"
position = [5.0, 5.0, 8.0]
pan = 30.0
tilt = 40.0
zoom = 4.0

[[cameras]]
name = "C2"
position = [30.0, 30.0, 8.0]
pan = 200.0
tilt = 60.0
zoom = 2.0
"""
ONVIF = ('onvif = { pan_zero = 10.0, pan_sense = 1, pan_range = [-170.0, 170.0], tilt_sense = 1, tilt_range = [0.0, 90.0], '
         'zoom_range = [1.0, 30.0], profile = "Profile_2" }\n')
SCENE += ONVIF


def _scene(tmp_path: Path, text: str = SCENE) -> Path:
    path = tmp_path / "in" / "scene.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------
# the mapping
# --------------------------------------------------------------------------

MAPPINGS = {
    "default": OnvifMapping(),
    "ccw-east": OnvifMapping(pan_zero=0.0, pan_sense=1, tilt_sense=1),
    "half-turn": OnvifMapping(pan_zero=math.radians(37.0), pan_range=(math.radians(-90.0), math.radians(90.0)),
                              tilt_range=(math.radians(-80.0), math.radians(20.0)), zoom_range=(1.0, 36.0)),
    "offset-range": OnvifMapping(pan_zero=math.radians(300.0), pan_sense=1, pan_range=(0.0, math.radians(350.0)),
                                 tilt_sense=1, tilt_range=(math.radians(-10.0), math.radians(90.0))),
}


@pytest.mark.parametrize("name", MAPPINGS)
def test_inverse_round_trips_within_a_tenth_of_a_degree(name):
    """Pans every 5 deg, tilts every 5 deg and zooms 1-20 through the generic space and back, via the written digits."""
    cam = PTZCamera("C", (0.0, 0.0, 10.0), onvif=MAPPINGS[name])
    m = export.camera_mapping(cam)
    pan, tilt, zoom = np.meshgrid(np.radians(np.arange(0.0, 360.0, 5.0)), np.radians(np.arange(0.0, 90.1, 5.0)),
                                  np.linspace(1.0, 20.0, 7), indexing="ij")
    g = export.to_generic(m, pan, tilt, zoom)
    reach = ~g.clamped.any(axis=-1)
    assert reach.mean() > 0.4  # most of the grid lies inside every mapping's ranges
    assert (np.abs(g.pan) <= 1).all() and (np.abs(g.tilt) <= 1).all() and ((g.zoom >= 0) & (g.zoom <= 1)).all()
    x, y, z = (np.round(v, export.DIGITS) for v in (g.pan, g.tilt, g.zoom))
    back_pan, back_tilt, back_zoom = export.from_generic(m, x, y, z)
    dpan = np.degrees(np.abs((back_pan - pan + np.pi) % (2 * np.pi) - np.pi))
    assert dpan[reach].max() < 0.1
    assert np.degrees(np.abs(back_tilt - tilt))[reach].max() < 0.1

    def hfov(zoom_factor):  # degrees, docs/conventions.md
        return np.degrees(2 * np.arctan(np.tan(cam.hfov / 2) / zoom_factor))

    assert np.abs(hfov(back_zoom) - hfov(zoom))[reach].max() < 0.1
    assert np.allclose(back_zoom[reach], zoom[reach], rtol=1e-4)


def test_default_mapping_is_compass_bearing_up_positive():
    """Defaults: zero at north, clockwise; generic y -1 at nadir and +1 at the horizon; zoom over the camera's range."""
    cam = PTZCamera("C", (0.0, 0.0, 10.0))
    m = export.camera_mapping(cam)
    east = export.to_generic(m, 0.0, math.pi / 2, 1.0)
    assert (float(east.pan), float(east.tilt), float(east.zoom)) == pytest.approx((0.5, -1.0, 0.0))
    north_horizon = export.to_generic(m, math.pi / 2, 0.0, 20.0)
    assert (float(north_horizon.pan), float(north_horizon.tilt), float(north_horizon.zoom)) == pytest.approx((0.0, 1.0, 1.0))
    west = export.to_generic(m, math.pi, math.radians(45.0), 10.5)
    assert (float(west.pan), float(west.tilt), float(west.zoom)) == pytest.approx((-0.5, 0.0, 0.5))
    assert m.profile == "C"


def test_values_outside_the_ranges_are_clamped_to_the_nearer_end():
    m = export.camera_mapping(PTZCamera("C", (0.0, 0.0, 10.0), onvif=OnvifMapping(
        pan_zero=0.0, pan_sense=1, pan_range=(math.radians(-170.0), math.radians(170.0)),
        tilt_range=(math.radians(-60.0), 0.0), zoom_range=(1.0, 10.0))))
    g = export.to_generic(m, np.radians([175.0, 185.0, 90.0]), np.radians([10.0, 80.0, 10.0]), np.array([2.0, 12.0, 2.0]))
    assert g.pan.tolist() == pytest.approx([1.0, -1.0, 90.0 / 170.0])
    assert g.tilt[1] == pytest.approx(-1.0) and g.zoom[1] == pytest.approx(1.0)
    assert g.clamped.tolist() == [[True, False, False], [True, True, True], [False, False, False]]


# --------------------------------------------------------------------------
# scene files carry the mapping
# --------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_onvif_table_round_trips_through_the_scene_writer(tmp_path, suffix):
    scene = read_scene(_scene(tmp_path))
    assert scene.cameras[0].onvif is None
    m = scene.cameras[1].onvif
    assert m == OnvifMapping(pan_zero=math.radians(10.0), pan_sense=1, pan_range=(math.radians(-170.0), math.radians(170.0)),
                             tilt_sense=1, tilt_range=(0.0, math.radians(90.0)), zoom_range=(1.0, 30.0), profile="Profile_2")
    out = write_scene(scene, tmp_path / "out" / f"scene{suffix}")
    again = read_scene(out)
    assert again.cameras[0].onvif is None and again.cameras[1].onvif == m
    assert "onvif" not in out.read_text(encoding="utf-8").split("C2")[0]  # written only for the camera that set it


# --------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------

def test_onvif_xml_parses_with_the_namespaces_and_holds_the_values(tmp_path, capsys):
    src = _scene(tmp_path)
    out = tmp_path / "out"
    rc, _, err = run_main(capsys, "export", src, "--format", "onvif", "-o", out)
    assert rc == 0, err
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["C1.xml", "C2.xml", "presets.csv"]
    scene = read_scene(src)
    for cam in scene.cameras:
        root = ET.parse(out / f"{cam.name}.xml").getroot()
        assert root.tag == f"{{{NS['s']}}}Envelope"
        move = root.find("s:Body/tptz:AbsoluteMove", NS)
        assert move is not None
        token = move.find("tptz:ProfileToken", NS).text
        pan_tilt = move.find("tptz:Position/tt:PanTilt", NS)
        zoom = move.find("tptz:Position/tt:Zoom", NS)
        assert pan_tilt.get("space") == "http://www.onvif.org/ver10/tptz/PanTiltSpaces/PositionGenericSpace"
        assert zoom.get("space") == "http://www.onvif.org/ver10/tptz/ZoomSpaces/PositionGenericSpace"
        x, y, z = float(pan_tilt.get("x")), float(pan_tilt.get("y")), float(zoom.get("x"))
        assert -1 <= x <= 1 and -1 <= y <= 1 and 0 <= z <= 1
        # The request's values lead back to the camera's pan, tilt and zoom.
        m = export.camera_mapping(cam)
        pan, tilt, zoom_factor = export.from_generic(m, x, y, z)
        assert abs((math.degrees(pan - cam.pan) + 180) % 360 - 180) < 0.1
        assert math.degrees(abs(tilt - cam.tilt)) < 0.1
        assert zoom_factor == pytest.approx(cam.zoom, rel=1e-4)
        assert token == ("Profile_2" if cam.name == "C2" else "C1")
    # C2 by hand: mechanical pan = +1 (200 - 10) = 190, wrapped to -170: x = -1; tilt 60 over [0, 90]: y = 1/3.
    root = ET.parse(out / "C2.xml").getroot()
    pt = root.find("s:Body/tptz:AbsoluteMove/tptz:Position/tt:PanTilt", NS)
    assert (float(pt.get("x")), float(pt.get("y"))) == pytest.approx((-1.0, 1.0 / 3.0), abs=1e-6)


def test_presets_csv_has_the_columns_and_one_row_per_camera(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, err = run_main(capsys, "export", ASSET, "--format", "onvif", "-o", out)
    assert rc == 0, err
    with open(out / "presets.csv", newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert reader.fieldnames == ["camera", "pan", "tilt", "zoom", "onvif_pan", "onvif_tilt", "onvif_zoom"]
    scene = read_scene(ASSET)
    assert [r["camera"] for r in rows] == [c.name for c in scene.cameras]
    for r, cam in zip(rows, scene.cameras):
        assert float(r["pan"]) == pytest.approx(math.degrees(cam.pan))
        assert float(r["tilt"]) == pytest.approx(math.degrees(cam.tilt))
        assert float(r["zoom"]) == pytest.approx(cam.zoom)
        xml = ET.parse(out / f"{cam.name}.xml").getroot().find(".//tt:PanTilt", NS)
        assert float(r["onvif_pan"]) == pytest.approx(float(xml.get("x")))


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_plain_presets_equal_the_scene_ptz(tmp_path, capsys, fmt):
    out = tmp_path / "out"
    rc, _, err = run_main(capsys, "export", ASSET, "--format", fmt, "-o", out)
    assert rc == 0, err
    if fmt == "csv":
        with open(out / "presets.csv", newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = [{k: (v if k == "camera" else float(v)) for k, v in r.items()} for r in reader]
        assert reader.fieldnames == ["camera", "pan", "tilt", "zoom"]
    else:
        doc = json.loads((out / "presets.json").read_text(encoding="utf-8"))
        rows = doc["presets"]
        assert doc["scene"] == read_scene(ASSET).name
    assert [p.name for p in out.iterdir() if not p.name.startswith(".")] == [f"presets.{fmt}"]
    scene = read_scene(ASSET)
    assert [r["camera"] for r in rows] == [c.name for c in scene.cameras]
    for r, cam in zip(rows, scene.cameras):
        assert (r["pan"], r["tilt"], r["zoom"]) == pytest.approx((math.degrees(cam.pan), math.degrees(cam.tilt), cam.zoom))


def test_result_presets_are_the_result_ptz(tmp_path, capsys):
    src = _scene(tmp_path)
    scene = read_scene(src)
    rows = [{"name": c.name, "pan": 100.0 + 10 * i, "tilt": 50.0 + i, "zoom": 3.0} for i, c in enumerate(scene.cameras)]
    result = tmp_path / "result.json"
    result.write_text(json.dumps({"scene_file": str(src), "cameras": rows}), encoding="utf-8")
    rc, out, err = run_main(capsys, "export", src, "--result", result, "--format", "json", "-o", tmp_path / "out", "--json")
    assert rc == 0, err
    got = json.loads((tmp_path / "out" / "presets.json").read_text(encoding="utf-8"))["presets"]
    assert [(r["camera"], r["pan"], r["tilt"], r["zoom"]) for r in got] == [(q["name"], q["pan"], q["tilt"], q["zoom"]) for q in rows]
    assert json.loads(out)["presets"] == got


def test_clamped_value_warns_on_stderr(tmp_path, capsys):
    # C2's mechanical pan is +1 (205 - 10) = 195 deg, that is -165: outside [-150, 150].
    text = SCENE.replace("pan = 200.0", "pan = 205.0").replace("pan_range = [-170.0, 170.0]", "pan_range = [-150.0, 150.0]")
    rc, _, err = run_main(capsys, "export", _scene(tmp_path, text), "--format", "onvif", "-o", tmp_path / "out")
    assert rc == 0
    assert err.count("\n") == 1 and err.startswith("ptz3d: warning: export: camera C2: pan 205 deg is outside onvif.pan_range")


# --------------------------------------------------------------------------
# bad mapping keys: one line, exit 2, nothing written
# --------------------------------------------------------------------------

BAD_ONVIF = {
    "wrong-type": ('pan_sense = 1,', 'pan_sense = "cw",', "cameras[1].onvif.pan_sense"),
    "not-a-table": (ONVIF, "onvif = 3\n", "cameras[1].onvif"),
    "unknown-key": ('profile = "Profile_2"', 'profile = "Profile_2", speed = 1.0', "cameras[1].onvif.speed"),
    "range-reversed": ('pan_range = [-170.0, 170.0]', 'pan_range = [170.0, -170.0]', "cameras[1].onvif.pan_range"),
    "zoom-range-reversed": ('zoom_range = [1.0, 30.0]', 'zoom_range = [30.0, 1.0]', "cameras[1].onvif.zoom_range"),
    "tilt-range-outside": ('tilt_range = [0.0, 90.0]', 'tilt_range = [0.0, 120.0]', "cameras[1].onvif.tilt_range"),
    "pan-range-over-a-turn": ('pan_range = [-170.0, 170.0]', 'pan_range = [-200.0, 200.0]', "cameras[1].onvif.pan_range"),
    "sense-not-one": ('tilt_sense = 1,', 'tilt_sense = 2,', "cameras[1].onvif.tilt_sense"),
    "sense-zero": ('pan_sense = 1,', 'pan_sense = 0,', "cameras[1].onvif.pan_sense"),
    "profile-empty": ('profile = "Profile_2"', 'profile = ""', "cameras[1].onvif.profile"),
}


@pytest.mark.parametrize("bad", BAD_ONVIF)
def test_bad_onvif_key_is_one_line_and_writes_nothing(tmp_path, capsys, bad):
    old, new, field = BAD_ONVIF[bad]
    assert SCENE.count(old) == 1
    src = _scene(tmp_path, SCENE.replace(old, new))
    out = tmp_path / "out"
    rc, stdout, err = run_main(capsys, "export", src, "--format", "onvif", "-o", out)
    assert_bad_input(rc, err, "scene.toml", field)
    assert stdout == ""
    assert not out.exists()


def test_scene_without_cameras_is_refused(tmp_path, capsys):
    text = SCENE.split("[[cameras]]")[0]
    rc, _, err = run_main(capsys, "export", _scene(tmp_path, text), "--format", "csv", "-o", tmp_path / "out")
    assert_bad_input(rc, err, "cameras")
    assert not (tmp_path / "out").exists()


def test_a_name_a_spreadsheet_would_run_as_a_formula_is_quoted():
    from ptz3d.export import presets_csv

    text = presets_csv([{"camera": "=HYPERLINK(1)", "pan": 1.0}, {"camera": "C1", "pan": -2.0}], ["camera", "pan"])
    assert text.splitlines() == ["camera,pan", "'=HYPERLINK(1),1.0", "C1,-2.0"]  # numbers are left alone
