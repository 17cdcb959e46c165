"""``ptz3d pano render|extract|stitch`` and ``ptz3d views``: outputs, round trips on files, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import run_main, assert_bad_input
from ptz3d.render.panorama import extract_view, pinhole

ASSETS = Path(__file__).resolve().parents[1] / "assets"


def smooth_pano(path: Path, width: int = 256) -> np.ndarray:
    """A smooth, seamless 2:1 test panorama (colour varies with longitude and latitude)."""
    h = width // 2
    lon = (np.arange(width) + 0.5) / width * 2 * np.pi
    lat = (np.arange(h) + 0.5) / h * np.pi
    r = 127 + 100 * np.cos(lon)[None, :] * np.sin(lat)[:, None]
    g = 127 + 100 * np.sin(lon)[None, :] * np.sin(lat)[:, None]
    b = 127 + 100 * np.cos(lat)[:, None] * np.ones(width)[None, :]
    pano = np.dstack([r, g, b]).round().astype(np.uint8)
    Image.fromarray(pano).save(path)
    return pano


def write_poses(path: Path, poses: list[dict]) -> Path:
    path.write_text(json.dumps(poses), encoding="utf-8")
    return path


POSES = [
    {"name": "a", "pan": 0.0, "tilt": 0.0, "zoom": 1.0, "size": [96, 72]},
    {"name": "b", "pan": 90.0, "tilt": 30.0, "zoom": 2.0, "size": [64, 64]},
    {"name": "c", "pan": 200.0, "tilt": -20.0, "hfov": 80.0, "size": [80, 40]},
]


# --------------------------------------------------------------------------
# extract
# --------------------------------------------------------------------------

def test_extract_one_view_matches_the_library(tmp_path, capsys):
    pano = smooth_pano(tmp_path / "pano.png")
    rc, out, err = run_main(capsys, "pano", "extract", tmp_path / "pano.png", "--pan", 30, "--tilt", 10,
                            "--zoom", 1.5, "--hfov", 70, "--size", "120x90", "--yaw-offset", 15, "-o", tmp_path / "v.png")
    assert rc == 0, err
    got = np.asarray(Image.open(tmp_path / "v.png"))
    want = extract_view(pano, pinhole(math.radians(30), math.radians(10), 1.5, math.radians(70), (120, 90)),
                        yaw_offset=math.radians(15))
    assert got.shape == (90, 120, 3) and np.array_equal(got, want)


def test_extract_batch_writes_one_png_per_pose(tmp_path, capsys):
    pano = smooth_pano(tmp_path / "pano.png")
    poses = write_poses(tmp_path / "poses.json", POSES)
    rc, out, err = run_main(capsys, "pano", "extract", tmp_path / "pano.png", "--poses", poses, "-o", tmp_path / "views")
    assert rc == 0, err
    assert sorted(p.name for p in (tmp_path / "views").iterdir() if not p.name.startswith(".ptz3d-set-")) == ["a.png", "b.png", "c.png"]
    c = np.asarray(Image.open(tmp_path / "views" / "c.png"))
    want = extract_view(pano, pinhole(math.radians(200), math.radians(-20), 1.0, math.radians(80), (80, 40)))
    assert np.array_equal(c, want)


def test_stitch_of_extracted_views_reproduces_the_covered_part(tmp_path, capsys):
    pano = smooth_pano(tmp_path / "pano.png", width=512)
    poses = write_poses(tmp_path / "poses.json", POSES)
    run_main(capsys, "pano", "extract", tmp_path / "pano.png", "--poses", poses, "-o", tmp_path / "views")
    rc, out, err = run_main(capsys, "pano", "stitch", *sorted((tmp_path / "views").glob("*.png")), "--poses", poses,
                            "--width", 512, "-o", tmp_path / "stitched.png")
    assert rc == 0, err
    rgba = np.asarray(Image.open(tmp_path / "stitched.png"))
    assert rgba.shape == (256, 512, 4)
    covered = rgba[..., 3] == 255
    assert 0.05 < covered.mean() < 0.5  # three views cover part of the sphere, not all
    assert np.all(rgba[~covered, :3] == 0) and np.all(rgba[~covered, 3] == 0)  # marked, not invented
    err_rgb = rgba[covered, :3].astype(float) - pano[covered].astype(float)
    psnr = 10 * np.log10(255.0 ** 2 / np.mean(err_rgb ** 2))
    assert psnr >= 30.0, psnr
    assert f"{100 * covered.mean():.1f} %" in out


# --------------------------------------------------------------------------
# views: the real-scene workflow (a panorama per camera)
# --------------------------------------------------------------------------

def test_views_cuts_each_camera_view_from_its_panorama(tmp_path, capsys):
    pano = smooth_pano(tmp_path / "c1.png")
    (tmp_path / "scene.toml").write_text(
        'version = 1\n[scene]\nname = "p"\nsize = [20.0, 20.0]\ninterval = 1.0\n'
        '[[cameras]]\nname = "C1"\nposition = [5.0, 5.0, 3.0]\npan = 30.0\ntilt = 10.0\nzoom = 2.0\n'
        'resolution = [64, 48]\npanorama = "c1.png"\npano_yaw_offset = 40.0\n'
        '[[cameras]]\nname = "C2"\nposition = [15.0, 5.0, 3.0]\n', encoding="utf-8")
    rc, out, err = run_main(capsys, "views", tmp_path / "scene.toml", "-o", tmp_path / "views")
    assert rc == 0, err
    assert [p.name for p in (tmp_path / "views").iterdir() if not p.name.startswith(".ptz3d-set-")] == ["C1.png"]
    assert "no panorama for C2" in out
    want = extract_view(pano, pinhole(math.radians(30), math.radians(10), 2.0, math.radians(60), (64, 48)),
                        yaw_offset=math.radians(40))
    assert np.array_equal(np.asarray(Image.open(tmp_path / "views" / "C1.png")), want)


@pytest.mark.slow
def test_pano_render_writes_an_equirectangular_png(tmp_path, capsys):
    rc, out, err = run_main(capsys, "pano", "render", ASSETS / "intersection.toml", "--camera", "C2",
                            "--width", 256, "-o", tmp_path / "pano.png")
    assert rc == 0, err
    im = np.asarray(Image.open(tmp_path / "pano.png"))
    assert im.shape == (128, 256, 3)
    assert "egl" in out or "osmesa" in out


# --------------------------------------------------------------------------
# bad input: one line, exit 2, nothing written
# --------------------------------------------------------------------------

def test_extract_refuses_a_panorama_that_is_not_2_to_1(tmp_path, capsys):
    Image.fromarray(np.zeros((100, 150, 3), np.uint8)).save(tmp_path / "p.png")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "p.png", "--pan", 0, "--tilt", 0, "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, "p.png", "150x100", "twice its height")
    assert not (tmp_path / "v.png").exists()


def test_extract_refuses_an_unreadable_image(tmp_path, capsys):
    (tmp_path / "p.png").write_text("not an image")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "p.png", "--pan", 0, "--tilt", 0, "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, "p.png", "PNG or JPEG")


@pytest.mark.parametrize("flag, value, words", [
    ("--tilt", "95", ("tilt", "[-90, 90]")),
    ("--zoom", "0.5", ("zoom", "below 1")),
    ("--hfov", "190", ("hfov", "(0, 180)")),
    ("--pan", "nan", ("pan", "finite")),
])
def test_extract_refuses_bad_angles(tmp_path, capsys, flag, value, words):
    smooth_pano(tmp_path / "p.png")
    args = {"--pan": "0", "--tilt": "0"} | {flag: value}
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "p.png", *[x for kv in args.items() for x in kv],
                          "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, *words)
    assert not (tmp_path / "v.png").exists()


def test_extract_needs_one_form(tmp_path, capsys):
    smooth_pano(tmp_path / "p.png")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "p.png", "--pan", 0, "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, "--tilt")


@pytest.mark.parametrize("poses, words", [
    ("not json", ("not JSON",)),
    ([], ("non-empty list",)),
    ([{"name": "a", "pan": 0}], ("[0]", "tilt", "missing")),
    ([{"name": "a", "pan": 0, "tilt": 0, "roll": 3}], ("roll", "unknown key")),
    ([{"name": "a", "pan": 0, "tilt": 0}, {"name": "a", "pan": 1, "tilt": 0}], ("[1]", "name")),
    ([{"name": "a", "pan": 0, "tilt": 0, "size": [10]}], ("size", "[width, height]")),
    ([{"name": "a", "pan": "east", "tilt": 0}], ("pan", "finite")),
    ([{"name": "a", "pan": 0, "tilt": 0, "size": None}], ("size", "[width, height]")),            # found by tools/fuzz.py
    ([{"name": "a", "pan": 0, "tilt": 0, "\x0c\x1b[2J": 1}], ("\\x0c\\x1b[2J", "unknown key")),     # a form feed, a terminal escape
])
def test_extract_refuses_bad_poses_files(tmp_path, capsys, poses, words):
    smooth_pano(tmp_path / "p.png")
    path = tmp_path / "poses.json"
    path.write_text(poses if isinstance(poses, str) else json.dumps(poses), encoding="utf-8")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "p.png", "--poses", path, "-o", tmp_path / "views")
    assert_bad_input(rc, err, "poses.json", *words)
    assert err.rstrip("\n").isprintable()          # one line in any terminal: no control character of the file's
    assert not (tmp_path / "views").exists()


def test_stitch_refuses_an_image_without_a_pose(tmp_path, capsys):
    Image.fromarray(np.zeros((72, 96, 3), np.uint8)).save(tmp_path / "z.png")
    poses = write_poses(tmp_path / "poses.json", POSES)
    rc, _, err = run_main(capsys, "pano", "stitch", tmp_path / "z.png", "--poses", poses, "-o", tmp_path / "s.png")
    assert_bad_input(rc, err, "'z'", "z.png")
    assert not (tmp_path / "s.png").exists()


def test_stitch_refuses_an_image_of_the_wrong_size(tmp_path, capsys):
    Image.fromarray(np.zeros((50, 50, 3), np.uint8)).save(tmp_path / "a.png")
    poses = write_poses(tmp_path / "poses.json", POSES)
    rc, _, err = run_main(capsys, "pano", "stitch", tmp_path / "a.png", "--poses", poses, "-o", tmp_path / "s.png")
    assert_bad_input(rc, err, "a.png", "50x50", "[96, 72]")


def test_stitch_refuses_an_odd_width(tmp_path, capsys):
    Image.fromarray(np.zeros((72, 96, 3), np.uint8)).save(tmp_path / "a.png")
    poses = write_poses(tmp_path / "poses.json", POSES)
    rc, _, err = run_main(capsys, "pano", "stitch", tmp_path / "a.png", "--poses", poses, "--width", 301, "-o", tmp_path / "s.png")
    assert_bad_input(rc, err, "--width", "even")


def test_views_refuses_a_scene_without_panoramas(tmp_path, capsys):
    rc, _, err = run_main(capsys, "views", ASSETS / "sample_plaza.toml", "-o", tmp_path / "views")
    assert_bad_input(rc, err, "sample_plaza.toml", "panorama")
    assert not (tmp_path / "views").exists()


def test_views_refuses_a_missing_panorama_file(tmp_path, capsys):
    (tmp_path / "scene.toml").write_text(
        'version = 1\n[scene]\nname = "p"\nsize = [20.0, 20.0]\ninterval = 1.0\n'
        '[[cameras]]\nname = "C1"\nposition = [5.0, 5.0, 3.0]\npanorama = "gone.jpg"\n', encoding="utf-8")
    rc, _, err = run_main(capsys, "views", tmp_path / "scene.toml", "-o", tmp_path / "views")
    assert_bad_input(rc, err, "gone.jpg")


def test_pano_render_refuses_an_unknown_camera(tmp_path, capsys):
    rc, _, err = run_main(capsys, "pano", "render", ASSETS / "intersection.toml", "--camera", "C9", "-o", tmp_path / "p.png")
    assert_bad_input(rc, err, "--camera", "C9", "C1")
