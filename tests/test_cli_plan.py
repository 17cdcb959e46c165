"""``ptz3d plan`` as a user runs it: the output set, the chosen mounts, pruning, and one test per bad-input class."""

from __future__ import annotations

import json
import tomllib

import pytest
import trimesh

from conftest import assert_bad_input, run_main
from ptz3d.files.scene_file import read_scene
from ptz3d.mounts import check_mounts, mount_positions
from ptz3d.site import Site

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
[[cameras]]
name = "C1"
position = [40.0, 30.0, 6.0]
model = "dome"
"""
REQUIREMENT = """[[requirements]]
name = "gate"
level = "recognise"
polygon = [[50.0, 0.0], [60.0, 0.0], [60.0, 10.0], [50.0, 10.0]]
"""


def write(tmp_path, text: str, name: str = "scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """``plan --mounts scene --cameras 2 -o OUT`` on the yard (with a recognise zone), run once."""
    from ptz3d.cli import main

    d = tmp_path_factory.mktemp("plan")
    scene = write(d, SCENE + REQUIREMENT)
    out = d / "out"
    assert main(["plan", str(scene), "--mounts", "scene", "--cameras", "2", "-o", str(out)]) == 0
    return scene, out


def test_plan_writes_the_complete_set(planned):
    scene, out = planned
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["plan.png", "result.json", "scene.toml"]
    doc = json.loads((out / "result.json").read_text())
    plan = doc["plan"]
    assert plan["goal"] == {"kind": "cameras", "value": 2}
    assert plan["cameras"] == len(plan["chosen"]) == 2
    assert plan["mounts"] == 5 and plan["candidates"] == 8        # P1, P2, R1 take both models; W1 one; C1 itself
    assert {c["name"] for c in plan["chosen"]} | {u["name"] for u in plan["unused"]} == {"P1", "P2", "W1", "R1", "C1"}
    assert [p["cameras"] for p in plan["curve"]] == sorted(p["cameras"] for p in plan["curve"])
    assert all(b["score"] >= a["score"] for a, b in zip(plan["curve"], plan["curve"][1:]))
    assert plan["score"] == pytest.approx(doc["requirement_score"], abs=1e-9)
    assert plan["cost"] == pytest.approx(sum(c["cost"] for c in plan["chosen"]))


def test_the_planned_scene_holds_the_chosen_cameras_named_after_their_mounts(planned):
    scene, out = planned
    doc = json.loads((out / "result.json").read_text())
    written = read_scene(out / "scene.toml")
    assert sorted(c.name for c in written.cameras) == sorted(c["name"] for c in doc["plan"]["chosen"])
    models = {c["name"]: c["model"] for c in doc["plan"]["chosen"]}
    for cam in written.cameras:
        if models[cam.name] in ("dome", "tele"):
            assert cam.model == models[cam.name]
    assert [m.name for m in written.mounts] == ["P1", "P2", "W1", "R1"]   # the inventory stays for the next plan
    raw = tomllib.loads((out / "scene.toml").read_text())
    assert len(raw["cameras"]) == 2


def test_every_chosen_mount_passes_the_mount_rules(planned):
    scene, out = planned
    doc = json.loads((out / "result.json").read_text())
    site = Site.from_scene(read_scene(scene))
    from ptz3d.scene import Mount

    mounts = [Mount(c["name"], position=tuple(c["position"])) for c in doc["plan"]["chosen"]]
    check_mounts(mounts, mount_positions(mounts, site.grid), site.grid, site.roi)   # raises on a broken rule


def test_plan_lists_the_removable_cameras(tmp_path, capsys):
    # Four cameras side by side 20-35 m from a 10 m x 10 m corner zone, which one of them sees whole
    # (it spans under 30 degrees of pan and 8 of tilt from there): three can go.
    cams = "".join(f'[[cameras]]\nname = "K{i}"\nposition = [{25 + i}.0, 25.0, 8.0]\n' for i in range(4))
    path = write(tmp_path, 'version = 1\n[scene]\nname = "corner"\nsize = [40.0, 40.0]\ninterval = 2.0\n' + cams +
                 '[[requirements]]\nname = "corner"\nlevel = "detect"\npolygon = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]\n')
    rc, out, err = run_main(capsys, "plan", path, "--mounts", "scene", "--score", "0.95", "--json")
    assert rc == 0, err
    plan = json.loads(out)["plan"]
    assert plan["cameras"] == 1
    assert len(plan["removable"]) == 3


@pytest.mark.parametrize("text, field, words", [
    (SCENE.replace("position = [19.5, 15.0, 5.0]", "position = [25.0, 15.0, 5.0]"), "mounts[2].position", ["inside buildings[0]"]),
    (SCENE.replace("position = [19.5, 15.0, 5.0]", "position = [19.5, 15.0, 0.0]"), "mounts[2].position", ["not above the ground"]),
    (SCENE.replace("ground = [5.0, 5.0]", "ground = [75.0, 5.0]"), "mounts[0].ground", ["outside the ROI"]),
    (SCENE.replace('name = "P2"', 'name = "P1"'), "mounts[1].name", []),
    (SCENE.replace('name = "P2"', 'name = "../P2"'), "mounts[1].name", []),
    (SCENE.replace('models = ["dome"]', 'models = ["fisheye"]'), "mounts[2].models", ["unknown model 'fisheye'"]),
    (SCENE.replace('model = "dome"', 'model = "fisheye"'), "cameras[0].model", ["unknown model 'fisheye'"]),
    (SCENE.replace('name = "R1"', 'name = "C1"'), "mounts[3].name", ["also a camera's name"]),
])
def test_a_bad_mount_is_one_line(tmp_path, capsys, text, field, words):
    path = write(tmp_path, text)
    rc, out, err = run_main(capsys, "plan", path, "--cameras", "1", "-o", tmp_path / "out")
    assert_bad_input(rc, err, field, *words)
    assert not (tmp_path / "out").exists()


def test_a_mount_inside_a_building_of_the_mesh_is_one_line(tmp_path, capsys):
    # A 10 m box of the mesh stands at (20..30, 10..20); the mount's centre at 5 m is inside it.
    box = trimesh.creation.box(extents=(10.0, 10.0, 10.0))
    box.apply_translation((25.0, 15.0, 5.0))
    ground = trimesh.creation.box(extents=(60.0, 40.0, 0.2))
    ground.apply_translation((30.0, 20.0, -0.1))
    trimesh.util.concatenate([box, ground]).export(tmp_path / "block.ply")
    text = ('version = 1\n[scene]\nname = "block"\nsize = [60.0, 40.0]\ninterval = 1.0\nmesh = "block.ply"\n'
            '[[mounts]]\nname = "in"\nposition = [25.0, 15.0, 5.0]\n')
    path = write(tmp_path, text)
    rc, out, err = run_main(capsys, "plan", path, "--cameras", "1", "-o", tmp_path / "out")
    assert_bad_input(rc, err, "mounts[0].position", "inside a building")
    assert not (tmp_path / "out").exists()
    rc, out, err = run_main(capsys, "scene", "check", path)       # scene check applies the same rule
    assert_bad_input(rc, err, "mounts[0].position", "inside a building")


@pytest.mark.parametrize("goal, words", [
    (["--cameras", "9"], ["--cameras 9", "above the 5 candidate mounts"]),
    (["--budget", "1.5"], ["--budget 1.5", "below the cheapest camera (2"]),
])
def test_a_goal_no_choice_can_meet_is_one_line(tmp_path, capsys, goal, words):
    # Without the installed camera (which costs nothing): the cheapest is a pole (1) with a dome (1).
    path = write(tmp_path, SCENE[:SCENE.index("[[cameras]]")] if goal[0] == "--budget" else SCENE)
    rc, out, err = run_main(capsys, "plan", path, *goal, "-o", tmp_path / "out")
    assert_bad_input(rc, err, *words)
    assert not (tmp_path / "out").exists()


def test_a_score_above_the_ceiling_gives_the_ceiling(tmp_path, capsys):
    # One low pole in the corner of a large yard cannot see it all: the line gives what it can.
    text = ('version = 1\n[scene]\nname = "big"\nsize = [200.0, 200.0]\ninterval = 4.0\n'
            '[[mounts]]\nname = "P"\nground = [2.0, 2.0]\nheight = 4.0\n')
    path = write(tmp_path, text)
    rc, out, err = run_main(capsys, "plan", path, "--score", "0.99", "-o", tmp_path / "out")
    assert_bad_input(rc, err, "--score 0.99", "above what every candidate together reaches (0.")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["0", "1.5", "abc", "120%"])
def test_a_score_outside_0_1_is_one_line(tmp_path, capsys, value):
    path = write(tmp_path, SCENE)
    rc, out, err = run_main(capsys, "plan", path, "--score", value)
    assert rc == 2 and "--score" in err and err.count("\n") == 1
