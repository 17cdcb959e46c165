"""Camera mounts (ptz3d.mounts): centres, checks and automatic candidates, against truth derived by hand.

The box scene: a flat 60 m x 40 m ROI at 1 m cells and one 10 m x 10 m x 12 m
building whose min corner is (20, 10). Its footprint is the cells whose centres
lie in [20, 30] x [10, 20]: columns 20..29 (x 20.5 .. 29.5) and rows 10..19
(y 10.5 .. 19.5). Its open 4-neighbours are x = 19.5 or 30.5 (y 10.5 .. 19.5)
and y = 9.5 or 20.5 (x 20.5 .. 29.5).
"""

from __future__ import annotations

import shutil
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from ptz3d import defaults
from ptz3d.errors import SceneError
from ptz3d.files.names import name_problem
from ptz3d.files.scene_file import read_scene
from ptz3d.mounts import KINDS, auto_mounts, check_mounts, mount_positions, mount_region, open_ground_mounts
from ptz3d.scene import Building, Mount, Scene
from ptz3d.site import Site

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
ETOILE = REALDATA / "sionna_etoile_merged.ply"

BOX = Building((20.0, 10.0), (10.0, 10.0, 12.0))
FOOT_X, FOOT_Y = (20.5, 29.5), (10.5, 19.5)  # the footprint's outermost cell centres


@pytest.fixture(scope="module")
def box_site() -> Site:
    return Site.from_scene(Scene("t", (60.0, 40.0), 1.0, buildings=(BOX,)))


def ramp_site(tmp_path: Path, block: float = 8.0) -> Site:
    """A 30 m x 20 m heightmap at 1 m cells: ground 0.2 m per column up along x, a 5 x 5 cell block ``block`` m tall.

    File row 0 is the north: file rows 5..9 are grid rows 10..14; columns 10..14.
    The 0.2 m steps stay under the obstacle threshold (0.5 m): terrain, not buildings.
    """
    heights = np.tile(0.2 * np.arange(30), (20, 1))
    heights[5:10, 10:15] += block
    np.save(tmp_path / "ground.npy", heights)
    return Site.from_scene(Scene("ramp", (30.0, 20.0), 1.0, heightmap=tmp_path / "ground.npy"))


def by_kind(mounts, kind):
    return [m for m in mounts if m.kind == kind]


def assert_all_pass(mounts, site):
    positions = mount_positions(mounts, site.grid)
    check_mounts(mounts, positions, site.grid, site.roi)  # raises on the first refused
    names = [m.name for m in mounts]
    assert len(set(names)) == len(names)
    assert all(name_problem(n) is None for n in names)
    return positions


# --- mount_positions -------------------------------------------------------------------------------


def test_a_position_is_the_centre_and_a_pole_is_its_height_above_a_flat_ground(box_site):
    mounts = [Mount("a", position=(1.0, 2.0, 3.0)), Mount("p", ground=(5.2, 7.9), height=6.0)]
    np.testing.assert_array_equal(mount_positions(mounts, box_site.grid), [[1.0, 2.0, 3.0], [5.2, 7.9, 6.0]])
    assert mount_positions([], box_site.grid).shape == (0, 3)


def test_a_pole_on_a_heightmap_adds_the_ground_height_of_its_cell(tmp_path):
    site = ramp_site(tmp_path)
    # The cell under x is column floor(x): ground 0.2 * column (float32 rays: 1e-4).
    mounts = [Mount("p1", ground=(22.5, 7.5), height=6.0), Mount("p2", ground=(3.2, 4.9), height=4.0),
              Mount("fixed", position=(3.2, 4.9, 9.0))]
    z = mount_positions(mounts, site.grid)[:, 2]
    np.testing.assert_allclose(z, [0.2 * 22 + 6.0, 0.2 * 3 + 4.0, 9.0], atol=1e-4)


def test_a_mount_without_a_position_or_a_ground_is_refused(box_site):
    with pytest.raises(ValueError, match=r"mounts\[1\] \(bad\)"):
        mount_positions([Mount("ok", position=(1, 1, 5)), Mount("bad", ground=(1.0, 1.0))], box_site.grid)


# --- check_mounts ---------------------------------------------------------------------------------


def refusal(mounts, site, roi=None) -> SceneError:
    with pytest.raises(SceneError) as err:
        check_mounts(mounts, mount_positions(mounts, site.grid), site.grid, site.roi if roi is None else roi, "s.toml")
    return err.value


def test_a_mount_inside_the_building_is_refused_naming_its_position(box_site):
    err = refusal([Mount("ok", position=(5.0, 5.0, 6.0)), Mount("in", position=(25.0, 15.0, 6.0))], box_site)
    assert err.field == "mounts[1].position"
    assert "inside a building" in err.problem and "surface at 12.00 m" in err.problem
    assert "raise it above 12.00 m" in err.problem
    assert str(err).startswith("s.toml: mounts[1].position: ")


def test_a_mount_below_the_ground_is_refused(box_site):
    err = refusal([Mount("under", position=(5.0, 5.0, -1.0))], box_site)
    assert err.field == "mounts[0].position" and "below the ground" in err.problem


def test_a_pole_standing_on_the_building_is_refused_naming_its_ground(box_site):
    err = refusal([Mount("p", ground=(25.0, 15.0), height=20.0)], box_site)  # above the roof, still on it
    assert err.field == "mounts[0].ground" and "stands on a building" in err.problem


def test_a_pole_of_no_height_is_refused_naming_its_height(box_site):
    err = refusal([Mount("p", ground=(5.0, 5.0), height=0.0)], box_site)
    assert err.field == "mounts[0].height" and "below the ground" in err.problem


def test_a_mount_outside_the_roi_is_refused(box_site):
    roi = box_site.roi.copy()
    roi[:, :10] = False  # x < 10 m is out
    err = refusal([Mount("w", position=(5.0, 20.0, 6.0))], box_site, roi)
    assert err.field == "mounts[0].position" and "outside the region of interest" in err.problem
    err = refusal([Mount("p", ground=(5.0, 20.0), height=6.0)], box_site, roi)
    assert err.field == "mounts[0].ground" and "outside the region of interest" in err.problem
    err = refusal([Mount("off", position=(-5.0, 20.0, 6.0))], box_site)  # off the grid
    assert err.field == "mounts[0].position" and "outside the region of interest" in err.problem
    check_mounts([Mount("in", position=(15.0, 20.0, 6.0))], np.array([[15.0, 20.0, 6.0]]), box_site.grid, roi)


def test_a_roof_counts_in_the_roi_when_its_building_touches_it(box_site):
    roof = [Mount("r", position=(25.0, 15.0, 13.0))]  # the middle of the roof: no ROI cell beside it
    check_mounts(roof, mount_positions(roof, box_site.grid), box_site.grid, box_site.roi)
    region = mount_region(box_site.grid, box_site.roi)
    assert region[box_site.grid.building].all() and not box_site.roi[box_site.grid.building].any()
    roi = np.zeros_like(box_site.roi)
    roi[:, :5] = True  # far from the building: its roof is out
    assert not mount_region(box_site.grid, roi)[box_site.grid.building].any()
    assert refusal(roof, box_site, roi).field == "mounts[0].position"


# --- auto_mounts on the box scene ----------------------------------------------------------------------


def test_every_auto_mount_passes_the_checks_with_safe_unique_names(box_site):
    mounts = auto_mounts(box_site)
    assert_all_pass(mounts, box_site)
    counts = Counter(m.kind for m in mounts)
    assert set(counts) == set(KINDS)
    for kind in KINDS:  # numbered from 1 in each kind
        assert [m.name for m in by_kind(mounts, kind)] == [f"{kind}-{j}" for j in range(1, counts[kind] + 1)]


def test_wall_brackets_stand_over_the_open_cell_beside_each_facade_at_the_bracket_height(box_site):
    walls = by_kind(auto_mounts(box_site), "wall")
    # Each facade is 10 cells (9 m between centres) < PLAN_MOUNT_SPACING, and the four facings never
    # crowd each other: one bracket per facade.
    assert len(walls) == 4
    sides = set()
    for m in walls:
        x, y, z = m.position
        assert m.ground is None and z == pytest.approx(defaults.WALL_MOUNT_HEIGHT)  # min(0 + 5, 12 - 0.5)
        assert not BOX.contains_xy(np.array(x), np.array(y))  # outside the footprint
        # Within one cell of it: the centre of an open 4-neighbour of a footprint cell.
        if x in (FOOT_X[0] - 1, FOOT_X[1] + 1):
            assert FOOT_Y[0] <= y <= FOOT_Y[1]
            sides.add("west" if x < 25 else "east")
        else:
            assert y in (FOOT_Y[0] - 1, FOOT_Y[1] + 1) and FOOT_X[0] <= x <= FOOT_X[1]
            sides.add("south" if y < 15 else "north")
    assert sides == {"west", "east", "south", "north"}


def test_roof_brackets_stand_over_the_footprints_border_at_the_roof_plus_the_offset(box_site):
    roofs = by_kind(auto_mounts(box_site), "roof")
    # The border ring spans 9 m x 9 m (12.7 m corner to corner) < PLAN_MOUNT_SPACING: one bracket.
    assert len(roofs) == 1
    for m in roofs:
        x, y, z = m.position
        assert z == pytest.approx(BOX.size[2] + defaults.ROOF_MOUNT_OFFSET)
        assert FOOT_X[0] <= x <= FOOT_X[1] and FOOT_Y[0] <= y <= FOOT_Y[1]
        assert x in FOOT_X or y in FOOT_Y  # a border cell


def test_poles_stand_on_open_ground_spaced_apart(box_site):
    poles = by_kind(auto_mounts(box_site), "pole")
    assert len(poles) >= 2
    feet = np.array([m.ground for m in poles])
    assert all(m.position is None and m.height == defaults.POLE_HEIGHT for m in poles)
    assert not BOX.contains_xy(feet[:, 0], feet[:, 1]).any()
    r, c = box_site.grid.cell_of(feet)
    assert box_site.grid.ground[r, c].all()
    d = np.linalg.norm(feet[:, None] - feet[None], axis=-1)[np.triu_indices(len(feet), 1)]
    assert d.min() >= defaults.PLAN_MOUNT_SPACING
    # At most one per PLAN_POLE_AREA of open ground: (60 * 40 - 100) / 225 = 10.2.
    assert len(poles) <= round((60 * 40 - 100) / defaults.PLAN_POLE_AREA)


def test_brackets_along_a_long_facade_keep_the_spacing_and_reach_every_facade_cell():
    block = Building((10.0, 10.0), (80.0, 10.0, 12.0))  # cells x 10.5 .. 89.5, y 10.5 .. 19.5
    site = Site.from_scene(Scene("long", (100.0, 40.0), 1.0, buildings=(block,)))
    walls = by_kind(auto_mounts(site, kinds=("wall",)), "wall")
    south = np.array([m.position[:2] for m in walls if m.position[1] == 9.5])
    # A 79 m run at least 25 m apart: at most 4; reaching every cell within 25 m: at least 2.
    assert 2 <= len(south) <= 4
    gaps = np.diff(np.sort(south[:, 0]))
    assert gaps.min() >= defaults.PLAN_MOUNT_SPACING
    cells = np.arange(10.5, 90.0)
    assert np.abs(cells[:, None] - south[None, :, 0]).min(axis=1).max() < defaults.PLAN_MOUNT_SPACING


def test_low_facades_get_their_brackets_lower_or_none():
    low = Building((10.0, 10.0), (10.0, 10.0, 4.0))  # bracket at 4 - 0.5 = 3.5 m
    lower = Building((40.0, 10.0), (10.0, 10.0, 2.5))  # 2.0 m < MOUNT_MIN_HEIGHT: no bracket; roof at 3.5 m
    site = Site.from_scene(Scene("low", (60.0, 40.0), 1.0, buildings=(low, lower)))
    mounts = auto_mounts(site, kinds=("wall", "roof"))
    assert_all_pass(mounts, site)
    walls = np.array([m.position for m in by_kind(mounts, "wall")])
    assert len(walls) == 4 and (walls[:, 0] < 30).all()
    np.testing.assert_allclose(walls[:, 2], 4.0 - defaults.WALL_ROOF_MARGIN)
    roofs = np.array([m.position for m in by_kind(mounts, "roof")])
    assert sorted(roofs[:, 2]) == pytest.approx([2.5 + defaults.ROOF_MOUNT_OFFSET, 4.0 + defaults.ROOF_MOUNT_OFFSET])


def test_kinds_choose_what_is_proposed(box_site):
    assert {m.kind for m in auto_mounts(box_site, kinds=("roof",))} == {"roof"}
    with pytest.raises(ValueError, match="unknown mount kinds"):
        auto_mounts(box_site, kinds=("tree",))


def test_the_cap_thins_every_kind_together(box_site, monkeypatch):
    everything = auto_mounts(box_site)
    monkeypatch.setattr(defaults, "PLAN_MAX_AUTO_MOUNTS", 5)
    few = auto_mounts(box_site)
    assert len(few) == 5 < len(everything)
    assert_all_pass(few, box_site)
    for kind in {m.kind for m in few}:  # renumbered from 1
        assert [m.name for m in by_kind(few, kind)] == [f"{kind}-{j}" for j in range(1, len(by_kind(few, kind)) + 1)]


def test_scene_init_poles_and_denser_poles(box_site):
    draft = open_ground_mounts(box_site)  # scene init's: one per 900 m2 of the 2,300 m2 of open ground
    assert len(draft) == round(2300 / defaults.POLE_AREA)
    dense = open_ground_mounts(box_site, area=defaults.PLAN_POLE_AREA, limit=100, spacing=8.0)
    assert len(dense) > len(draft)
    xy = np.array([p.position[:2] for p in dense])
    assert np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(len(xy), 1)].min() >= 8.0
    assert all(p.position[2] == defaults.POLE_HEIGHT for p in dense)


# --- auto_mounts on a heightmap ----------------------------------------------------------------------------


def test_on_a_heightmap_brackets_follow_the_ground_and_the_roof(tmp_path):
    site = ramp_site(tmp_path)
    grid = site.grid
    mounts = auto_mounts(site)
    positions = assert_all_pass(mounts, site)
    for m, p in zip(mounts, positions):
        r, c = grid.cell_of(p[None, :2])
        if m.kind == "wall":  # over an open cell: 5 m above its ground (the roof is 8 m up)
            assert not grid.building[r[0], c[0]]
            assert p[2] == pytest.approx(grid.height[r[0], c[0]] + defaults.WALL_MOUNT_HEIGHT, abs=1e-3)
        elif m.kind == "roof":  # over a block cell: 1 m above its roof, 0.2 * column + 8 m
            assert grid.building[r[0], c[0]]
            assert p[2] == pytest.approx(0.2 * c[0] + 8.0 + defaults.ROOF_MOUNT_OFFSET, abs=1e-3)
        else:
            assert p[2] == pytest.approx(0.2 * c[0] + defaults.POLE_HEIGHT, abs=1e-3)


# --- the real mesh ----------------------------------------------------------------------------------------


@pytest.mark.realdata
@pytest.mark.skipif(not ETOILE.is_file(), reason=f"real mesh not found at {ETOILE}")
def test_auto_mounts_on_etoile(tmp_path):
    """Place Charles-de-Gaulle (854 m x 676 m) drafted as `scene init` does, at 2 m: hundreds of each kind, in seconds.

    About 1.5 s in all (the draft, the site, 1 s of auto_mounts): not marked slow.
    """
    from ptz3d.draft import draft_scene

    shutil.copy(ETOILE, tmp_path / "mesh.ply")
    draft = draft_scene(tmp_path / "mesh.ply", tmp_path / "scene.toml")
    lines = [("interval = 2.0" if line.startswith("interval =") else line) for line in draft.text.splitlines()]
    (tmp_path / "scene.toml").write_text("\n".join(lines) + "\n")
    site = Site.from_scene(read_scene(tmp_path / "scene.toml"))
    start = time.perf_counter()
    mounts = auto_mounts(site)
    took = time.perf_counter() - start
    counts = Counter(m.kind for m in mounts)
    assert all(counts[k] >= 100 for k in KINDS), counts
    assert len(mounts) <= defaults.PLAN_MAX_AUTO_MOUNTS
    assert took < 20.0  # about 1 s on one core
    assert_all_pass(mounts, site)
