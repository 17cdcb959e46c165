"""``ptz3d plot --layer requirements``: each zone's samples drawn met or unmet as the model says, checked by hand."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import run_main
from ptz3d import viz
from ptz3d.defaults import MAX_NAMED_ZONES
from ptz3d.control import Problem
from ptz3d.files.scene_file import read_scene
from ptz3d.scene import Requirement

ASSETS = Path(__file__).resolve().parents[1] / "assets"
REQUIREMENTS = ASSETS / "intersection_requirements.toml"
INTERSECTION = ASSETS / "intersection.toml"

# One nadir camera 10 m over a flat 20 m x 20 m ROI (1 m cells), default lens: hfov 60 deg,
# 1280 x 960, so f_px = 640 / tan(30 deg) = 1108.5 px. Pan 0 puts the image's top toward +x:
# the footprint is x in 10 -/+ 10 * 480 / f_px = [5.67, 14.33], y in 10 -/+ 10 tan(30 deg) = [4.23, 15.77].
# Every sample is at least 10 m from the camera, within f_px / 62.5 = 17.7 m (observe) and never
# within f_px / 125 = 8.87 m (recognise).
NADIR = """version = 1
[scene]
name = "nadir"
size = [20.0, 20.0]
interval = 1.0
[[cameras]]
name = "C1"
position = [10.0, 10.0, 10.0]
tilt = 90.0
[[requirements]]
name = "under"
level = "observe"
polygon = [[8.0, 8.0], [12.0, 8.0], [12.0, 12.0], [8.0, 12.0]]
[[requirements]]
name = "edge"
level = "detect"
polygon = [[8.0, 13.0], [12.0, 13.0], [12.0, 19.0], [8.0, 19.0]]
[[requirements]]
name = "close"
level = "recognise"
polygon = [[7.0, 7.0], [13.0, 7.0], [13.0, 13.0], [7.0, 13.0]]
"""


def figure_of(problem: Problem):
    """The requirements figure of a problem's own cameras, and what it was drawn from."""
    cams = problem.cameras
    report = problem.requirement_score(cams)
    met = problem.requirement_met(cams)
    fig = viz.requirements_figure(problem.scene, problem.grid, report, problem.requirements.samples, met)
    return fig, report, met


def drawn_cells(fig, name: str, grid) -> tuple[np.ndarray, np.ndarray]:
    """(N,) bool per sample of requirement ``name``'s image: in its area (tinted), and tinted green (met)."""
    images = [im for im in fig.axes[0].get_images() if im.get_gid() == f"requirement:{name}"]
    assert len(images) == 1, name
    rgba = np.asarray(images[0].get_array())[grid.ground]           # (N, 4), sample order
    return rgba[:, 3] > 0, (rgba[:, 3] > 0) & (rgba[:, 1] > rgba[:, 0])


def test_the_map_draws_what_requirement_met_says_on_the_intersection():
    problem = Problem.from_scene(read_scene(REQUIREMENTS))
    fig, report, met = figure_of(problem)
    grid, reqs = problem.grid, problem.requirements
    assert reqs.n == 5 and not reqs.implicit
    for r, req in enumerate(reqs.requirements):
        if req.pedestrians:
            continue
        area, green = drawn_cells(fig, req.name, grid)
        expected_area = np.zeros(grid.n_samples, dtype=bool)
        expected_area[reqs.samples[r]] = True
        expected_met = np.zeros(grid.n_samples, dtype=bool)
        expected_met[reqs.samples[r][met[r]]] = True
        np.testing.assert_array_equal(area, expected_area, err_msg=req.name)
        np.testing.assert_array_equal(green, expected_met, err_msg=req.name)
        # The share the legend quotes is the share of the samples drawn green.
        assert green.sum() / area.sum() == pytest.approx(report.shares[r], abs=1e-12)
    # The pedestrian requirement: each pedestrian marked met or not as the model says (P4 only, here).
    (r,) = reqs.pedestrian_rows
    lines = {ln.get_gid(): np.column_stack(ln.get_data()) for ln in fig.axes[0].get_lines() if ln.get_gid()}
    feet = np.array([p.position for p in problem.pedestrians])
    np.testing.assert_array_equal(lines["pedestrians-met:pedestrians"], feet[met[r]])
    np.testing.assert_array_equal(lines["pedestrians-unmet:pedestrians"], feet[~met[r]])
    assert [p.name for p, ok in zip(problem.pedestrians, met[r]) if ok] == ["P4"]
    # The legend lists every requirement with its level, density, share and min share.
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "crossing ✗  recognise 125 px/m, weight 2\nshare 76.5 % of 400 samples (min 90 %)" in texts
    assert "pedestrians ✗  recognise 125 px/m, weight 1\nshare 25.0 % of 4 pedestrians (min 75 %)" in texts


def test_a_nadir_camera_meets_the_samples_its_footprint_and_range_allow(tmp_path):
    path = tmp_path / "nadir.toml"
    path.write_text(NADIR, encoding="utf-8")
    problem = Problem.from_scene(read_scene(path))
    fig, report, _ = figure_of(problem)
    xy = problem.grid.points[:, :2]
    inside = lambda x0, x1, y0, y1: (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)  # noqa: E731
    # under: the 4 x 4 cells of [8, 12]^2, all in the footprint and within observe range.
    area, green = drawn_cells(fig, "under", problem.grid)
    np.testing.assert_array_equal(area, inside(8, 12, 8, 12))
    np.testing.assert_array_equal(green, inside(8, 12, 8, 12))
    # edge: 4 x 6 cells of [8, 12] x [13, 19]; the footprint ends at y = 15.77, so rows 13.5-15.5 are met.
    area, green = drawn_cells(fig, "edge", problem.grid)
    np.testing.assert_array_equal(area, inside(8, 12, 13, 19))
    np.testing.assert_array_equal(green, inside(8, 12, 13, 15.77))
    assert green.sum() == 12 and area.sum() == 24
    # close: recognise needs 8.87 m, the nearest sample is 10 m away: nothing met.
    area, green = drawn_cells(fig, "close", problem.grid)
    assert area.sum() == 36 and not green.any()
    assert report.shares == (1.0, 0.5, 0.0) and report.met == (True, False, False)
    assert report.score == pytest.approx(0.5)
    # The same cells, straight from the function the figure draws.
    cells = viz.requirement_cells(problem.grid, problem.requirements.samples, problem.requirement_met(problem.cameras))
    assert cells.shape == (3, *problem.grid.shape) and cells.dtype == np.int8
    assert [int((c == 1).sum()) for c in cells] == [16, 12, 0] and [int((c >= 0).sum()) for c in cells] == [16, 24, 36]


def test_without_requirements_the_map_shows_the_implicit_one():
    problem = Problem.from_scene(read_scene(INTERSECTION))
    fig, report, met = figure_of(problem)
    assert report.implicit and [r.name for r in report.requirements] == ["roi"]
    area, green = drawn_cells(fig, "roi", problem.grid)
    assert area.all()  # every ground sample weighs in rho
    np.testing.assert_array_equal(green, problem.coverage(problem.cameras).covered)
    assert "implicit" in fig.axes[0].get_legend().get_title().get_text()


@pytest.mark.parametrize("scene_file", [REQUIREMENTS, INTERSECTION])
def test_plot_requirements_writes_a_png(tmp_path, capsys, scene_file):
    out_png = tmp_path / "req.png"
    rc, out, err = run_main(capsys, "plot", scene_file, "--layer", "requirements", "-o", out_png)
    assert rc == 0, err
    assert "requirements layer" in out
    with Image.open(out_png) as im:
        assert im.format == "PNG" and im.width > 800 and im.height > 600
        pixels = np.asarray(im.convert("RGB"))
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # a drawn map, not a blank page


def test_past_max_zones_apart_one_image_draws_every_zone(tmp_path):
    # Under the nadir camera, 16 one-metre observe squares tiling [8, 12]^2 (all within the observe reach,
    # so met) and 16 recognise squares on the same cells (never within recognise reach, so not met):
    # 32 zones, past MAX_NAMED_ZONES. One image holds them; a cell of both is not met, as one zone misses it.
    path = tmp_path / "nadir.toml"
    path.write_text(NADIR.split("[[requirements]]")[0], encoding="utf-8")
    scene = read_scene(path)
    squares = [((8.0 + (k % 4), 8.0 + (k // 4))) for k in range(16)]
    reqs = tuple(Requirement(f"{level}-{k}", px, level=level, polygon=((x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)))
                 for level, px in (("observe", 62.5), ("recognise", 125.0)) for k, (x, y) in enumerate(squares))
    assert len(reqs) > MAX_NAMED_ZONES
    problem = Problem.from_scene(dataclasses.replace(scene, requirements=reqs))
    fig, report, met = figure_of(problem)
    assert sum(report.met) == 16
    images = [im for im in fig.axes[0].get_images() if im.get_gid()]
    assert [im.get_gid() for im in images] == ["requirements"]
    rgba = np.asarray(images[0].get_array())[problem.grid.ground]
    xy = problem.grid.points[:, :2]
    inside = (xy[:, 0] > 8) & (xy[:, 0] < 12) & (xy[:, 1] > 8) & (xy[:, 1] < 12)
    assert (rgba[inside, 3] > 0).all() and (rgba[~inside, 3] == 0).all()
    assert (rgba[inside, 0] > rgba[inside, 1]).all()                  # red: the recognise zone misses every cell
    assert "16 of 32 met" in fig.axes[0].get_legend().get_title().get_text()
