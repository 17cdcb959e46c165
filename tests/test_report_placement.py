"""``ptz3d report`` of a ``ptz3d plan`` result: its Placement section (goal, curve, knee, chosen and unused mounts)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

from conftest import assert_bad_input, run_main
from ptz3d.files.results import read_plan_section
from ptz3d.report import UNUSED_MOUNT_ROWS, find_browser, placement_html

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# 60 m x 40 m at 2 m, five mounts and one camera (a mount of its own): a plan of 2 cameras takes about a second.
SCENE = """version = 1
[scene]
name = "yard"
size = [60.0, 40.0]
interval = 2.0
[[buildings]]
corner = [20.0, 10.0]
size = [10.0, 10.0, 12.0]
[[camera_models]]
name = "dome"
[[camera_models]]
name = "tele"
hfov = 30.0
zoom_range = [1.0, 30.0]
cost = 2.5
[[mounts]]
name = "P1"
ground = [5.0, 5.0]
height = 6.0
[[mounts]]
name = "P2"
ground = [55.0, 35.0]
height = 6.0
[[mounts]]
name = "W1"
position = [19.5, 15.0, 5.0]
models = ["dome"]
[[mounts]]
name = "R1"
position = [25.0, 15.0, 13.0]
[[mounts]]
name = "P3"
ground = [45.0, 5.0]
height = 8.0
[[cameras]]
name = "C1"
position = [40.0, 30.0, 6.0]
model = "dome"
"""


def beside_its_scene(planned: Path, folder: Path, doc: dict) -> tuple[Path, Path]:
    """``doc`` as result.json beside a copy of the plan's scene.toml in ``folder`` (a result is read with the scene
    beside it: its ``scene_file`` is the scene the plan started from, whose cameras are not the plan's)."""
    folder.mkdir(exist_ok=True)
    scene = folder / "scene.toml"
    scene.write_bytes((planned / "scene.toml").read_bytes())
    result = folder / "result.json"
    result.write_text(json.dumps(doc), encoding="utf-8")
    return scene, result


def section(page: str, title: str) -> str:
    """The HTML from heading ``title`` to the next h2."""
    start = page.index(f"<h2>{title}</h2>")
    end = page.find("<h2>", start + 1)
    return page[start:end if end >= 0 else len(page)]


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    """``ptz3d plan --mounts scene --cameras 2 -o OUT`` of the yard, run once."""
    from ptz3d.cli import main

    d = tmp_path_factory.mktemp("plan")
    (d / "scene.toml").write_text(SCENE, encoding="utf-8")
    assert main(["plan", str(d / "scene.toml"), "--mounts", "scene", "--cameras", "2", "-o", str(d / "out")]) == 0
    return d / "out"


@pytest.fixture(scope="module")
def plan(planned) -> dict:
    return json.loads((planned / "result.json").read_text(encoding="utf-8"))["plan"]


@pytest.mark.slow  # a plan, then a report: the overview and each camera's view are rendered
def test_the_report_of_a_plan_has_its_placement_section(capsys, planned, plan, tmp_path):
    """HTML, and the PDF where a headless Chromium is installed (as tests/test_report.py prints it)."""
    out = tmp_path / "report"
    rc, stdout, err = run_main(capsys, "report", planned / "scene.toml", "--result", planned / "result.json",
                               "-o", out, "--json", "--pdf")
    assert rc == 0, err
    doc = json.loads(stdout)
    assert doc["plan"] == read_plan_section(plan)  # --json carries the checked section
    if find_browser() is not None:
        assert doc["pdf_note"] is None and (out / "report.pdf").read_bytes().startswith(b"%PDF")
    page = (out / "report.html").read_text(encoding="utf-8")
    assert page.count("<h2>Placement</h2>") == 1
    placement = section(page, "Placement")
    assert "Goal: <b>the best 2 cameras</b>" in placement
    assert f"from {plan['candidates']} candidates" in placement and f"on {plan['mounts']} mounts" in placement
    # The curve, as the report's other figures are: an image beside report.html.
    (src,) = re.findall(r'<img src="([^"]+)"', placement)
    assert src == "images/plan-curve.png" and (out / src).read_bytes()[:8] == PNG_MAGIC
    # The chosen point and the knee in a sentence.
    assert f"The plan chose <b>2 cameras</b>, total cost {plan['cost']:g}, requirement score <b>{plan['score']:.4f}</b>" in placement
    if plan["knee"] is None:
        assert "no knee" in placement
    else:
        assert f"knee of the curve, past which each camera adds less, is at {plan['knee']} cameras" in placement
    # One row per chosen mount: camera, mount, kind, model, cost, pan, tilt, zoom.
    assert len(plan["chosen"]) == 2
    for c in plan["chosen"]:
        row = (f'<tr><td class="name">{c["name"]}</td><td class="name">{c["mount"]}</td><td class="name">{c["kind"]}'
               f'</td><td class="name">{c["model"]}</td><td>{c["cost"]:g}</td><td>{c["pan"]:.1f}</td>'
               f'<td>{c["tilt"]:.1f}</td><td>{c["zoom"]:.2f}</td></tr>')
        assert row in placement, row
    # Then the unused candidates: every mount the plan had and did not take, with where it stands.
    assert len(plan["unused"]) == plan["mounts"] - 2 > 0
    assert f"<h3>Unused candidates ({len(plan['unused'])})</h3>" in placement
    for m in plan["unused"]:
        x, y, z = m["position"]
        row = f'<tr><td class="name">{m["name"]}</td><td class="name">{m["kind"]}</td><td>{x:.2f}, {y:.2f}, {z:.2f}</td></tr>'
        assert row in placement, row
    assert "more.</p>" not in placement
    assert ("Removable" in placement) == bool(plan["removable"])
    # Placement sits after the camera table, before the cameras' own pages.
    assert page.index("<h2>Cameras</h2>") < page.index("<h2>Placement</h2>") < page.index('<section class="camera">')


@pytest.mark.slow
def test_a_result_without_a_plan_has_no_placement_section(capsys, planned, tmp_path):
    """The same cameras from a result without its ``plan`` section (a solve's): no Placement, no curve."""
    doc = json.loads((planned / "result.json").read_text(encoding="utf-8"))
    del doc["plan"]
    scene, result = beside_its_scene(planned, tmp_path / "solved", doc)
    out = tmp_path / "report"
    rc, _, err = run_main(capsys, "report", scene, "--result", result, "-o", out)
    assert rc == 0, err
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Placement" not in page and "plan-curve.png" not in page
    assert not (out / "images" / "plan-curve.png").exists()
    assert "<h2>Cameras</h2>" in page


def test_removable_cameras_and_a_long_list_of_unused_mounts(plan):
    """Removable cameras are named; past UNUSED_MOUNT_ROWS unused mounts the rest are counted; names are escaped."""
    many = copy.deepcopy(plan)
    many["removable"] = ["OLD<1>", "OLD2"]
    many["unused"] = [{"name": f"pole-{i}", "kind": "pole", "position": [float(i), 1.0, 6.0], "cost": 1.0}
                      for i in range(UNUSED_MOUNT_ROWS + 7)]
    page = "\n".join(placement_html(read_plan_section(many), "images/plan-curve.png"))
    assert f"<h3>Unused candidates ({UNUSED_MOUNT_ROWS + 7})</h3>" in page
    assert page.count('<td class="name">pole</td>') == UNUSED_MOUNT_ROWS
    assert f'<td class="name">pole-{UNUSED_MOUNT_ROWS - 1}</td>' in page and f"pole-{UNUSED_MOUNT_ROWS}<" not in page
    assert '<p class="muted">and 7 more.</p>' in page
    assert "<b>OLD&lt;1&gt;, OLD2</b>" in page and "OLD<1>" not in page
    none = copy.deepcopy(plan) | {"removable": []}
    assert "Removable" not in "\n".join(placement_html(read_plan_section(none)))


@pytest.mark.parametrize("goal, words", [
    ({"kind": "cameras", "value": 3}, "Goal: <b>the best 3 cameras</b>"),
    ({"kind": "score", "value": 0.9}, "Goal: <b>the fewest cameras reaching score 0.9</b>"),
    ({"kind": "budget", "value": 12.5}, "Goal: <b>the best score within cost 12.5</b>"),
])
def test_the_goal_in_words(plan, goal, words):
    page = "\n".join(placement_html(read_plan_section(copy.deepcopy(plan) | {"goal": goal})))
    assert words in page


@pytest.mark.parametrize("change, field", [
    (lambda p: p.pop("chosen"), "plan.chosen: missing"),
    (lambda p: p["chosen"][1].update(pan="north"), "plan.chosen[1].pan: 'north' is not a finite number"),
    (lambda p: p["unused"][0].update(position=[1.0, 2.0]), "plan.unused[0].position"),
    (lambda p: p.update(goal={"kind": "speed", "value": 1}), "plan.goal.kind"),
    (lambda p: p.update(knee=2.5), "plan.knee"),
    (lambda p: p["curve"][0].pop("score"), "plan.curve[0].score: missing"),
])
def test_a_bad_plan_section_names_its_field(plan, change, field):
    bad = copy.deepcopy(plan)
    change(bad)
    with pytest.raises(ValueError, match=re.escape(field)):
        read_plan_section(bad)


def test_a_bad_plan_section_is_one_line_before_any_work(capsys, planned, tmp_path):
    doc = json.loads((planned / "result.json").read_text(encoding="utf-8"))
    doc["plan"]["chosen"][0]["zoom"] = None
    scene, result = beside_its_scene(planned, tmp_path / "planned", doc)
    out = tmp_path / "report"
    rc, _, err = run_main(capsys, "report", scene, "--result", result, "-o", out)
    assert_bad_input(rc, err, "--result:", "plan.chosen[0].zoom")
    assert not out.exists()
