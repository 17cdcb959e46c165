"""Panorama files of every depth read as 8-bit RGB; tiny, missing and unreadable ones are one line."""

from __future__ import annotations

import numpy as np
from PIL import Image

from conftest import run_main, assert_bad_input
from ptz3d.files.images import PANORAMA_MIN, read_panorama, to_rgb8


def test_a_16_bit_png_at_half_scale_gives_128_in_the_cut_view(tmp_path, capsys):
    # 65535 * 0.5 = 32767.5, stored as 32768; / 257 = 127.5: 128 after rounding.
    Image.fromarray(np.full((64, 128), 32768, dtype=np.uint16)).save(tmp_path / "p16.png")
    assert Image.open(tmp_path / "p16.png").mode.startswith("I;16")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "p16.png", "--pan", 0, "--tilt", 0, "--size", "32x24",
                     "-o", tmp_path / "v.png")
    assert rc == 0, err
    view = np.asarray(Image.open(tmp_path / "v.png"))
    assert view.shape == (24, 32, 3) and np.all(np.abs(view.astype(int) - 128) <= 1)


def test_a_float_tiff_in_0_1_is_scaled_not_black(tmp_path):
    Image.fromarray(np.full((64, 128), 0.25, dtype=np.float32)).save(tmp_path / "f.tif")
    assert Image.open(tmp_path / "f.tif").mode == "F"
    pano = read_panorama(tmp_path / "f.tif")
    assert pano.dtype == np.uint8 and np.all(pano == 64)  # 0.25 * 255 = 63.75


def test_to_rgb8_hand_values():
    assert to_rgb8(np.array([[0, 65535]], dtype=np.uint16)).tolist() == [[[0] * 3, [255] * 3]]
    assert to_rgb8(np.array([[0.0, 1.0, 0.5]], dtype=np.float32))[0, :, 0].tolist() == [0, 255, 128]
    # A float range beyond [0, 1] is stretched from its minimum to its maximum: 10..20 -> 0..255.
    assert to_rgb8(np.array([[10.0, 15.0, 20.0]]))[0, :, 0].tolist() == [0, 128, 255]
    rgba = np.zeros((1, 1, 4), np.uint8)
    rgba[..., :3] = (1, 2, 3)
    assert to_rgb8(rgba).tolist() == [[[1, 2, 3]]]  # alpha dropped


def test_a_1x1_panorama_is_refused_naming_the_file(tmp_path, capsys):
    Image.fromarray(np.zeros((1, 2, 3), np.uint8)).save(tmp_path / "tiny.png")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "tiny.png", "--pan", 0, "--tilt", 0, "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, "tiny.png", "too small", f"{PANORAMA_MIN[0]}x{PANORAMA_MIN[1]}")
    assert not (tmp_path / "v.png").exists()


def test_a_panorama_just_at_the_minimum_is_read(tmp_path):
    Image.fromarray(np.zeros((PANORAMA_MIN[1], PANORAMA_MIN[0], 3), np.uint8)).save(tmp_path / "min.png")
    assert read_panorama(tmp_path / "min.png").shape == (PANORAMA_MIN[1], PANORAMA_MIN[0], 3)


def test_a_missing_panorama_says_no_such_file(tmp_path, capsys):
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "gone.png", "--pan", 0, "--tilt", 0, "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, "gone.png", "no such file")
    assert "PNG or JPEG" not in err


def test_an_unreadable_panorama_names_the_formats(tmp_path, capsys):
    (tmp_path / "junk.png").write_bytes(b"\x89PNG not really")
    rc, _, err = run_main(capsys, "pano", "extract", tmp_path / "junk.png", "--pan", 0, "--tilt", 0, "-o", tmp_path / "v.png")
    assert_bad_input(rc, err, "junk.png", "PNG or JPEG")
