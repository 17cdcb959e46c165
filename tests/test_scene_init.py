"""``ptz3d scene init MESH``: a commented draft scene whose guesses are checked against meshes built by hand."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from conftest import run_main, assert_bad_input
from ptz3d import defaults
from ptz3d.budget import memory_budget
from ptz3d.draft import guess_units, guess_up
from ptz3d.files.scene_file import read_scene
from ptz3d.mesh import Y_UP_TO_Z_UP
from ptz3d.site import estimate_bytes

# The hand-built town: a 60 m x 40 m ground plane at z = 5 with its min corner at
# (1000, 2000), and one 10 m x 10 m x 12 m block whose min corner is at (1020, 2010).
TOWN_MIN = (1000.0, 2000.0, 5.0)
TOWN_SIZE = (60.0, 40.0)
BLOCK = ((1020.0, 2010.0), (10.0, 10.0, 12.0))


def town(size=TOWN_SIZE, block=True) -> trimesh.Trimesh:
    x0, y0, z0 = TOWN_MIN
    sx, sy = size
    ground = trimesh.Trimesh([[x0, y0, z0], [x0 + sx, y0, z0], [x0 + sx, y0 + sy, z0], [x0, y0 + sy, z0]],
                             [[0, 1, 2], [0, 2, 3]])
    parts = [ground]
    if block:
        (bx, by), (lx, ly, lz) = BLOCK
        parts.append(trimesh.creation.box((lx, ly, lz), trimesh.transformations.translation_matrix(
            (bx + lx / 2, by + ly / 2, z0 + lz / 2))))
    return trimesh.util.concatenate(parts)


def test_a_metre_z_up_town_gets_its_min_corner_as_origin_and_passes_scene_check(tmp_path, capsys):
    town().export(tmp_path / "town.ply")
    rc, out, err = run_main(capsys, "scene", "init", tmp_path / "town.ply", "-o", tmp_path / "town.toml")
    assert rc == 0, err
    text = (tmp_path / "town.toml").read_text()
    assert "# GUESS" in text  # the guesses are said in comments
    doc = tomllib.loads(text)
    head = doc["scene"]
    assert head["mesh"] == "town.ply"  # relative to the scene file
    assert head["up"] == "z" and head["units"] == 1.0
    assert head["origin"] == pytest.approx(TOWN_MIN, abs=0.01)
    assert head["size"] == pytest.approx(TOWN_SIZE, abs=0.01)
    # 60 m x 40 m fits the finest draft step, 0.5 m: 120 x 80 cells.
    assert head["interval"] == 0.5
    rc, out, err = run_main(capsys, "scene", "check", tmp_path / "town.toml")
    assert rc == 0 and "valid scene" in out, err
    # Mounts: on poles 6 m above the flat ground (z = 5 in the file is scene z = 0), outside the block,
    # at least POLE_CLEARANCE from it and from the ROI border.
    cams = doc["cameras"]
    assert 1 <= len(cams) <= defaults.DRAFT_MAX_CAMERAS
    (bx, by), (lx, ly, _) = BLOCK
    bx, by = bx - TOWN_MIN[0], by - TOWN_MIN[1]
    for c in cams:
        x, y, z = c["position"]
        assert z == pytest.approx(defaults.POLE_HEIGHT, abs=0.02)
        dx, dy = max(bx - x, 0.0, x - (bx + lx)), max(by - y, 0.0, y - (by + ly))
        assert np.hypot(dx, dy) >= defaults.POLE_CLEARANCE - 0.5  # half a cell of slack: cells, not points
        assert min(x, y, TOWN_SIZE[0] - x, TOWN_SIZE[1] - y) >= defaults.POLE_CLEARANCE - 0.5
    positions = np.array([c["position"][:2] for c in cams])
    if len(positions) > 1:  # spread apart, not stacked
        d = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
        assert d[np.triu_indices(len(d), 1)].min() > 5.0


def test_a_centimetre_y_up_mesh_is_guessed_as_such(tmp_path, capsys):
    mesh = town()
    mesh.apply_transform(np.linalg.inv(Y_UP_TO_Z_UP))  # z-up metres to y-up, as glTF is
    mesh.apply_scale(100.0)  # centimetres: 6000 x 4000 units
    mesh.export(tmp_path / "cm.glb")
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "cm.glb")
    assert rc == 0, err
    text = (tmp_path / "cm.toml").read_text()  # the default -o: beside the mesh
    head = tomllib.loads(text)["scene"]
    assert head["up"] == "y" and head["units"] == 0.01
    assert "centimetres" in text
    assert head["size"] == pytest.approx(TOWN_SIZE, abs=0.02)
    scene = read_scene(tmp_path / "cm.toml")  # the checked scene file
    assert scene.units == 0.01 and scene.up == "y"
    rc, _, err = run_main(capsys, "scene", "check", tmp_path / "cm.toml")
    assert rc == 0, err


def test_a_large_mesh_gets_an_interval_whose_samples_fit_the_draft_target_and_the_budget(tmp_path, capsys):
    # 3000 m x 2000 m: 5 m gives 600 x 400 = 240,000 cells (over 200,000); 10 m gives 60,000.
    town(size=(3000.0, 2000.0), block=False).export(tmp_path / "big.ply")
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "big.ply", "--cameras", "2")
    assert rc == 0, err
    scene = read_scene(tmp_path / "big.toml")
    assert scene.interval == 10.0
    cells = int(scene.size[0] // scene.interval) * int(scene.size[1] // scene.interval)
    assert cells == 300 * 200 and cells <= defaults.DRAFT_MAX_SAMPLES
    assert estimate_bytes(scene, 2) <= memory_budget()
    assert len(scene.cameras) == 2


def test_an_existing_file_is_kept_unless_forced(tmp_path, capsys):
    town().export(tmp_path / "town.ply")
    (tmp_path / "town.toml").write_text("mine\n")
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "town.ply")
    assert_bad_input(rc, err, "town.toml", "exists", "--force")
    assert (tmp_path / "town.toml").read_text() == "mine\n"
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "town.ply", "--force")
    assert rc == 0, err
    assert (tmp_path / "town.toml").read_text().startswith("# Draft scene")


def test_a_mesh_outside_the_output_folder_is_refused(tmp_path, capsys):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "scenes").mkdir()
    town().export(tmp_path / "meshes" / "town.ply")
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "meshes" / "town.ply", "-o", tmp_path / "scenes" / "s.toml")
    assert_bad_input(rc, err, "town.ply", "outside the folder", "s.toml")
    assert not (tmp_path / "scenes" / "s.toml").exists()


def test_a_missing_mesh_says_no_such_file(tmp_path, capsys):
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "nothing.glb")
    assert_bad_input(rc, err, "nothing.glb", "no such file")


def test_a_file_that_is_not_a_mesh_is_one_line(tmp_path, capsys):
    (tmp_path / "junk.ply").write_bytes(b"ply\nthis is not a mesh\x00\xff")
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "junk.ply")
    assert_bad_input(rc, err, "junk.ply")
    assert not (tmp_path / "junk.toml").exists()


def test_guess_up_and_units_on_hand_made_cases():
    # A flat 10 x 10 plate facing +z, and the same plate facing +y: all its area faces one axis.
    plate = trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], [[0, 1, 2], [0, 2, 3]])
    assert guess_up(np.asarray(plate.vertices), np.asarray(plate.faces))[0] == "z"
    turned = plate.vertices[:, [0, 2, 1]]
    assert guess_up(np.asarray(turned), np.asarray(plate.faces))[0] == "y"
    assert guess_units(854.0)[0] == 1.0
    assert guess_units(85_400.0)[0] == 0.01  # 854 m in centimetres
    assert guess_units(5_000_000.0)[0] == 0.001  # 5 km in millimetres (50 km as centimetres)


@pytest.mark.slow
def test_the_bundled_intersection_drafts_a_scene_that_checks(tmp_path, capsys):
    assets = Path(__file__).resolve().parents[1] / "assets"
    (tmp_path / "intersection.glb").write_bytes((assets / "intersection.glb").read_bytes())
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "intersection.glb")
    assert rc == 0, err
    scene = read_scene(tmp_path / "intersection.toml")
    assert scene.up == "y" and scene.size == pytest.approx((70.0, 70.0), abs=0.01) and scene.cameras
    rc, _, err = run_main(capsys, "scene", "check", tmp_path / "intersection.toml")
    assert rc == 0, err


def test_no_pole_stands_where_the_mesh_has_no_ground(tmp_path, capsys):
    """An L-shaped town: its bounding box's north-east quarter is void, and gets no suggested mount."""
    x0, y0, z0 = TOWN_MIN
    # Ground on x in [0, 60], y in [0, 20] and on x in [0, 30], y in [20, 40] (metres from the corner).
    quads = [((0, 0), (60, 20)), ((0, 20), (30, 40))]
    parts = []
    for (ax, ay), (bx, by) in quads:
        parts.append(trimesh.Trimesh([[x0 + ax, y0 + ay, z0], [x0 + bx, y0 + ay, z0], [x0 + bx, y0 + by, z0], [x0 + ax, y0 + by, z0]],
                                     [[0, 1, 2], [0, 2, 3]]))
    trimesh.util.concatenate(parts).export(tmp_path / "l.ply")
    rc, out, err = run_main(capsys, "scene", "init", tmp_path / "l.ply", "-o", tmp_path / "l.toml", "--cameras", "8")
    assert rc == 0, err
    cams = tomllib.loads((tmp_path / "l.toml").read_text())["cameras"]
    assert len(cams) >= 2
    for c in cams:
        x, y, _ = c["position"]
        assert not (x > 30.0 and y > 20.0), c  # not in the void quarter


def test_poles_on_open_ground_spread_out(tmp_path, capsys):
    """No building, one 60 m x 40 m rectangle: four poles, the first where it is most open, none within 10 m of another.

    (The clearance peaks at 20 m on the segment y = 20, x in [20, 40]; farthest-point
    sampling from there reaches the corners' 2 m clearance, over 20 m away.)
    """
    town(block=False).export(tmp_path / "open.ply")
    rc, out, err = run_main(capsys, "scene", "init", tmp_path / "open.ply", "-o", tmp_path / "open.toml", "--cameras", "4")
    assert rc == 0, err
    xy = np.array([c["position"][:2] for c in tomllib.loads((tmp_path / "open.toml").read_text())["cameras"]])
    assert len(xy) == 4
    assert abs(xy[0, 1] - 20.0) <= 0.75 and 19.0 <= xy[0, 0] <= 41.0
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(4, 1)]
    assert gaps.min() >= 10.0, xy


def uncomment_requirement(text: str) -> str:
    """The scene text with the leading ``# `` taken off every line of its example requirement block."""
    head, block = text.split("# [[requirements]]\n")
    lines = ["[[requirements]]"] + [line.removeprefix("# ") for line in block.splitlines()]
    return head + "\n".join(lines) + "\n"


def test_the_draft_carries_a_commented_requirement_that_reads_when_uncommented(tmp_path, capsys):
    from ptz3d.control import Problem

    town().export(tmp_path / "town.ply")
    rc, _, err = run_main(capsys, "scene", "init", tmp_path / "town.ply", "-o", tmp_path / "town.toml")
    assert rc == 0, err
    text = (tmp_path / "town.toml").read_text()
    # Commented out: the draft means what it did, no requirement, and still checks.
    assert "\n# [[requirements]]\n" in text and "requirements" not in tomllib.loads(text)
    assert read_scene(tmp_path / "town.toml").requirements == ()
    rc, out, err = run_main(capsys, "scene", "check", tmp_path / "town.toml")
    assert rc == 0 and "valid scene" in out, err
    # One comment line before each key, saying what it means.
    block = text.split("# [[requirements]]\n")[1].splitlines()
    keys = [line[2:].split(" = ")[0] for line in block if not line.startswith("# # ")]
    assert keys == ["name", "level", "weight", "min_share", "polygon"]
    for i, line in enumerate(block):
        if not line.startswith("# # "):
            assert block[i - 1].startswith("# # "), line
    # Uncommented: a valid scene whose requirement reads back with the block's values.
    (tmp_path / "req.toml").write_text(uncomment_requirement(text))
    scene = read_scene(tmp_path / "req.toml")
    (req,) = scene.requirements
    assert (req.name, req.level, req.px_per_m, req.weight, req.min_share) == ("entrance", "recognise", 125.0, 1.0, 0.9)
    # The middle half of the 60 m x 40 m ROI.
    assert req.polygon == ((15.0, 10.0), (45.0, 10.0), (45.0, 30.0), (15.0, 30.0))
    assert req.area == "polygon" and not req.pedestrians
    rc, out, err = run_main(capsys, "scene", "check", tmp_path / "req.toml")
    assert rc == 0 and "valid scene" in out, err
    reqs = Problem.from_scene(scene).requirements  # its zone holds ground samples: the scene evaluates
    assert not reqs.implicit and len(reqs.samples[0]) > 0
