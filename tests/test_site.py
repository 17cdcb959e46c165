"""The Site: built once, shared by every problem, refused up front when it cannot fit."""

import math
from pathlib import Path

import numpy as np
import pytest

from ptz3d import defaults, raycast
from ptz3d.camera import PTZCamera
from ptz3d.cli import main
from ptz3d.control import Problem, solve
from ptz3d.errors import BudgetError, SceneError
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import write_scene
from ptz3d.procedural import box_city
from ptz3d.scene import Building, Pedestrian, Scene
from ptz3d.site import Site, estimate_bytes

ASSETS = Path(__file__).resolve().parents[1] / "assets"


def test_a_mesh_site_builds_one_raycaster_for_the_heightmap_and_the_line_of_sight(monkeypatch):
    built = []
    real = raycast.raycasting_scene

    def counting(mesh):
        built.append(len(mesh.faces))
        return real(mesh)

    monkeypatch.setattr("ptz3d.site.raycasting_scene", counting)
    monkeypatch.setattr("ptz3d.mesh.raycasting_scene", counting)
    site = Site.from_scene(read_scene(ASSETS / "intersection.toml"))
    assert len(built) == 1
    assert site.visibility.raycaster is site.raycaster
    # Problems on the site share it: a solve and an evaluation build nothing more.
    problem = Problem(site)
    result = solve(problem, "pq-vpf", init="current", iterations=3)
    problem.with_cameras(result.cameras).evaluate(result.cameras)
    assert len(built) == 1


def test_problems_share_the_site_and_its_line_of_sight():
    site = Site.from_scene(box_city(120.0, seed=3))
    a = Problem(site)
    a.evaluate(a.cameras)
    cast = site.visibility.rays_cast
    b = a.with_cameras(a.cameras)
    assert b.site is site and b.grid is site.grid
    b.evaluate(b.cameras)
    assert site.visibility.rays_cast == cast  # the same pointing: nothing cast again


def test_other_cameras_are_checked_against_the_site():
    site = Site.from_scene(Scene("s", (40.0, 40.0), 1.0, buildings=(Building((10.0, 10.0), (10.0, 10.0, 8.0)),),
                                 cameras=(PTZCamera("a", (2.0, 2.0, 6.0)),)))
    with pytest.raises(SceneError, match=r"cameras\[0\].position.*inside a building"):
        Problem(site, [PTZCamera("b", (15.0, 15.0, 5.0))])


def test_pedestrians_stand_on_one_ground_rule_for_boxes_and_renders(tmp_path):
    # A heightmap ramp 0.5 m per cell along x with a 6 m block on it: a pedestrian on the
    # block's cell stands on the terrain under it, one off the grid on the nearest edge cell.
    from ptz3d.render.views import pedestrian_ground

    heights = np.tile(0.5 * np.arange(20.0), (20, 1))
    heights[8:12, 8:12] += 6.0
    np.save(tmp_path / "h.npy", heights[::-1])
    peds = (Pedestrian("on", (9.5, 9.5)), Pedestrian("block", (10.5, 10.5)), Pedestrian("off", (-3.0, 5.0)))
    scene = Scene("ramp", (20.0, 20.0), 1.0, heightmap=tmp_path / "h.npy", pedestrians=peds,
                  cameras=(PTZCamera("c", (2.0, 2.0, 20.0)),))
    site = Site.from_scene(scene)
    boxes = Problem(site).pedestrian_ground
    drawn = pedestrian_ground(scene, site.mesh, grid=site.grid)
    np.testing.assert_array_equal(boxes, drawn)
    assert site.grid.building[10, 10]                   # the block is an obstacle cell
    assert boxes[1] == pytest.approx(site.grid.height[10, 10]) and boxes[1] < 6.0
    assert boxes[2] == pytest.approx(site.grid.height[5, 0])


def test_a_site_over_the_budget_is_refused_before_anything_is_built():
    # 10 km x 10 km at 0.1 m is 1e10 cells: the estimate alone refuses it, in no time.
    scene = Scene("huge", (10_000.0, 10_000.0), 0.1)
    assert estimate_bytes(scene) > 1e12
    with pytest.raises(BudgetError, match=r"scene.interval: 0.1 m over 10000 m x 10000 m .* raise interval to at least"):
        Site.from_scene(scene)


def test_the_cli_refuses_an_oversized_scene_in_one_line(tmp_path, capsys):
    path = write_scene(Scene("huge", (10_000.0, 10_000.0), 0.1), tmp_path / "huge.toml")
    assert main(["evaluate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ptz3d: error:") and "raise interval" in err[0]
    assert "Traceback" not in err[0]


def test_the_suggested_interval_fits():
    scene = Scene("big", (3000.0, 3000.0), 0.25)
    with pytest.raises(BudgetError) as info:
        Site.from_scene(scene)
    suggested = float(str(info.value).split("at least ")[1].split(" m")[0])
    fits = Scene("big", (3000.0, 3000.0), suggested * 1.01)
    assert estimate_bytes(fits) <= defaults.MEMORY_BUDGET_BYTES


def test_candidates_over_the_budget_are_refused(monkeypatch):
    site = Site.from_scene(box_city(100.0, seed=1))
    monkeypatch.setattr(defaults, "MEMORY_BUDGET_BYTES", 100_000)
    with pytest.raises(BudgetError, match="candidates:.*fewer cameras"):
        solve(Problem(site), "greedy")


def test_pan_masks_over_the_budget_are_refused(monkeypatch):
    from ptz3d.sim.acquisition import pan_masks

    site = Site.from_scene(box_city(100.0, seed=1))
    monkeypatch.setattr(defaults, "MEMORY_BUDGET_BYTES", 10_000)
    with pytest.raises(BudgetError, match="pan masks:.*larger pan step"):
        pan_masks(Problem(site), site.cameras)


def test_box_city_has_the_densities_it_promises():
    city = box_city(500.0, seed=0)
    assert len(city.cameras) == round(500.0**2 / 1000.0)
    assert len(city.buildings) == round(500.0**2 / 3300.0)
    assert all(c.position[2] == 10.0 for c in city.cameras)
    assert not any(b.contains(c.position) for b in city.buildings for c in city.cameras)
    # Seeded: the same city twice.
    assert box_city(500.0, seed=0) == city
    assert all(math.radians(15.0) <= c.tilt <= math.radians(60.0) for c in city.cameras)
