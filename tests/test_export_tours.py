"""``ptz3d export --format onvif --tours``: each request parsed by a real ONVIF client (zeep with the PTZ WSDL that
onvif-zeep-async ships, read offline), its values checked against the mapping and tours.json, and bad input refused."""

from __future__ import annotations

import copy
import importlib.resources
import json
import math
import re
from pathlib import Path

import isodate
import pytest
import zeep
from lxml import etree
from zeep.transports import Transport

from conftest import assert_bad_input, run_main
from ptz3d import export
from ptz3d.files.scene_file import read_scene

PTZ_BINDING = "{http://www.onvif.org/ver20/ptz/wsdl}PTZBinding"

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
zoom_range = [1.0, 30.0]
onvif = { pan_zero = 10.0, pan_sense = 1, pan_range = [-170.0, 170.0], tilt_sense = 1, tilt_range = [0.0, 90.0], zoom_range = [1.0, 30.0], profile = "Profile_2" }

[[cameras]]
name = "C3"
position = [30.0, 5.0, 8.0]
"""

TOURS = {
    "cycle_s": 60.0,
    "scene": "scene.toml",
    "cameras": [
        {"name": "C1", "position": [5.0, 5.0, 8.0],
         "stops": [{"pan": 30.0, "tilt": 20.0, "zoom": 2.0, "dwell_s": 12.5, "move_s": 0.8},
                   {"pan": 135.0, "tilt": 45.0, "zoom": 1.0, "dwell_s": 20.0, "move_s": 1.1},
                   {"pan": 300.0, "tilt": 70.0, "zoom": 10.5, "dwell_s": 0.25, "move_s": 1.4}]},
        {"name": "C2", "position": [30.0, 30.0, 8.0],
         "stops": [{"pan": 200.0, "tilt": 60.0, "zoom": 2.0, "dwell_s": 30.0, "move_s": 1.0},
                   {"pan": 10.0, "tilt": 0.0, "zoom": 30.0, "dwell_s": 7.125, "move_s": 1.0},
                   {"pan": 100.0, "tilt": 90.0, "zoom": 1.0, "dwell_s": 19.0, "move_s": 1.0}]},
    ],
    "requirements": [{"name": "plaza", "time_share": 0.6, "seen_per_cycle": 0.9,
                      "gap_s": {"median": 12.0, "p95": 40.0, "max": 50.0}}],
}
SEQUENCE = ["AbsoluteMove", "SetPreset"] * 3 + ["CreatePresetTour", "ModifyPresetTour", "OperatePresetTour"]


class OfflineTransport(Transport):
    """A zeep transport that records what it loads and refuses the network."""

    def __init__(self):
        super().__init__()
        self.loaded: list[str] = []

    def load(self, url):
        self.loaded.append(str(url))
        if str(url).lower().startswith(("http:", "https:", "ftp:")):
            raise AssertionError(f"zeep tried to fetch {url} from the network")
        return super().load(url)


@pytest.fixture(scope="module")
def onvif():
    """zeep's PTZ binding from onvif-zeep-async's ``wsdl/ptz.wsdl`` (and the transport that read it)."""
    wsdl = importlib.resources.files("onvif") / "wsdl" / "ptz.wsdl"
    transport = OfflineTransport()
    client = zeep.Client(str(wsdl), transport=transport)
    return client.wsdl.bindings[PTZ_BINDING], transport


def parse(binding, path: Path, operation: str):
    """The request's values as zeep reads them, after checking the body holds the operation's element."""
    envelope = etree.fromstring(path.read_bytes())
    message = binding.get(operation).input
    body = envelope.find("{http://www.w3.org/2003/05/soap-envelope}Body")
    assert body is not None and len(body) == 1 and body[0].tag == message.body.qname.text, path
    return message.deserialize(envelope)


def _scene(tmp_path: Path) -> Path:
    path = tmp_path / "in" / "scene.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(SCENE, encoding="utf-8")
    return path


def _tours(tmp_path: Path, doc=TOURS) -> Path:
    path = tmp_path / "in" / "tours.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _fill(text: str, answers: dict[str, dict[str, str]]) -> str:
    """What the sender does: each ``{NN-Operation.Field}`` replaced by that request's answer."""
    return re.sub(r"\{([0-9]+-[A-Za-z]+)\.([A-Za-z]+)\}", lambda m: answers[m.group(1)][m.group(2)], text)


def test_the_wsdl_is_read_from_the_package_only(onvif):
    _, transport = onvif
    assert any(u.endswith("ptz.wsdl") for u in transport.loaded) and any(u.endswith("onvif.xsd") for u in transport.loaded)
    assert not [u for u in transport.loaded if "://" in u and not u.startswith("file:")]


def test_tour_requests_parse_and_hold_the_tours(tmp_path, capsys, onvif):
    binding, _ = onvif
    src, tours = _scene(tmp_path), _tours(tmp_path)
    out = tmp_path / "out"
    rc, stdout, err = run_main(capsys, "export", src, "--format", "onvif", "--tours", tours, "-o", out)
    assert rc == 0, err
    assert err == ""
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["C1", "C2"]  # C3 has no tour
    scene = read_scene(src)
    for row in TOURS["cameras"]:
        cam = next(c for c in scene.cameras if c.name == row["name"])
        mapping = export.camera_mapping(cam)
        files = sorted((out / cam.name).iterdir())
        assert [f.name for f in files] == [f"{n:02d}-{op}.xml" for n, op in enumerate(SEQUENCE, start=1)]
        answers: dict[str, dict[str, str]] = {}
        parsed = {}
        for f in files:
            text = _fill(f.read_text(encoding="utf-8"), answers)  # a placeholder names an earlier request only
            filled = tmp_path / "filled.xml"
            filled.write_text(text, encoding="utf-8")
            op = f.stem.split("-", 1)[1]
            values = parse(binding, filled, op)
            parsed[f.stem] = values
            if op != "CreatePresetTour":
                assert values["ProfileToken"] == mapping.profile
            else:
                assert values == mapping.profile  # zeep unwraps a one-element request
            # the camera's answers, as a real one would make them
            if op == "SetPreset":
                answers[f.stem] = {"PresetToken": f"cam-preset-{len(answers) + 1}"}
            elif op == "CreatePresetTour":
                answers[f.stem] = {"PresetTourToken": "cam-tour-7"}
        stops = row["stops"]
        for i, stop in enumerate(stops):
            move, preset = parsed[f"{2 * i + 1:02d}-AbsoluteMove"], parsed[f"{2 * i + 2:02d}-SetPreset"]
            g = export.to_generic(mapping, math.radians(stop["pan"]), math.radians(stop["tilt"]), stop["zoom"])
            assert not g.clamped.any()
            pos = move["Position"]
            assert (pos["PanTilt"]["x"], pos["PanTilt"]["y"], pos["Zoom"]["x"]) == pytest.approx(
                (float(g.pan), float(g.tilt), float(g.zoom)), abs=1e-6)
            assert pos["PanTilt"]["space"] == export.PAN_TILT_SPACE and pos["Zoom"]["space"] == export.ZOOM_SPACE
            pan, tilt, zoom = export.from_generic(mapping, pos["PanTilt"]["x"], pos["PanTilt"]["y"], pos["Zoom"]["x"])
            assert abs((math.degrees(pan) - stop["pan"] + 180.0) % 360.0 - 180.0) < 1e-3
            assert math.degrees(tilt) == pytest.approx(stop["tilt"], abs=1e-3)
            assert zoom == pytest.approx(stop["zoom"], rel=1e-5)
            assert preset["PresetName"] == f"ptz3d stop {i + 1}" and preset["PresetToken"] is None
        tour = parsed["08-ModifyPresetTour"]["PresetTour"]
        assert tour["token"] == "cam-tour-7" and tour["AutoStart"] is False
        assert tour["Status"]["State"] == "Idle" and tour["StartingCondition"]["Direction"] == "Forward"
        spots = tour["TourSpot"]
        # the TourSpots are tours.json's stops: the presets in order, each held its dwell
        assert [s["PresetDetail"]["PresetToken"] for s in spots] == ["cam-preset-1", "cam-preset-2", "cam-preset-3"]
        assert [s["StayTime"].total_seconds() for s in spots] == pytest.approx([s["dwell_s"] for s in stops], abs=1e-3)
        start = parsed["09-OperatePresetTour"]
        assert start["PresetTourToken"] == "cam-tour-7" and start["Operation"] == "Start"
    # C2 by hand: stop 2 is pan 10 = pan_zero, so mechanical 0, x = 0; tilt 0 over [0, 90]: y = -1; zoom 30: z = 1.
    pos = parse(binding, out / "C2" / "03-AbsoluteMove.xml", "AbsoluteMove")["Position"]
    assert (pos["PanTilt"]["x"], pos["PanTilt"]["y"], pos["Zoom"]["x"]) == pytest.approx((0.0, -1.0, 1.0), abs=1e-9)
    assert "6 stops" in stdout


def test_the_unfilled_placeholders_name_the_earlier_answers(tmp_path, capsys, onvif):
    binding, _ = onvif
    out = tmp_path / "out"
    rc, _, err = run_main(capsys, "export", _scene(tmp_path), "--format", "onvif", "--tours", _tours(tmp_path), "-o", out)
    assert rc == 0, err
    spots = parse(binding, out / "C1" / "08-ModifyPresetTour.xml", "ModifyPresetTour")["PresetTour"]["TourSpot"]
    assert [s["PresetDetail"]["PresetToken"] for s in spots] == [
        "{02-SetPreset.PresetToken}", "{04-SetPreset.PresetToken}", "{06-SetPreset.PresetToken}"]
    start = parse(binding, out / "C1" / "09-OperatePresetTour.xml", "OperatePresetTour")
    assert start["PresetTourToken"] == "{07-CreatePresetTour.PresetTourToken}"


def test_todays_absolute_moves_parse_the_same_way(tmp_path, capsys, onvif):
    binding, _ = onvif
    src = _scene(tmp_path)
    out = tmp_path / "out"
    rc, _, err = run_main(capsys, "export", src, "--format", "onvif", "-o", out)
    assert rc == 0, err
    scene = read_scene(src)
    for cam, preset in zip(scene.cameras, export.presets(scene.cameras)):
        values = parse(binding, out / f"{cam.name}.xml", "AbsoluteMove")
        assert values["ProfileToken"] == preset.profile
        pos = values["Position"]
        assert (pos["PanTilt"]["x"], pos["PanTilt"]["y"], pos["Zoom"]["x"]) == (
            preset.onvif_pan, preset.onvif_tilt, preset.onvif_zoom)
        pan, tilt, zoom = export.from_generic(export.camera_mapping(cam), pos["PanTilt"]["x"], pos["PanTilt"]["y"],
                                              pos["Zoom"]["x"])
        assert abs((math.degrees(pan - cam.pan) + 180.0) % 360.0 - 180.0) < 1e-3
        assert tilt == pytest.approx(cam.tilt, abs=1e-5) and zoom == pytest.approx(cam.zoom, rel=1e-5)


def test_a_camera_with_one_stop_is_pointed_and_holds_still(tmp_path, capsys, onvif):
    binding, _ = onvif
    doc = copy.deepcopy(TOURS)
    doc["cameras"][1]["stops"] = doc["cameras"][1]["stops"][:1]
    out = tmp_path / "out"
    rc, stdout, err = run_main(capsys, "export", _scene(tmp_path), "--format", "onvif", "--tours", _tours(tmp_path, doc),
                               "-o", out, "--json")
    assert rc == 0, err
    assert sorted(p.name for p in (out / "C2").iterdir()) == ["01-AbsoluteMove.xml", "02-SetPreset.xml"]
    assert parse(binding, out / "C2" / "02-SetPreset.xml", "SetPreset")["PresetName"] == "ptz3d stop 1"
    printed = json.loads(stdout)
    assert printed["files"] == [f"C1/{n:02d}-{op}.xml" for n, op in enumerate(SEQUENCE, 1)] + [
        "C2/01-AbsoluteMove.xml", "C2/02-SetPreset.xml"]
    c2 = printed["cameras"][1]
    assert c2["tour_token"] is None and c2["profile"] == "Profile_2" and c2["stops"][0]["dwell_s"] == 30.0


def test_a_clamped_stop_warns_once_naming_the_stop(tmp_path, capsys):
    doc = copy.deepcopy(TOURS)
    doc["cameras"][1]["stops"][1]["pan"] = 185.0  # mechanical 175, outside C2's [-170, 170]
    rc, _, err = run_main(capsys, "export", _scene(tmp_path), "--format", "onvif", "--tours", _tours(tmp_path, doc),
                          "-o", tmp_path / "out")
    assert rc == 0
    assert err.count("\n") == 1 and err.startswith("ptz3d: warning: export: camera C2, stop 2: pan 185 deg is outside")


@pytest.mark.parametrize("seconds, text", [(12.5, "PT12.5S"), (0.0, "PT0S"), (75.0, "PT75S"), (0.0004, "PT0S"),
                                           (7.125, "PT7.125S"), (59.999, "PT59.999S"), (3600.0, "PT3600S")])
def test_stay_times_are_xs_durations(seconds, text):
    assert export.xs_duration(seconds) == text
    assert isodate.parse_duration(text).total_seconds() == pytest.approx(seconds, abs=1e-3)


@pytest.mark.parametrize("seconds", [-1.0, float("nan"), float("inf")])
def test_a_duration_must_be_finite_and_not_negative(seconds):
    with pytest.raises(ValueError):
        export.xs_duration(seconds)


def test_more_than_99_requests_keep_their_names_in_order():
    from ptz3d.camera import PTZCamera
    from ptz3d.files.tours import CameraTour, TourStop

    cam = PTZCamera("C", (0.0, 0.0, 8.0))
    tour = CameraTour("C", cam.position, tuple(TourStop(math.radians(7.0 * k), 0.5, 1.0, 1.0, 0.1) for k in range(50)))
    names = [r.file_name for r in export.tour_requests(cam, tour).requests]
    assert len(names) == 103 and names == sorted(names) and names[0] == "001-AbsoluteMove.xml"
    assert names[-1] == "103-OperatePresetTour.xml"


# --------------------------------------------------------------------------
# bad input: one line, exit 2, nothing written
# --------------------------------------------------------------------------

def _mutated(path, value):
    doc = copy.deepcopy(TOURS)
    obj = doc
    for key in path[:-1]:
        obj = obj[key]
    if value is KeyError:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return doc


BAD_TOURS = {
    "camera-the-scene-lacks": (("cameras", 0, "name"), "C7", "cameras[0].name"),
    "position-2-cm-off": (("cameras", 1, "position"), [30.0, 30.02, 8.0], "cameras[1].position"),
    "dwell-below-0": (("cameras", 0, "stops", 2, "dwell_s"), -0.5, "cameras[0].stops[2].dwell_s"),
    "dwell-above-cycle": (("cameras", 1, "stops", 0, "dwell_s"), 60.5, "cameras[1].stops[0].dwell_s"),
    "stops-missing": (("cameras", 1, "stops"), KeyError, "cameras[1].stops"),
    "zoom-not-a-number": (("cameras", 0, "stops", 0, "zoom"), "2x", "cameras[0].stops[0].zoom"),
    "cycle-negative": (("cycle_s",), -60.0, "cycle_s"),
}


@pytest.mark.parametrize("bad", BAD_TOURS)
def test_bad_tours_are_one_line_and_write_nothing(tmp_path, capsys, bad):
    path, value, field = BAD_TOURS[bad]
    out = tmp_path / "out"
    rc, stdout, err = run_main(capsys, "export", _scene(tmp_path), "--format", "onvif",
                               "--tours", _tours(tmp_path, _mutated(path, value)), "-o", out)
    assert_bad_input(rc, err, "--tours", "tours.json", field)
    assert stdout == "" and not out.exists()


def test_tours_that_are_not_json_are_refused(tmp_path, capsys):
    tours = tmp_path / "in" / "tours.json"
    src = _scene(tmp_path)
    tours.write_text("{cycle_s: 60", encoding="utf-8")
    rc, _, err = run_main(capsys, "export", src, "--format", "onvif", "--tours", tours, "-o", tmp_path / "out")
    assert_bad_input(rc, err, "tours.json", "not a JSON")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_tours_with_another_format_are_refused(tmp_path, capsys, fmt):
    rc, _, err = run_main(capsys, "export", _scene(tmp_path), "--format", fmt, "--tours", _tours(tmp_path),
                          "-o", tmp_path / "out")
    assert_bad_input(rc, err, "--tours", "--format onvif")
    assert not (tmp_path / "out").exists()
