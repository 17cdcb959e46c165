"""Heightmap scenes: raster files and their orientation, the blocky mesh, the ROI mask.

Truths are by hand: small rasters whose flipped rows are written out, a single
raised block whose ray hits and sight lines follow from similar triangles.
Heights are multiples of 1/4 m, exact in the float32 raycaster, so the grid's
heights compare within 1e-6 m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from ptz3d.grid import make_grid
from ptz3d.raycast import raycasting_scene
from ptz3d.site import Site, scene_mesh
from ptz3d.scene import Scene
from ptz3d.errors import RasterError
from ptz3d.files.rasters import grid_shape, load_heightmap, load_roi_mask, roi_mask, write_png
from ptz3d.terrain import heightmap_mesh

# A 3 x 2 heightmap as a file holds it: row 0 is the north edge.
FILE_ROWS = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.25]])
# ... and as ptz3d holds it: row 0 at the south (y = 0).
SOUTH_UP = np.array([[5.0, 6.25], [3.0, 4.0], [1.0, 2.0]])


def cast(mesh, origin, direction) -> float:
    """Distance along a unit ray to the first hit (inf when none)."""
    from ptz3d.raycast import first_hits

    d = np.asarray(direction, dtype=float)
    return float(first_hits(raycasting_scene(mesh), np.asarray(origin, dtype=float), d[None] / np.linalg.norm(d))[0])


def blocked(mesh, a, b) -> bool:
    """True when the segment a -> b meets the mesh before b (1 mm slack at b)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return cast(mesh, a, b - a) < np.linalg.norm(b - a) - 1e-3


# --------------------------------------------------------------------------
# files and orientation
# --------------------------------------------------------------------------

def test_npy_and_16_bit_png_load_the_same_flipped_rows(tmp_path):
    np.save(tmp_path / "h.npy", FILE_ROWS)
    # Written with Pillow directly, in centimetres: 16-bit greyscale.
    Image.fromarray((FILE_ROWS * 100).astype(np.uint16)).save(tmp_path / "h.png")
    assert Image.open(tmp_path / "h.png").mode == "I;16"
    a = load_heightmap(tmp_path / "h.npy")
    b = load_heightmap(tmp_path / "h.png", scale=0.01)
    assert a.shape == b.shape == (3, 2) and a.dtype == b.dtype == np.float64
    np.testing.assert_array_equal(a, SOUTH_UP)
    np.testing.assert_allclose(b, SOUTH_UP, rtol=0, atol=1e-12)


def test_8_bit_png_and_scale(tmp_path):
    Image.fromarray(np.array([[0, 10], [200, 255]], dtype=np.uint8)).save(tmp_path / "h8.png")
    np.testing.assert_allclose(load_heightmap(tmp_path / "h8.png", scale=0.5), [[100.0, 127.5], [0.0, 5.0]])


def test_write_png_round_trips(tmp_path):
    raster = np.array([[0, 1, 65535], [7, 8, 9]])
    write_png(tmp_path / "r.png", raster)
    np.testing.assert_array_equal(load_heightmap(tmp_path / "r.png"), raster)
    # The file itself is an image: the in-memory south row is at its bottom.
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "r.png")), raster[::-1])


def test_the_south_west_file_pixel_is_cell_0_0_of_the_grid(tmp_path):
    """File row 2 (the bottom of the image), column 0 is x in [0, 5), y in [0, 5).

    Heights within 0.5 m of each other: all ground, whatever the terrain rule
    makes of so small a grid.
    """
    np.save(tmp_path / "h.npy", np.array([[0.5, 0.25], [0.125, 0.375], [0.0, 0.0625]]))
    grid = Site.from_scene(Scene("s", (10.0, 15.0), 5.0, heightmap=tmp_path / "h.npy")).grid
    assert grid.shape == (3, 2) and not grid.building.any()
    r, c = grid.cell_of(np.array([[2.5, 2.5], [7.5, 2.5], [2.5, 12.5], [7.5, 12.5]]))
    np.testing.assert_allclose(grid.height[r, c], [0.0, 0.0625, 0.5, 0.25], rtol=0, atol=1e-6)


BAD_RASTERS = [
    pytest.param("rgb.png", lambda p: Image.new("RGB", (2, 2)).save(p), "colour", id="colour-png"),
    pytest.param("pal.png", lambda p: Image.new("P", (2, 2)).save(p), "palette", id="palette-png"),
    pytest.param("junk.png", lambda p: p.write_bytes(b"not a png at all"), "cannot read", id="unreadable-png"),
    pytest.param("junk.npy", lambda p: p.write_bytes(b"\x93NUMPY garbage"), "cannot read", id="unreadable-npy"),
    pytest.param("nan.npy", lambda p: np.save(p, np.array([[0.0, np.nan]])), "NaN", id="nan"),
    pytest.param("inf.npy", lambda p: np.save(p, np.array([[np.inf, 0.0]])), "NaN or infinite", id="inf"),
    pytest.param("empty.npy", lambda p: np.save(p, np.zeros((0, 3))), "empty", id="empty"),
    pytest.param("line.npy", lambda p: np.save(p, np.zeros(4)), "not (rows, columns)", id="one-dimensional"),
    pytest.param("text.npy", lambda p: np.save(p, np.array([["a", "b"]])), "not numbers", id="strings"),
    pytest.param("h.tif", lambda p: p.write_bytes(b"II*\x00"), "not .tif", id="suffix"),
    pytest.param("missing.npy", None, "no such heightmap", id="missing"),
]


@pytest.mark.parametrize("name, make, problem", BAD_RASTERS)
def test_bad_heightmap_file(tmp_path, name, make, problem):
    path = tmp_path / name
    if make is not None:
        make(path)
    with pytest.raises(RasterError) as info:
        load_heightmap(path)
    text = str(info.value)
    assert text.startswith(name) and problem in text and "\n" not in text, text


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan")])
def test_bad_scale(tmp_path, scale):
    np.save(tmp_path / "h.npy", FILE_ROWS)
    with pytest.raises(RasterError, match="not a positive number"):
        load_heightmap(tmp_path / "h.npy", scale)


def test_roi_mask_orientation_and_shape(tmp_path):
    file_rows = np.array([[0, 255], [0, 0], [255, 0]], dtype=np.uint8)
    Image.fromarray(file_rows).save(tmp_path / "roi.png")
    np.save(tmp_path / "roi.npy", file_rows > 0)
    for name in ("roi.png", "roi.npy"):
        np.testing.assert_array_equal(load_roi_mask(tmp_path / name, (3, 2)), [[True, False], [False, False], [False, True]])
    with pytest.raises(RasterError) as info:
        load_roi_mask(tmp_path / "roi.png", (2, 3))
    assert "is 3 x 2 cells" in str(info.value) and "the grid is 2 x 3" in str(info.value)


def test_grid_shape_counts_like_make_grid():
    for size, interval in [((545.0, 365.0), 5.0), ((10.0, 10.0), 3.0), ((0.3, 0.7), 0.1)]:
        assert grid_shape(size, interval) == make_grid(Scene("s", size, interval)).shape


# --------------------------------------------------------------------------
# the blocky mesh
# --------------------------------------------------------------------------

# 5 x 5 cells of 2 m at z = 0 with one block of 4 m on cell (2, 2): x, y in [4, 6].
BLOCK = np.zeros((5, 5))
BLOCK[2, 2] = 4.0


def test_block_mesh_tops_and_walls():
    m = heightmap_mesh(BLOCK, 2.0)
    # 25 tops of 4 m^2, four walls of 2 m x 4 m; the border is at the minimum: no wall.
    assert len(m.faces) == 2 * 25 + 2 * 4
    assert m.area == pytest.approx(25 * 4.0 + 4 * 8.0)
    np.testing.assert_allclose(m.bounds, [[0, 0, 0], [10, 10, 4]])
    # Tops face up; each wall faces away from the block.
    n, centres = m.face_normals, m.triangles_center
    walls = np.abs(n[:, 2]) < 1e-9
    np.testing.assert_allclose(n[~walls], [[0, 0, 1]] * int((~walls).sum()), atol=1e-12)
    outward = (centres[walls, :2] - 5.0) * n[walls, :2]
    assert np.all(outward.sum(axis=1) > 0)


def test_border_walls_go_down_to_the_minimum():
    m = heightmap_mesh(np.array([[1.0, 3.0]]), 1.0)
    # Tops 2, the wall between (1 x 2 m), and border walls of the 3 m cell (3 sides x 2 m).
    assert m.area == pytest.approx(2 * 1.0 + 2.0 + 3 * 2.0)
    assert cast(m, [1.5, 0.5, 10.0], [0, 0, -1]) == pytest.approx(7.0)
    # A horizontal ray from the east at 2 m meets the border wall of the 3 m cell at x = 2.
    assert cast(m, [5.0, 0.5, 2.0], [-1, 0, 0]) == pytest.approx(3.0)


def test_downward_rays_hit_the_block_top_or_the_ground():
    m = heightmap_mesh(BLOCK, 2.0)
    assert cast(m, [5.0, 5.0, 10.0], [0, 0, -1]) == pytest.approx(6.0)   # top at 4 m
    assert cast(m, [4.1, 5.9, 10.0], [0, 0, -1]) == pytest.approx(6.0)   # near its corner
    assert cast(m, [3.0, 5.0, 10.0], [0, 0, -1]) == pytest.approx(10.0)  # beside it: the ground
    assert cast(m, [5.0, 7.0, 10.0], [0, 0, -1]) == pytest.approx(10.0)


@pytest.mark.parametrize("axis", [0, 1])
def test_line_of_sight_across_the_block(axis):
    """From A = (1, 5, h) to B = (9, 5, 0), along x (or y, mirrored): the line
    descends toward B, so over the block it is lowest at the block's far edge
    u = 6, where it stands at z(6) = h (9 - 6) / 8 = 3 h / 8. It is blocked
    exactly when that is below the 4 m top: h < 32 / 3 = 10.67 m."""
    m = heightmap_mesh(BLOCK, 2.0)

    def point(u, z):
        return [u, 5.0, z] if axis == 0 else [5.0, u, z]

    # Blocked: h = 8, z(6) = 3 < 4; the line meets the top at z = 4, u = 5,
    # at distance sqrt(4^2 + 4^2) from A.
    assert blocked(m, point(1.0, 8.0), point(9.0, 0.0))
    assert cast(m, np.array(point(1.0, 8.0)), np.array(point(9.0, 0.0)) - point(1.0, 8.0)) == pytest.approx(np.hypot(4, 4), abs=1e-4)
    # Clear: h = 12, z(6) = 4.5 > 4.
    assert not blocked(m, point(1.0, 12.0), point(9.0, 0.0))
    for h in np.arange(0.5, 16.0, 0.5):
        if abs(3 * h / 8 - 4.0) > 0.05:
            assert blocked(m, point(1.0, h), point(9.0, 0.0)) == (3 * h / 8 < 4.0), h


def test_heightmap_mesh_refuses_bad_input():
    with pytest.raises(ValueError):
        heightmap_mesh(np.zeros((0, 2)), 1.0)
    with pytest.raises(ValueError):
        heightmap_mesh(np.array([[np.nan]]), 1.0)
    with pytest.raises(ValueError):
        heightmap_mesh(np.zeros((2, 2)), 0.0)


# --------------------------------------------------------------------------
# heightmap scenes on the grid
# --------------------------------------------------------------------------

def terrace_scene(tmp_path, roi: np.ndarray | None = None) -> tuple[Scene, np.ndarray, np.ndarray]:
    """20 x 16 cells of 1 m: ground 0 m in the south half, a 1.5 m terrace in the
    north, +0.25 m east of x = 14, and two blocks that are buildings (10 m and
    7.25 m above the terrace). Returns the scene, the heights and the blocks."""
    h = np.zeros((16, 20))
    h[8:] = 1.5
    h[:, 14:] += 0.25
    tall = np.zeros(h.shape, dtype=bool)
    tall[3:6, 4:8] = True
    tall[10:13, 2:5] = True
    h[3:6, 4:8] = 10.0
    h[10:13, 2:5] = 8.75
    np.save(tmp_path / "h.npy", h[::-1])  # a file: north row first
    mask = None
    if roi is not None:
        Image.fromarray(np.where(roi[::-1], 255, 0).astype(np.uint8)).save(tmp_path / "roi.png")
        mask = tmp_path / "roi.png"
    return Scene("terrace", (20.0, 16.0), 1.0, heightmap=tmp_path / "h.npy", roi_mask=mask), h, tall


def test_make_grid_on_a_heightmap_scene(tmp_path):
    scene, h, tall = terrace_scene(tmp_path)
    assert scene.has_terrain and scene.mesh is None  # the grid treats it as a scene with its own ground
    grid = Site.from_scene(scene).grid
    assert grid.shape == (16, 20)
    np.testing.assert_array_equal(grid.building, tall)
    np.testing.assert_allclose(grid.height[~tall], h[~tall], rtol=0, atol=1e-6)
    np.testing.assert_allclose(grid.points[:, 2], h[~tall], rtol=0, atol=1e-6)
    np.testing.assert_allclose(grid.surface, h, rtol=0, atol=1e-6)
    # Under the blocks, the terrain around them.
    np.testing.assert_allclose(grid.height[3:6, 4:8], 0.0, atol=1e-6)
    np.testing.assert_allclose(grid.height[10:13, 2:5], 1.5, atol=1e-6)


def test_scene_mesh_of_a_heightmap_scene(tmp_path):
    scene, h, _ = terrace_scene(tmp_path)
    m = scene_mesh(scene)
    ref = heightmap_mesh(h, 1.0)
    np.testing.assert_array_equal(m.vertices, ref.vertices)
    np.testing.assert_array_equal(m.faces, ref.faces)


def test_roi_mask_excludes_buildings(tmp_path):
    roi = np.zeros((16, 20), dtype=bool)
    roi[2:7, 2:12] = True  # overlaps the 10 m block at rows 3-5, columns 4-7
    scene, _, tall = terrace_scene(tmp_path, roi)
    grid = Site.from_scene(scene).grid
    got = roi_mask(scene, grid)
    np.testing.assert_array_equal(got, roi & ~tall)
    assert got.sum() == 5 * 10 - 3 * 4
    # Without a mask file: every ground cell.
    scene, _, tall = terrace_scene(tmp_path)
    np.testing.assert_array_equal(roi_mask(scene, Site.from_scene(scene).grid), ~tall)


def test_roi_mask_on_a_flat_scene(tmp_path):
    from ptz3d.scene import Building

    np.save(tmp_path / "roi.npy", np.ones((4, 6)))
    scene = Scene("flat", (6.0, 4.0), 1.0, buildings=(Building((0.0, 0.0), (2.0, 1.0, 3.0)),), roi_mask=tmp_path / "roi.npy")
    grid = Site.from_scene(scene).grid
    np.testing.assert_array_equal(roi_mask(scene, grid), grid.ground)
    assert roi_mask(scene, grid).sum() == 24 - 2  # the building's two cells (centres inside it)


def test_scene_refuses_a_mesh_and_a_heightmap(tmp_path):
    with pytest.raises(ValueError, match="not both"):
        Scene("s", (2.0, 3.0), 1.0, mesh=tmp_path / "m.glb", heightmap=tmp_path / "h.npy")
    # A heightmap is not a mesh: replacing it leaves no mesh behind, and dropping it leaves flat ground.
    import dataclasses

    s = Scene("s", (2.0, 3.0), 1.0, heightmap=tmp_path / "h.npy")
    t = dataclasses.replace(s, heightmap=tmp_path / "g.png")
    assert t.heightmap == tmp_path / "g.png" and t.mesh is None and t.has_terrain
    assert not dataclasses.replace(s, heightmap=None).has_terrain


# --------------------------------------------------------------------------
# the bundled campus (assets/campus, written by tools/make_campus.py)
# --------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
CAMPUS = ROOT / "assets" / "campus"


def make_campus():
    """tools/make_campus.py as a module (tools/ is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_campus", ROOT / "tools" / "make_campus.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_campus_is_what_the_tool_writes(tmp_path):
    make_campus().write_campus(tmp_path)
    names = ("campus.toml", "campus_heights.png", "campus_roi.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    assert (tmp_path / "campus.toml").read_text(encoding="utf-8") == (CAMPUS / "campus.toml").read_text(encoding="utf-8")
    for name in names[1:]:
        with Image.open(tmp_path / name) as new, Image.open(CAMPUS / name) as old:
            assert new.mode == old.mode and new.size == old.size
            np.testing.assert_array_equal(np.asarray(new), np.asarray(old))
    assert sum(p.stat().st_size for p in CAMPUS.iterdir()) < 200_000


def test_campus_scene():
    from ptz3d.files.scene_file import read_scene

    mc = make_campus()
    scene = read_scene(CAMPUS / "campus.toml")
    grid = Site.from_scene(scene).grid
    assert grid.shape == (73, 109) and grid.shape[0] * grid.shape[1] == 7957
    assert scene.interval == 5.0 and scene.height_scale == 0.01
    roi = roi_mask(scene, grid)
    assert abs(int(roi.sum()) - 1708) <= 0.05 * 1708
    assert [c.name for c in scene.cameras] == ["A", "B", "C", "D", "E"]
    # The grid finds exactly the tool's buildings, 10-25 of them, and the heights of the file.
    np.testing.assert_array_equal(grid.building, mc.building_mask())
    assert 10 <= len(mc.BUILDINGS) <= 25
    heights = mc.heights()
    np.testing.assert_allclose(grid.height[grid.ground], heights[grid.ground], rtol=0, atol=1e-6)
    np.testing.assert_allclose(grid.surface, heights, rtol=0, atol=1e-6)
    tall = heights - mc.ground()
    assert 8.0 <= tall[grid.building].min() and tall[grid.building].max() <= 30.0
    # Ground 0-6 m; somewhere two neighbouring ROI cells differ by more than 5 m (a target may not pass).
    assert grid.height[grid.ground].min() == 0.0 and grid.height[grid.ground].max() == 6.0
    steps = [(np.abs(np.diff(grid.height, axis=a)) > 5.0) & np.delete(roi, -1, a) & np.delete(roi, 0, a) for a in (0, 1)]
    assert sum(int(s.sum()) for s in steps) > 0
    # Cameras 6-15 m above the ground under them, tilted 10-35 degrees, tilt and zoom pinned.
    for cam in scene.cameras:
        r, c = grid.cell_of(np.array([cam.position[:2]]))
        assert grid.ground[r[0], c[0]] and 6.0 <= cam.position[2] - grid.height[r[0], c[0]] <= 15.0
        assert 10.0 <= np.degrees(cam.tilt) <= 35.0 and cam.tilt_range == (cam.tilt, cam.tilt)
        assert cam.zoom_range == (cam.zoom, cam.zoom)


def test_campus_cameras_cover_partial_wedges_and_leave_holes():
    """Each camera at its best pan (every 10 degrees) covers a clearly partial
    part of the ROI, none sees all of it over all its pans, and a few ROI cells
    stay uncovered by every camera at every pan."""
    r = make_campus().coverage_report(CAMPUS / "campus.toml")
    assert r["cells"] == 7957
    for c in r["cameras"]:
        assert 0.05 < c["best_pan_fraction"] < 0.3, c
        assert c["best_of_union"] < 0.9 and c["union_fraction"] < 0.6, c
    assert 0 < r["never_covered"] < 0.05 * r["roi_cells"]
