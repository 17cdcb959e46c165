"""The ground and obstacles of a mesh by downward raycasts, and mesh scenes on the grid."""

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.files.scene_writer import write_scene
from ptz3d.mesh import heightmap, load_mesh
from ptz3d.scene import Scene

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
needs_realdata = pytest.mark.skipif(not REALDATA.is_dir(), reason=f"real meshes not found at {REALDATA}")


def plane(size: float, slope: float = 0.0) -> trimesh.Trimesh:
    """A square ground z = slope * x from (0, 0) to (size, size)."""
    v = [[0, 0, 0], [size, 0, slope * size], [size, size, slope * size], [0, size, 0]]
    return trimesh.Trimesh(vertices=v, faces=[[0, 1, 2], [0, 2, 3]])


def box(corner, extents) -> trimesh.Trimesh:
    centre = np.asarray(corner, dtype=float) + np.asarray(extents) / 2
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre))


def test_box_on_flat_ground():
    m = trimesh.util.concatenate([plane(40.0), box((10, 10, 0), (10, 10, 8))])
    xs = np.arange(40) + 0.5
    hm = heightmap(m, xs, xs)
    # The box covers cell centres 10.5 .. 19.5 in x and y: 10 x 10 cells, 8 m tall.
    assert hm.obstacle.sum() == 100
    assert hm.obstacle[10:20, 10:20].all()
    np.testing.assert_allclose(hm.top[hm.obstacle], 8.0, atol=1e-4)
    np.testing.assert_allclose(hm.top[~hm.obstacle], 0.0, atol=1e-4)
    np.testing.assert_allclose(hm.ground, 0.0, atol=1e-4)


def test_slope_is_terrain_not_obstacle():
    # z = 0.1 x rises 4 m over the scene, far more than the 0.5 m threshold.
    m = trimesh.util.concatenate([plane(40.0, 0.1), box((20, 5, 2.0), (6, 6, 5))])
    xs = np.arange(40) + 0.5
    hm = heightmap(m, xs, xs)
    x = np.broadcast_to(xs, (40, 40))
    free = ~hm.obstacle
    np.testing.assert_allclose(hm.top[free], 0.1 * x[free], atol=1e-4)
    assert hm.obstacle.sum() == 36 and hm.obstacle[5:11, 20:26].all()


def test_small_threshold_and_no_hit():
    xs = np.arange(10) + 0.5
    hm = heightmap(box((2, 2, 0), (2, 2, 0.4)), xs, xs)
    # Only the 0.4 m box is hit: below the 0.5 m threshold it is terrain, not an
    # obstacle. Its floor, seen from below, puts the terrain at z = 0, which the
    # cells where nothing is hit take too.
    assert not hm.obstacle.any()
    assert np.isnan(hm.top[0, 0]) and hm.ground[0, 0] == pytest.approx(0.0, abs=1e-4)


def test_building_that_runs_off_the_grid_is_an_obstacle():
    # The opening cannot tell a building cut by the grid's border from a plateau;
    # the ground plane under it, seen from below, can.
    m = trimesh.util.concatenate([plane(40.0), box((0, 0, 0), (30, 30, 10))])
    xs = np.arange(40) + 0.5
    hm = heightmap(m, xs, xs, ground_window=20.0)
    assert hm.obstacle.sum() == 900 and hm.obstacle[:30, :30].all()


def test_sample_intersection_asset():
    from ptz3d.files.scene_file import read_scene

    scene = read_scene(Path(__file__).resolve().parents[1] / "assets" / "intersection.toml")
    p = Problem.from_scene(scene)
    # Four corner buildings of 20.5-22 m x 20.5-22 m, on 0.5 m cells: about 51 % of the ROI.
    assert 0.45 < p.grid.building.mean() < 0.55
    heights = sorted({round(float(h), 2) for h in np.unique(p.grid.surface[p.grid.building])})
    assert heights == [8.15, 12.15, 20.15, 30.15]
    # Road, sidewalks (0.15 m) and zebra stripes (0.02 m) are all ground.
    assert p.grid.points[:, 2].min() == pytest.approx(0.0, abs=1e-4)
    assert p.grid.points[:, 2].max() == pytest.approx(0.15, abs=1e-4)
    assert [round(c.position[2], 2) for c in scene.cameras] == [3.15] * 4
    assert (Path(__file__).resolve().parents[1] / "assets" / "intersection.glb").stat().st_size < 5e6


def test_mesh_scene_grid_and_coverage(tmp_path):
    # A mesh file with a ground plane and one box: the box cells are not samples,
    # the ground samples sit on the mesh, and a nadir camera covers the analytic
    # rectangle, exactly the samples it covers over flat ground without a mesh
    # (the mesh ground under every sample does not hide it).
    path = tmp_path / "plaza.ply"
    trimesh.util.concatenate([plane(60.0), box((40, 40, 0), (10, 10, 12))]).export(path)
    cam = PTZCamera("C1", (20.0, 20.0, 10.0))
    scene_file = write_scene(Scene("m", (60.0, 60.0), 0.25, cameras=(cam,), mesh=path), tmp_path / "s.toml")
    from ptz3d.files.scene_file import read_scene

    p = Problem.from_scene(read_scene(scene_file))
    assert p.grid.building.sum() == 40 * 40
    np.testing.assert_allclose(p.grid.points[:, 2], 0.0, atol=1e-4)
    hfov, vfov = cam.fov
    expected = 2 * 10 * math.tan(hfov / 2) * 2 * 10 * math.tan(vfov / 2)
    covered = p.coverage([cam]).indices[0]
    assert len(covered) * 0.25**2 == pytest.approx(expected, rel=0.03)
    flat = Problem.from_scene(Scene("flat", (60.0, 60.0), 0.25, cameras=(cam,)))
    flat_xy = flat.grid.points[flat.coverage([cam]).indices[0], :2]
    np.testing.assert_array_equal(p.grid.points[covered, :2], flat_xy)


@needs_realdata
def test_street_canyon_heightmap():
    m = load_mesh(REALDATA / "sionna_simple_street_canyon_merged.ply", origin=(-90.0, -60.0, 0.0))
    xs, ys = np.arange(180) + 0.5, np.arange(120) + 0.5
    hm = heightmap(m, xs, ys)
    assert np.isfinite(hm.top).all()
    assert abs(np.median(hm.ground)) < 0.1  # the file's ground plane is at z = -0.03
    tops = hm.top[hm.obstacle]
    # Six box buildings, the tallest about 51 m: obstacles cover roughly a quarter of the ROI.
    assert 0.15 < hm.obstacle.mean() < 0.35
    assert 5.0 < tops.min() and 45.0 < tops.max() < 55.0


@needs_realdata
def test_etoile_and_delft_heightmaps():
    etoile = load_mesh(REALDATA / "sionna_etoile_merged.ply", origin=(-426.8, -338.1, 0.0))
    hm = heightmap(etoile, np.arange(850) + 0.5, np.arange(676) + 0.5)
    assert np.allclose(np.percentile(hm.ground, [1, 99]), 0.0, atol=0.1)
    assert 0.1 < hm.obstacle.mean() < 0.4 and 40.0 < np.nanmax(hm.top) <= 50.5
    # Delft sits in the Dutch national grid: the scene file's origin re-centres it.
    delft = load_mesh(REALDATA / "3dfier_testarea.obj", origin=(84616.5, 447423.0, 0.0))
    np.testing.assert_allclose(delft.bounds[0, :2], 0.0, atol=0.1)
    hm = heightmap(delft, np.arange(520) + 0.5, np.arange(325) + 0.5)
    assert -1.0 < np.median(hm.ground) < 1.0
    assert hm.obstacle.any() and 8.0 < np.nanmax(hm.top) < 15.0


def _scene_text(mesh: str, extra: str = "", size=(60.0, 60.0), cameras: str = "") -> str:
    return (f'version = 1\n[scene]\nsize = [{size[0]}, {size[1]}]\ninterval = 1.0\nmesh = "{mesh}"\n{extra}\n{cameras}')


def _one_line_exit_2(argv, capsys):
    from ptz3d.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ptz3d: error:")
    return err[0]


def test_mesh_path_that_leaves_the_scene_folder(tmp_path, capsys):
    (tmp_path / "m.ply").write_bytes(b"")
    sub = tmp_path / "scenes"
    sub.mkdir()
    (sub / "s.toml").write_text(_scene_text("../m.ply"))
    line = _one_line_exit_2(["scene", "check", str(sub / "s.toml")], capsys)
    assert "scene.mesh" in line and "leaves the scene file's folder" in line


@pytest.mark.parametrize("units, words", [(1000.0, "units"), (0.001, "units")])
def test_absurd_scale_is_refused(tmp_path, capsys, units, words):
    trimesh.util.concatenate([plane(60.0), box((10, 10, 0), (5, 5, 5))]).export(tmp_path / "m.ply")
    (tmp_path / "s.toml").write_text(_scene_text("m.ply", f"units = {units}"))
    line = _one_line_exit_2(["evaluate", str(tmp_path / "s.toml")], capsys)
    assert "scene.mesh" in line and words in line


def test_mesh_far_from_the_origin_asks_for_an_origin(tmp_path, capsys):
    m = trimesh.util.concatenate([plane(60.0), box((10, 10, 0), (5, 5, 5))])
    m.apply_translation([84600.0, 447400.0, 0.0])
    m.export(tmp_path / "m.ply")
    (tmp_path / "s.toml").write_text(_scene_text("m.ply"))
    line = _one_line_exit_2(["evaluate", str(tmp_path / "s.toml")], capsys)
    assert "origin" in line and "84600" in line


def test_camera_inside_a_mesh_building_is_refused(tmp_path, capsys):
    trimesh.util.concatenate([plane(60.0), box((10, 10, 0), (10, 10, 12))]).export(tmp_path / "m.ply")
    cams = '[[cameras]]\nname = "C1"\nposition = [15.0, 15.0, 8.0]\n'
    (tmp_path / "s.toml").write_text(_scene_text("m.ply", cameras=cams))
    out = tmp_path / "map.png"
    line = _one_line_exit_2(["plot", str(tmp_path / "s.toml"), "-o", str(out)], capsys)
    assert "cameras[0].position" in line and "inside a building of the mesh" in line
    assert not out.exists()
    # On the roof it is fine.
    (tmp_path / "s.toml").write_text(_scene_text("m.ply", cameras=cams.replace("8.0]", "13.0]")))
    from ptz3d.cli import main

    assert main(["evaluate", str(tmp_path / "s.toml"), "--json"]) == 0


@needs_realdata
@pytest.mark.slow
@pytest.mark.parametrize("name, origin, size, cams", [
    # Cameras on open ground (at least 15 m, resp. 10 m, from any obstacle), on the
    # Etoile's ring around the Arc de Triomphe and in the Delft block's streets.
    ("sionna_etoile_merged.ply", (-426.8, -338.1, 0.0), (850.0, 676.0), [(427.0, 380.0, 15.0), (390.0, 300.0, 15.0), (500.0, 300.0, 15.0)]),
    ("3dfier_testarea.obj", (84616.5, 447423.0, 0.0), (520.0, 325.0), [(100.0, 100.0, 12.0), (200.0, 200.0, 12.0), (400.0, 250.0, 12.0)]),
])
def test_solve_on_real_meshes(tmp_path, capsys, name, origin, size, cams):
    import json

    from ptz3d.cli import main

    import shutil

    shutil.copy(REALDATA / name, tmp_path / name)  # a scene file names only files in its folder
    cameras = "".join(f'[[cameras]]\nname = "C{i}"\nposition = [{x}, {y}, {z}]\n' for i, (x, y, z) in enumerate(cams))
    text = (f'version = 1\n[scene]\nsize = [{size[0]}, {size[1]}]\ninterval = 4.0\nmesh = "{name}"\n'
            f'origin = [{origin[0]}, {origin[1]}, {origin[2]}]\n{cameras}')
    (tmp_path / "s.toml").write_text(text)
    assert main(["solve", str(tmp_path / "s.toml"), "--method", "pq-vpf", "--iterations", "10", "-o", str(tmp_path / "o"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    start = json.loads((tmp_path / "o" / "result.json").read_text())["history"][0]
    assert doc["coverage"] > start["coverage"] and 0 < doc["samples"] < size[0] * size[1] / 16


@pytest.mark.slow
def test_intersection_asset_is_what_the_tool_writes(tmp_path):
    from PIL import Image

    from ptz3d.procedural import write_intersection

    glb, toml = write_intersection(tmp_path)
    assets = Path(__file__).resolve().parents[1] / "assets"
    assert toml.read_text() == (assets / "intersection.toml").read_text()
    assert glb.read_bytes() == (assets / "intersection.glb").read_bytes()
    # The panoramas are renders: the same up to the rasteriser (PSNR >= 40 dB).
    for name in ("C1", "C2", "C3", "C4"):
        a, b = (np.asarray(Image.open(d / "intersection_panoramas" / f"{name}.jpg"), dtype=float) for d in (tmp_path, assets))
        assert 10 * np.log10(255.0 ** 2 / max(np.mean((a - b) ** 2), 1e-12)) >= 40.0
