"""The resource budget (ptz3d.budget): every kind of job over it is refused before work starts, in one line.

Each test builds a hostile file or option in tmp_path and runs the CLI; a
refusal is exit code 2, one stderr line naming the field and the estimate,
and comes well under a second (nothing was built).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from ptz3d import budget, defaults
from ptz3d.cli import main
from ptz3d.errors import BudgetError, UsageError

TINY = """version = 1
[scene]
name = "tiny"
size = [20.0, 20.0]
interval = {interval}
[[cameras]]
name = "C1"
position = [1.0, 1.0, 8.0]
tilt = 45.0
{camera}
{rest}
"""


def scene_file(tmp_path, interval=1.0, camera="", rest="", name="s.toml"):
    path = tmp_path / name
    path.write_text(TINY.format(interval=interval, camera=camera, rest=rest), encoding="utf-8")
    return str(path)


def refused(capsys, argv, *needles):
    """Run the CLI, expect exit 2 within a second and one line holding every needle; return the line."""
    t0 = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("ptz3d: error:"), err
    for needle in needles:
        assert needle in err[0], err[0]
    assert "Traceback" not in err[0]
    assert elapsed < 1.0, f"refused after {elapsed:.2f} s: work started before the check"
    return err[0]


@pytest.fixture(autouse=True)
def default_budget(monkeypatch):
    # The default budget, and no --max-memory left over from another test's main().
    monkeypatch.delenv(budget.ENV_VAR, raising=False)
    monkeypatch.setattr(budget, "_option", None)


# --- the budget and its option ------------------------------------------------

@pytest.mark.parametrize("text, value", [("32G", 32 << 30), ("512M", 512 << 20), ("1.5G", 3 << 29),
                                         ("2gib", 2 << 30), (str(3 << 20), 3 << 20)])
def test_memory_sizes_parse_in_binary_units(text, value):
    assert budget.parse_bytes(text) == value


def test_a_bad_max_memory_is_a_usage_error(tmp_path, capsys):
    path = scene_file(tmp_path)
    refused(capsys, ["--max-memory", "lots", "evaluate", path], "--max-memory: 'lots' is not a memory size")
    with pytest.raises(UsageError, match="below 1M"):
        budget.configure("100")


def test_a_bad_environment_value_is_a_usage_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv(budget.ENV_VAR, "1e3")
    refused(capsys, ["evaluate", scene_file(tmp_path)], "PTZ3D_MAX_MEMORY: '1e3' is not a memory size")


def test_the_option_and_the_environment_set_the_budget(tmp_path, capsys, monkeypatch):
    path = scene_file(tmp_path)
    # 20 m x 20 m at 1 m needs the process (BASE_BYTES) and a few kilobytes more.
    need = budget.site_bytes((20.0, 20.0), 1.0, cameras=1)
    assert defaults.BASE_BYTES < need < defaults.BASE_BYTES + (1 << 20)
    monkeypatch.setenv(budget.ENV_VAR, "64M")
    refused(capsys, ["evaluate", path], "scene.interval", f"needs about {need >> 20} MiB", "over the 64 MiB budget",
            f"raise --max-memory to at least {-(-need // 2**20)}M")
    monkeypatch.setenv(budget.ENV_VAR, "1G")
    assert main(["evaluate", path]) == 0
    monkeypatch.setenv(budget.ENV_VAR, "64M")
    assert main(["--max-memory", "1G", "evaluate", path]) == 0  # the option wins over the environment
    capsys.readouterr()
    budget.configure(None)
    assert budget.memory_budget() == 64 << 20


def test_the_default_budget_leaves_room_on_a_24_gb_machine():
    assert defaults.MEMORY_BUDGET_BYTES <= 24e9 * 0.75


# --- samples -------------------------------------------------------------------

def test_a_fine_interval_is_refused_with_an_interval_that_fits(tmp_path, capsys):
    # 40 m x 30 m at 2 mm: 3e8 cells x BYTES_PER_CELL bytes, far over 16 GiB.
    path = tmp_path / "fine.toml"
    path.write_text('version = 1\n[scene]\nsize = [40.0, 30.0]\ninterval = 0.002\n', encoding="utf-8")
    line = refused(capsys, ["evaluate", str(path)], "scene.interval: 0.002 m over 40 m x 30 m", "300,000,000 cells",
                   "raise interval to at least", "or raise --max-memory")
    suggested = float(line.split("at least ")[1].split(" m")[0])
    assert budget.site_bytes((40.0, 30.0), suggested) <= budget.memory_budget()


@pytest.mark.parametrize("interval, cells", [("1e-300", "about 10^602 cells"), ("1e-320", "about 10^400 cells")])
def test_an_interval_next_to_zero_is_refused_with_an_interval_that_fits(tmp_path, capsys, interval, cells):
    # Found by tools/fuzz.py: 30 m at 1e-300 m is 9e602 cells, past any float (an OverflowError, exit 1);
    # at 1e-320 m (a subnormal) 30 / interval is inf itself. The interval that fits comes from the ROI's area.
    path = tmp_path / "tiny.toml"
    for camera in ("", '[[cameras]]\nname = "C1"\nposition = [1.0, 1.0, 3.0]\n'):   # and its footprint's window
        path.write_text(f'version = 1\n[scene]\nsize = [30.0, 30.0]\ninterval = {interval}\n{camera}', encoding="utf-8")
        line = refused(capsys, ["scene", "check", str(path)], cells, "GiB, over the", "raise interval to at least")
        suggested = float(line.split("at least ")[1].split(" m")[0])
        assert budget.site_bytes((30.0, 30.0), suggested) <= budget.memory_budget()
        assert "shrink the ROI" not in line                # by 1e297 times per side: no use to anyone


def test_an_enormous_roi_is_refused_not_a_traceback(tmp_path, capsys):
    path = tmp_path / "huge.toml"
    path.write_text('version = 1\n[scene]\nsize = [1e9, 1e9]\ninterval = 1.0\n', encoding="utf-8")
    refused(capsys, ["scene", "check", str(path)], "scene.interval", "needs about")


def test_scene_generate_refuses_a_fine_interval_before_generating(tmp_path, capsys):
    out = tmp_path / "g.toml"
    refused(capsys, ["scene", "generate", "--kind", "buildings", "--seed", "0", "--interval", "0.001", "-o", str(out)],
            "--interval: 0.001 m over 100 m x 100 m", "10,000,000,000 cells")
    assert not out.exists()


def test_bench_and_experiment_refuse_a_fine_interval(tmp_path, capsys):
    refused(capsys, ["bench", "--interval", "0.001"], "--interval: 0.001 m")
    refused(capsys, ["experiment", "scene-coverage", "--interval", "0.001", "--seeds", "1", "-o", str(tmp_path / "x")],
            "--interval: 0.001 m")


# --- cameras and rays ----------------------------------------------------------------

def test_too_many_cameras_are_refused_while_reading(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(defaults, "MAX_CAMERAS", 50)  # the rule, not the 50,000 tables of the real limit
    n = defaults.MAX_CAMERAS + 1
    path = tmp_path / "many.toml"
    path.write_text('version = 1\n[scene]\nsize = [100.0, 100.0]\ninterval = 1.0\n'
                    + '[[cameras]]\nposition = [1.0, 1.0, 10.0]\n' * n, encoding="utf-8")
    line = refused(capsys, ["evaluate", str(path)], f"cameras: {n:,} cameras", "per evaluation",
                   f"at most {defaults.MAX_CAMERAS:,} cameras")
    assert f"{n * defaults.SECONDS_PER_CAMERA:,.0f} s" in line


def test_rays_over_the_limit_are_refused(tmp_path, capsys):
    # 400 cameras zoomed to 20 over a 10 km ROI at 1 m: R(20) = 20 * 640 / tan(30 deg) / 25 = 887 m, so each
    # footprint window holds (2 R + 1)^2 = 3.15e6 cells, 1.26e9 rays in all, over MAX_RAYS = 1e9.
    cams = "".join(f'[[cameras]]\nname = "C{i}"\nposition = [{10 + i * 20}.0, 5000.0, 10.0]\nzoom = 20.0\n'
                   for i in range(400))
    path = tmp_path / "rays.toml"
    path.write_text(f"version = 1\n[scene]\nsize = [10000.0, 10000.0]\ninterval = 1.0\n{cams}", encoding="utf-8")
    r = 20 * 0.5 * 1280 / np.tan(np.radians(30.0)) / defaults.RHO_MIN
    assert 400 * (2 * r + 1) ** 2 > defaults.MAX_RAYS
    refused(capsys, ["--max-memory", "64G", "evaluate", str(path)], "cameras: their footprints hold", "rays",
            "over the limit of 1,000,000,000 rays", "raise scene.interval to at least")


# --- pixels -----------------------------------------------------------------------

def test_a_huge_resolution_is_refused_when_the_scene_is_read(tmp_path, capsys):
    path = scene_file(tmp_path, camera="resolution = [100000, 100000]")
    for argv in (["scene", "check", path], ["solve", path, "--method", "initial"], ["render", path, "-o", str(tmp_path / "out")]):
        refused(capsys, argv, "cameras[0].resolution: [100000, 100000] is larger than 16384 pixels a side",
                "give the camera's image size")
    assert not (tmp_path / "out").exists()


def test_many_large_views_over_the_budget_are_refused(tmp_path, capsys):
    path = scene_file(tmp_path, camera="resolution = [16000, 12000]")
    # One 16000 x 12000 view with depth and labels: 1.92e8 px x (8 + 8 + 8 + 32) bytes = 10 GiB, over 4 GiB.
    refused(capsys, ["--max-memory", "4G", "render", path, "--depth", "--segmentation", "-o", str(tmp_path / "o")],
            "cameras[0].resolution: 1 views of up to 16000 x 12000 pixels", "needs about", "lower the resolution to about",
            "or raise --max-memory")


def test_a_huge_extraction_is_refused_before_decoding(tmp_path, capsys):
    from PIL import Image

    pano = tmp_path / "pano.png"
    Image.fromarray(np.zeros((32, 64, 3), np.uint8)).save(pano)
    # 30000 x 20000 px x EXTRACT_BYTES_PER_PIXEL (20) = 11 GiB: over 4 GiB; 1e10 px: over the default too.
    for size, options in (("30000x20000", ["--max-memory", "4G"]), ("100000x100000", [])):
        refused(capsys, [*options, "pano", "extract", str(pano), "--pan", "0", "--tilt", "0", "--size", size,
                         "-o", str(tmp_path / "v.png")], "--size: 1 view(s) of up to", "give at most about")
    assert not (tmp_path / "v.png").exists()


def test_a_huge_panorama_render_is_refused(tmp_path, capsys):
    path = scene_file(tmp_path)
    refused(capsys, ["pano", "render", path, "--camera", "C1", "--width", "200000", "-o", str(tmp_path / "p.png")],
            "--width: 200000 needs cube faces of", "give at most")
    refused(capsys, ["--max-memory", "1G", "pano", "render", path, "--camera", "C1", "--width", "16384",
                     "-o", str(tmp_path / "p.png")], "--width: a 16384 x 8192 panorama", "give at most")


def test_views_refuse_a_huge_camera_resolution(tmp_path, capsys):
    from PIL import Image

    Image.fromarray(np.zeros((32, 64, 3), np.uint8)).save(tmp_path / "c1.png")
    path = scene_file(tmp_path, camera='resolution = [16000, 12000]\npanorama = "c1.png"')
    # 1.92e8 px x EXTRACT_BYTES_PER_PIXEL (20) = 3.6 GiB, over 2 GiB.
    refused(capsys, ["--max-memory", "2G", "views", path, "-o", str(tmp_path / "v")],
            "cameras[0].resolution: 1 view(s) of up to 16000 x 12000")


# --- time steps ----------------------------------------------------------------------

WALKER = '[[pedestrians]]\nposition = [2.0, 2.0]\npath = [[2.0, 2.0], [18.0, 18.0]]\nloop = true\n'


def test_an_endless_track_is_refused(tmp_path, capsys):
    path = scene_file(tmp_path, rest=WALKER)
    refused(capsys, ["track", path, "--duration", "1e9", "--no-animation", "-o", str(tmp_path / "t")],
            "--duration: 1e+09 s at --dt 1 s is 1,000,000,001 steps", "give --duration at most 999999")
    assert not (tmp_path / "t").exists()


def test_animation_frames_over_the_budget_are_refused(tmp_path, capsys):
    path = scene_file(tmp_path, rest=WALKER)
    # 100,001 steps, a frame each: 1e5 x ANIMATION_FRAME_BYTES (2 MiB) = 195 GiB.
    line = refused(capsys, ["track", path, "--duration", "100000", "-o", str(tmp_path / "t")],
                   "100,001 steps", "100,001 animation frames", "use --every", "or raise --max-memory")
    every = int(line.split("use --every ")[1].split(" ")[0])
    frames = -(-100_001 // every)
    assert budget.track_bytes(100_001, 1, 1, frames) + budget.site_bytes((20.0, 20.0), 1.0, cameras=1) <= budget.memory_budget()


def test_a_bounded_track_fits():
    assert budget.track_steps(10.0, 0.5) == 21
    budget.check_track(10.0, 0.5, cameras=5, pedestrians=3, every=1)  # no error


def test_estimates_are_exact_sums_of_the_documented_costs():
    cells = 80 * 60
    assert budget.site_bytes((80.0, 60.0), 1.0, faces=10, cameras=2, window=100) == (
        defaults.BASE_BYTES + cells * defaults.BYTES_PER_CELL + 2 * 100 * defaults.BYTES_PER_WINDOW_CELL
        + 10 * defaults.BYTES_PER_FACE + 2 * defaults.BYTES_PER_CAMERA + 2 * cells)
    assert budget.view_bytes([(10, 10), (20, 10)], depth=True) == (
        300 * (defaults.COLOR_BYTES_PER_PIXEL + defaults.DEPTH_BYTES_PER_PIXEL) + 200 * defaults.FRAMEBUFFER_BYTES_PER_PIXEL)
    with pytest.raises(BudgetError):
        budget.check_extract([(1000, 1000)], "--size", budget=defaults.BASE_BYTES)


def test_a_scene_file_over_the_size_limit_is_refused_before_it_is_parsed(tmp_path, capsys):
    from ptz3d import defaults

    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:  # sparse: no 16 MiB written, and not even TOML (the size is checked first)
        fh.truncate(defaults.MAX_SCENE_FILE_BYTES + 1)
    assert main(["evaluate", str(big)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{big}: the file is 16.0 MiB, over the 16 MiB" in err[0]
