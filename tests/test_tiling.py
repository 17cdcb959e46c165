"""Tiles: the cut of the ROI, each tile's halo and window, its scene, and a tiled solve (in process and on Dask)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely

from conftest import assert_bad_input, run_main
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, options_for, solve
from ptz3d.files.scene_writer import write_scene
from ptz3d.procedural import box_city
from ptz3d.scene import Building, Requirement, Scene
from ptz3d.site import Site
from ptz3d.tiling import TilingError, camera_reach, in_core, plan_tiles, solve_tiled, tile_scene

OPTIONS = options_for("local-search")


def _strip(n: int = 8, length: float = 480.0) -> Scene:
    cams = tuple(PTZCamera(f"C{k}", (30.0 + 60.0 * k, 20.0, 10.0), pan=0.3 * k, tilt=0.6) for k in range(n))
    return Scene("strip", (length, 40.0), 1.0, cameras=cams)


def test_reach_is_the_range_one_zoom_step_past_the_grid():
    # f_px(1) = 640 / tan(30 deg) = 1108.5 px, R(1) = 44.34 m at 25 px/m; one step of 2^0.5 past zoom 1.
    cam = PTZCamera("c", (0.0, 0.0, 10.0))
    assert camera_reach(cam, OPTIONS, 25.0) == pytest.approx(640 / math.tan(math.radians(30)) / 25 * math.sqrt(2), rel=1e-9)


def test_tiles_cut_the_roi_once_every_camera_has_one_tile_and_windows_are_two_halos_wide():
    scene = box_city(500.0, 0)
    tiles = plan_tiles(scene, 9, OPTIONS, 25.0)
    assert len(tiles) == 9
    cores = [shapely.box(*t.core) for t in tiles]
    assert shapely.union_all(cores).area == pytest.approx(500.0 * 500.0)
    assert sum(c.area for c in cores) == pytest.approx(500.0 * 500.0)          # no overlap
    xy = np.array([c.position[:2] for c in scene.cameras])
    owners = np.array([in_core(xy, t, scene.size) for t in tiles])
    assert (owners.sum(axis=0) == 1).all()
    reach = camera_reach(scene.cameras[0], OPTIONS, 25.0)                     # every camera alike: one reach
    for t in tiles:
        assert t.halo == pytest.approx(reach)
        x0, y0, x1, y1 = t.window
        assert x0 == max(0.0, math.floor(t.core[0] - 2 * reach)) and x1 == min(500.0, math.ceil(t.core[2] + 2 * reach))
        assert min(t.core[2] - t.core[0], t.core[3] - t.core[1]) >= 2 * t.halo
    # A checkerboard: side neighbours never share a colour.
    colour = {t.index: t.colour for t in tiles}
    assert all(colour[(i, j)] != colour[(i + 1, j)] for i in range(2) for j in range(3))
    assert all(colour[(i, j)] != colour[(i, j + 1)] for i in range(3) for j in range(2))


def test_too_many_tiles_are_refused_with_the_most_that_fit():
    with pytest.raises(TilingError, match=r"use --tiles 3 or fewer"):
        plan_tiles(_strip(), 4, OPTIONS, 25.0)          # 480 m / (2 x 62.7 m) = 3.8


def test_a_tile_scene_keeps_what_reaches_into_the_window_moved_to_its_corner():
    scene = Scene("s", (100.0, 100.0), 1.0, buildings=(Building((45.0, 10.0), (10.0, 10.0, 5.0)),
                                                       Building((80.0, 80.0), (5.0, 5.0, 5.0))),
                  cameras=(PTZCamera("A", (30.0, 30.0, 10.0)), PTZCamera("B", (70.0, 30.0, 10.0))),
                  requirements=(Requirement("zone", 62.5, "observe",
                                            polygon=((40.0, 0.0), (60.0, 0.0), (60.0, 20.0), (40.0, 20.0))),))
    sub, mesh = tile_scene(scene, (0.0, 0.0, 50.0, 50.0))
    assert mesh is None and sub.size == (50.0, 50.0)
    assert [b.corner for b in sub.buildings] == [(45.0, 10.0)]           # crosses the border: kept whole
    assert [c.name for c in sub.cameras] == ["A"]
    zone = shapely.Polygon(sub.requirements[0].polygon)
    assert zone.area == pytest.approx(10.0 * 20.0)                      # cut at x = 50
    moved, _ = tile_scene(scene, (50.0, 0.0, 100.0, 50.0))
    assert [c.position for c in moved.cameras] == [(20.0, 30.0, 10.0)]


def test_one_tile_is_the_untiled_solve(tmp_path):
    scene = _strip(4, 240.0)
    path = write_scene(scene, tmp_path / "strip.toml")
    options = {"iterations": 10, "seed": 0}
    tiles = plan_tiles(scene, 1, OPTIONS, 25.0)
    tiled = solve_tiled(path, scene, tiles, options, 25.0, rounds=1)
    untiled = solve(Problem(Site.from_scene(scene)), "local-search", **options)
    assert [(c.pan, c.tilt, c.zoom) for c in tiled.cameras] == [(c.pan, c.tilt, c.zoom) for c in untiled.cameras]


def test_tiles_on_dask_give_the_in_process_answer(tmp_path):
    from ptz3d.tiling import dask_client

    scene = _strip(8)
    path = write_scene(scene, tmp_path / "strip.toml")
    options = {"iterations": 5, "seed": 0}
    tiles = plan_tiles(scene, 3, OPTIONS, 25.0)
    here = solve_tiled(path, scene, tiles, options, 25.0)
    with dask_client("local:2") as client:
        there = solve_tiled(path, scene, tiles, options, 25.0, client=client)
        client.cluster.close()
    assert there.cameras == here.cameras
    section = there.section()
    assert section["count"] == 3 and section["passes"] == 4 and len(section["runs"]) == 6
    assert all(r["worker"].startswith("tcp://") for r in section["runs"])


def test_solve_by_tiles_writes_one_result_with_a_tiles_section(tmp_path, capsys):
    import json

    path = write_scene(_strip(6, 360.0), tmp_path / "strip.toml")
    rc, out, _ = run_main(capsys, "solve", path, "--tiles", "2", "--iterations", "5", "-o", tmp_path / "out")
    assert rc == 0 and "2 tiles in 4 passes" in out
    doc = json.loads((tmp_path / "out" / "result.json").read_text())
    assert doc["tiles"]["count"] == 2 and len(doc["tiles"]["runs"]) == 4 and len(doc["cameras"]) == 6


@pytest.mark.parametrize("argv, words", [
    (("--tiles", "2", "--method", "pq-vpf"), ("--tiles", "local-search")),
    (("--dask", "local"), ("--dask", "--tiles")),
    (("--tiles", "zero"), ("--tiles zero", "auto")),
    (("--tiles", "9"), ("--tiles 9", "or fewer")),
    (("--tiles", "2", "--dask", "local:x"), ("--dask local:x", "positive whole number")),
])
def test_bad_tiling_is_one_line(tmp_path, capsys, argv, words):
    path = write_scene(_strip(6, 360.0), tmp_path / "strip.toml")
    rc, _, err = run_main(capsys, "solve", path, *argv, "-o", tmp_path / "out")
    assert_bad_input(rc, err, *words)
    assert not (tmp_path / "out").exists()


def test_a_scheduler_that_does_not_answer_is_one_line_within_the_timeout(tmp_path, capsys, free_port):
    path = write_scene(_strip(6, 360.0), tmp_path / "strip.toml")
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "solve", path, "--tiles", "2", "--dask", f"tcp://127.0.0.1:{free_port}",
                          "-o", tmp_path / "out")
    assert_bad_input(rc, err, f"127.0.0.1:{free_port}", "10 s")
    assert time.perf_counter() - t0 < 30.0 and not (tmp_path / "out").exists()
