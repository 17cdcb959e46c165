"""DORI levels (EN 62676-4) against distances and areas derived by hand, and their CLI outputs."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import run_main
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.dori import DORI_LEVELS, DORI_NAMES, detection_site, dori_coverage, dori_distances, dori_levels
from ptz3d.files.scene_file import read_scene
from ptz3d.metrics import coverage_rate
from ptz3d.scene import Scene
from ptz3d.site import Site

ASSETS = Path(__file__).resolve().parents[1] / "assets"
INTERSECTION = ASSETS / "intersection.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_levels_are_en_62676_4():
    assert DORI_LEVELS == {"detect": 25.0, "observe": 62.5, "recognise": 125.0, "identify": 250.0}
    assert DORI_NAMES == ("none", "detect", "observe", "recognise", "identify")


@pytest.mark.parametrize("zoom", [1.0, 4.0])
def test_distances_are_focal_px_over_level(zoom):
    # 1280 px wide, hfov 60 deg at zoom 1: f_px = 640 / tan(30 deg) x zoom = 1108.51 px at zoom 1.
    cam = PTZCamera("c", (0.0, 0.0, 10.0), zoom=zoom, hfov=math.radians(60), resolution=(1280, 960))
    f = 640.0 / math.tan(math.radians(30.0)) * zoom
    d = dori_distances(cam)
    assert list(d) == list(DORI_LEVELS)
    assert d["detect"] == pytest.approx(f / 25.0, rel=1e-12)
    assert d["observe"] == pytest.approx(f / 62.5, rel=1e-12)
    assert d["recognise"] == pytest.approx(f / 125.0, rel=1e-12)
    assert d["identify"] == pytest.approx(f / 250.0, rel=1e-12)
    if zoom == 1.0:
        assert d["detect"] == pytest.approx(44.3405, abs=1e-4)
        assert d["identify"] == pytest.approx(4.43405, abs=1e-5)


def test_coverage_is_non_increasing_by_level():
    rng = np.random.default_rng(5)
    levels = rng.integers(0, 5, 1000).astype(np.int8)
    shares = list(dori_coverage(levels).values())
    assert shares == sorted(shares, reverse=True)
    assert shares[0] == pytest.approx(np.mean(levels > 0))
    assert shares[3] == pytest.approx(np.mean(levels == 4))
    assert dori_coverage(np.zeros(0, dtype=np.int8)) == dict.fromkeys(DORI_LEVELS, 0.0)


@pytest.fixture(scope="module")
def intersection():
    problem = Problem(Site.from_scene(read_scene(INTERSECTION)))
    cams = problem.cameras
    return problem, cams, dori_levels(cams, problem.grid, problem.visibility)


def test_detect_is_the_coverage_of_the_bundled_scene(intersection):
    problem, cams, levels = intersection
    cov = problem.coverage(cams)
    assert levels.dtype == np.int8 and levels.shape == (problem.grid.n_samples,)
    shares = dori_coverage(levels)
    # Exactly the same samples, not only the same share.
    assert np.array_equal(levels > 0, cov.covered)
    assert shares["detect"] == coverage_rate(cov)
    values = list(shares.values())
    assert values == sorted(values, reverse=True)
    assert values[1] > 0  # the cameras observe some ground near their feet


def test_best_level_over_cameras(intersection):
    # Each camera's own levels; the network's is their maximum sample by sample.
    problem, cams, levels = intersection
    each = np.stack([dori_levels([c], problem.grid, problem.visibility) for c in cams])
    assert np.array_equal(each.max(axis=0), levels)
    assert np.array_equal(dori_levels([], problem.grid, problem.visibility), np.zeros_like(levels))


def test_nadir_camera_levels_are_disks_around_its_foot():
    # A wide nadir camera 1 m over flat ground: square image 1800 px, hfov 140 deg, so
    # f_px = 900 / tan(70 deg) = 327.57 px and the image's ground square has half side
    # h tan(70 deg) = 2.747 m. Level k reaches the samples with sqrt(h^2 + r^2) <= f / rho_k:
    # identify (1.310 m) a disk of radius 0.846 m, recognise (2.620 m) one of 2.422 m,
    # both inside the square; observe (5.241 m) and detect cover the whole square.
    h, step = 1.0, 0.02
    cam = PTZCamera("c", (5.0, 5.0, h), hfov=math.radians(140), resolution=(1800, 1800))
    site = Site.from_scene(Scene("nadir", (10.0, 10.0), step, cameras=(cam,)))
    levels = dori_levels([cam], site.grid, site.visibility)
    f = 900.0 / math.tan(math.radians(70.0))
    half = h * math.tan(math.radians(70.0))
    area = {name: np.count_nonzero(levels >= k) * step**2 for k, name in enumerate(DORI_LEVELS, start=1)}
    for name in ("identify", "recognise"):
        r2 = (f / DORI_LEVELS[name]) ** 2 - h**2
        assert math.sqrt(r2) < half
        assert area[name] == pytest.approx(math.pi * r2, rel=0.01)  # a disk of 0.85 m on a 2 cm grid
    assert area["observe"] == pytest.approx((2 * half) ** 2, rel=0.01)
    assert area["detect"] == area["observe"]
    # Sample by sample: the level is the number of limits f / rho_k that the distance stays within.
    p = site.grid.points[levels > 0]
    d = np.linalg.norm(p - cam.center, axis=1)
    expected = (d[:, None] <= f / np.array(list(DORI_LEVELS.values()))[None, :]).sum(axis=1)
    assert np.array_equal(levels[levels > 0], expected)


def test_evaluate_json_has_dori(capsys):
    rc, out, err = run_main(capsys, "evaluate", INTERSECTION, "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert list(doc["dori_coverage"]) == list(DORI_LEVELS)
    assert doc["dori_coverage"]["detect"] == doc["coverage"]
    for c in doc["cameras"]:
        assert list(c["dori"]) == list(DORI_LEVELS)
        assert c["dori"]["detect"] == pytest.approx(2.5 * c["dori"]["observe"])
    rc, out, err = run_main(capsys, "evaluate", INTERSECTION)
    assert rc == 0 and "DORI" in out and "identify" in out


def test_levels_do_not_depend_on_rho_min(capsys):
    # A stricter --rho-min shrinks coverage, not the DORI shares: they are cast out to 25 px/m regardless.
    docs = []
    for rho in ("25", "50"):
        rc, out, err = run_main(capsys, "evaluate", INTERSECTION, "--json", "--rho-min", rho)
        assert rc == 0, err
        docs.append(json.loads(out))
    assert docs[1]["coverage"] < docs[0]["coverage"]
    assert docs[1]["dori_coverage"] == docs[0]["dori_coverage"]


def test_detection_site_shares_the_place(intersection):
    problem = intersection[0]
    site = problem.site
    assert detection_site(site) is site
    strict = Site.from_scene(site.scene, 50.0, mesh=site.mesh)
    wide = detection_site(strict)
    assert wide.rho_min == 25.0 and wide.visibility.rho_min == 25.0
    assert wide.grid is strict.grid and wide.raycaster is strict.raycaster


def test_plot_dori_layer_writes_png(tmp_path, capsys):
    out_png = tmp_path / "x.png"
    rc, out, err = run_main(capsys, "plot", INTERSECTION, "--layer", "dori", "-o", out_png)
    assert rc == 0, err
    assert out_png.read_bytes()[:8] == PNG_MAGIC
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]
