"""``ptz3d report --tours``: the Tours section (the cycle, each camera's stops, the requirements over the cycle), and
one line for a tours file that is not this scene's."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from conftest import PATROL_YARD, assert_bad_input, run_main
from ptz3d.report import tours_html

SCENE = PATROL_YARD


def section(page: str, title: str) -> str:
    """The HTML from heading ``title`` to the next h2."""
    start = page.index(f"<h2>{title}</h2>")
    end = page.find("<h2>", start + 1)
    return page[start:end if end >= 0 else len(page)]


def stop_row(j: int, s: dict) -> str:
    return (f'<tr><td class="name">{j}</td><td>{s["pan"]:.1f}</td><td>{s["tilt"]:.1f}</td><td>{s["zoom"]:.2f}</td>'
            f'<td>{s["dwell_s"]:.1f}</td><td>{s["move_s"]:.2f}</td></tr>')


@pytest.fixture(scope="module")
def patrolled(tmp_path_factory) -> Path:
    """``ptz3d patrol --cycle 20 --max-stops 3 -o OUT`` of the yard, run once: OUT holds scene.toml and tours.json."""
    from ptz3d.cli import main

    d = tmp_path_factory.mktemp("patrol")
    (d / "scene.toml").write_text(SCENE, encoding="utf-8")
    assert main(["patrol", str(d / "scene.toml"), "--cycle", "20", "--max-stops", "3", "-o", str(d / "out")]) == 0
    return d


@pytest.mark.slow  # a patrol, then a report: the overview and each camera's view are rendered
def test_the_report_has_a_tours_section_with_every_stop_and_requirement(capsys, patrolled, tmp_path):
    doc = json.loads((patrolled / "out" / "tours.json").read_text(encoding="utf-8"))
    out = tmp_path / "report"
    rc, stdout, err = run_main(capsys, "report", patrolled / "scene.toml", "--tours", patrolled / "out" / "tours.json",
                               "-o", out, "--json")
    assert rc == 0, err
    numbers = json.loads(stdout)
    # --json carries the tours as read back (the patrol's own keys, score and static, are not the format's).
    assert numbers["tours"] == {k: doc[k] for k in ("cycle_s", "scene", "cameras", "requirements")}
    page = (out / "report.html").read_text(encoding="utf-8")
    assert page.count("<h2>Tours</h2>") == 1
    tours = section(page, "Tours")
    assert "over a <b>20 s</b> cycle" in tours
    assert f"{sum(len(c['stops']) for c in doc['cameras'])} stops in all" in tours
    for cam in doc["cameras"]:
        assert f"<h3>Camera {cam['name']}</h3>" in tours
        for j, s in enumerate(cam["stops"], start=1):
            assert stop_row(j, s) in tours, (cam["name"], j)
    (req,) = doc["requirements"]
    gaps = "".join(f"<td>{'never' if req['gap_s'][k] is None else format(req['gap_s'][k], '.1f')}</td>"
                   for k in ("median", "p95", "max"))
    row = (f'<tr><td class="name">{req["name"]}</td><td>{100 * req["time_share"]:.2f} %</td>'
           f'<td>{100 * req["seen_per_cycle"]:.2f} %</td>{gaps}</tr>')
    assert row in tours, row
    # After the cameras' table (and a plan's section), before each camera's page.
    assert page.index("<h2>Cameras</h2>") < page.index("<h2>Tours</h2>") < page.index('<section class="camera">')
    # Without --tours, no section.
    rc, _, err = run_main(capsys, "report", patrolled / "scene.toml", "-o", tmp_path / "plain")
    assert rc == 0, err
    assert "<h2>Tours</h2>" not in (tmp_path / "plain" / "report.html").read_text(encoding="utf-8")


def test_the_section_writes_never_for_a_gap_that_never_ends_and_escapes_names():
    doc = {"cycle_s": 45.0, "scene": None,
           "cameras": [{"name": "C1", "position": [0.0, 0.0, 6.0],
                        "stops": [{"pan": 30.0, "tilt": 20.0, "zoom": 2.0, "dwell_s": 40.0, "move_s": 0.5},
                                  {"pan": 90.0, "tilt": 25.0, "zoom": 1.0, "dwell_s": 4.0, "move_s": 0.5}]},
                       {"name": "C2", "position": [9.0, 0.0, 6.0],
                        "stops": [{"pan": 180.0, "tilt": 45.0, "zoom": 1.0, "dwell_s": 45.0, "move_s": 0.0}]}],
           "requirements": [{"name": "gate <b>", "time_share": 0.5, "seen_per_cycle": 0.75,
                             "gap_s": {"median": 12.25, "p95": None, "max": None}},
                            {"name": "far", "time_share": 0.0, "seen_per_cycle": 0.0, "gap_s": None}]}
    html = "\n".join(tours_html(doc))
    assert "over a <b>45 s</b> cycle, 3 stops in all; C2 holds still (one stop)" in html
    assert stop_row(2, doc["cameras"][0]["stops"][1]) in html
    assert ('<tr><td class="name">gate &lt;b&gt;</td><td>50.00 %</td><td>75.00 %</td><td>12.2</td><td>never</td>'
            "<td>never</td></tr>") in html
    assert '<tr><td class="name">far</td><td>0.00 %</td><td>0.00 %</td><td>no reachable sample</td>' in html
    # A tours file without shares says so instead of an empty table.
    bare = "\n".join(tours_html(doc | {"requirements": []}))
    assert "gives no requirement's shares" in bare and "<h3>Requirements over the cycle</h3>" not in bare


def _write(tmp_path: Path, doc) -> Path:
    path = tmp_path / "in" / "tours.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return path


@pytest.fixture
def tours_doc(patrolled) -> dict:
    return json.loads((patrolled / "out" / "tours.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("change, words", [
    (lambda d: d["cameras"][0].update(name="C9"), ("cameras[0].name", "C9", "not in")),          # another scene's camera
    (lambda d: d["cameras"][1]["position"].__setitem__(0, 50.0), ("cameras[1].position", "from camera")),  # moved
    (lambda d: d["cameras"][0]["stops"][0].update(dwell_s=-1.0), ("dwell_s", "outside")),
    (lambda d: d["requirements"][0].update(name="door"), ("requirements", "door", "roi")),      # another scene's requirements
    (lambda d: d.pop("cycle_s"), ("cycle_s", "missing")),
])
def test_tours_of_another_scene_or_malformed_are_one_line_and_write_nothing(capsys, patrolled, tours_doc, tmp_path,
                                                                           change, words):
    doc = copy.deepcopy(tours_doc)
    change(doc)
    out = tmp_path / "report"
    rc, _, err = run_main(capsys, "report", patrolled / "scene.toml", "--tours", _write(tmp_path, doc), "-o", out)
    assert_bad_input(rc, err, "--tours", "tours.json", *words)
    assert not out.exists()


def test_a_tours_file_that_is_not_json_is_one_line(capsys, patrolled, tmp_path):
    out = tmp_path / "report"
    rc, _, err = run_main(capsys, "report", patrolled / "scene.toml", "--tours", _write(tmp_path, "{cycle_s: 20"), "-o", out)
    assert_bad_input(rc, err, "--tours", "not a JSON")
    rc, _, err = run_main(capsys, "report", patrolled / "scene.toml", "--tours", tmp_path / "none.json", "-o", out)
    assert_bad_input(rc, err, "--tours", "no such file")
    assert not out.exists()
