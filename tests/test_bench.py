"""The benchmark and the docs figures run end to end (numbers are reported, not asserted)."""

import subprocess
import sys
from pathlib import Path

import pytest

from ptz3d.bench.core import aimed_cameras, run_benchmark, run_controller_benchmark
from ptz3d.experiments.protocol import protocol_scene

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_reports_every_number():
    res = run_benchmark(repeat=2, interval=2.0)
    ctl = run_controller_benchmark("pq-vpf", intervals=(4.0,), repeat=1, iterations=3)
    assert ctl[0]["solve_ms"] > 0 and ctl[0]["iterations"] == 3
    assert res["cameras"] == 20 and res["samples"] > 0
    assert res["plain_evaluation_ms"] > 0
    for label in ("nadir", "aimed"):
        r = res["configurations"][label]
        assert r["evaluation_ms"] > 0 and r["unculled_ms"] > 0 and r["cold_evaluation_ms"] > 0
        assert 0 < r["coverage"] <= 1
    assert res["configurations"]["aimed"]["coverage"] > res["configurations"]["nadir"]["coverage"]


def test_aimed_cameras_are_seeded():
    s = protocol_scene("empty", 0)
    assert aimed_cameras(s, 3) == aimed_cameras(s, 3)
    assert aimed_cameras(s, 3) != aimed_cameras(s, 4)


def test_docs_figures_tool_writes_its_figures(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_docs_figures.py"), "-o", str(tmp_path)], check=True, capture_output=True)
    for name in ("camera_frustum.png", "sample_plaza_coverage.png", "sample_plaza_quality.png",
                 "intersection_overview.png", "intersection_panorama.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_render_benchmark_reports_every_number():
    from ptz3d.bench.render import run_render_benchmark

    res = run_render_benchmark(repeat=1, pano_width=256, n_views=2)
    assert res["cameras"] == 4 and res["backend"] in ("egl", "osmesa")
    for key in ("prepare_ms", "prepare_first_ms", "one_view_ms", "all_views_ms", "all_views_first_ms", "pano_render_ms"):
        assert res[key] > 0, key
    ex = res["extraction"]
    assert ex["n_views"] == 2 and ex["ptz3d_one_ms"] > 0 and ex["ptz3d_batch_ms"] > 0
    assert ex["py360convert_one_ms"] > 0 and ex["batch_ratio"] > 0  # py360convert is a test extra


def test_alul_benchmark_agrees_with_its_reference():
    from ptz3d.bench.core import run_alul_benchmark

    res = run_alul_benchmark(repeat=3)
    assert res["regions"] > 10 and res["alul_ms"] > 0 and res["reference_ms"] > 0
    assert res["max_alul"] == res["reference_max_alul"]


def test_acquisition_benchmark_reports_every_number():
    from ptz3d.bench.core import run_acquisition_benchmark

    res = run_acquisition_benchmark(steps=20, reference_steps=2)
    assert res["n_cameras"] == 5 and res["n_roi"] == 1708 and res["steps"] == 20
    assert res["run_ms"] > 0 and res["reference_ms_per_step"] > 0 and res["speedup"] > 0


@pytest.mark.slow
def test_scale_benchmark_runs_each_city_in_its_own_process_and_reports_growth():
    from ptz3d.bench.scale import run_scale_benchmark, scale_table

    res = run_scale_benchmark(sizes=(60.0, 120.0), iterations=2, tiled_sizes=(120.0,))
    small, big = res["cities"]
    assert (small["cameras"], big["cameras"]) == (4, 14)  # one per 1,000 m^2
    assert big["growth"]["samples"] == pytest.approx(big["samples"] / small["samples"])
    assert small["growth"]["evaluate_s"] == 1.0 and big["growth"]["evaluate_s"] > 0
    for city in (small, big):
        assert city["peak_rss_bytes"] > 0 and city["pq_vpf_iterations"] == 2
        assert city["evaluate_rays"] > 0 and city["cache_bytes"] > 0
        assert city["evaluate_ray_ratio"] == pytest.approx(city["evaluate_s"] / city["evaluate_rays_s"])
        assert city["nadir"]["rays"] > 0 and city["evaluate_warm_s"] > 0
        commands = city["commands"]
        assert commands["ratio"] == pytest.approx(commands["local_search"]["wall_s"] / commands["pq_vpf"]["wall_s"])
        assert 0 < commands["local_search"]["coverage"] <= 1 and commands["local_search"]["peak_rss_bytes"] > 0
    tiled = big["commands"]["tiled_2"]
    assert tiled["tiles"]["count"] == 1 and len(tiled["tiles"]["run_s"]) == 2   # 14 cameras: one tile, two rounds
    assert "tiled_1" not in small["commands"]
    table = scale_table(res)
    assert "| 60 m |" in table and "| 120 m |" in table and "pq-vpf, 2 it." in table
    assert "| 120 m | tiled, 2 workers |" in table


@pytest.mark.slow
def test_scale_baseline_times_both_versions_in_one_run():
    # The checkout itself as the baseline: the same code twice, so the ratio is about 1.
    from ptz3d.bench.scale import compare_with_baseline

    res = compare_with_baseline(ROOT, size=80.0, n_cameras=12)
    assert res["ours_s"] > 0 and res["baseline_s"] > 0
    assert 0.3 < res["speedup"] < 3.0


def test_scale_cli_refuses_bad_sizes_and_baselines(tmp_path, capsys):
    from ptz3d.cli import main

    assert main(["bench", "--scale", "--sizes", "250,x"]) == 2
    assert "--sizes" in capsys.readouterr().err
    assert main(["bench", "--scale", "--baseline", str(tmp_path)]) == 2
    assert "--baseline" in capsys.readouterr().err


def test_the_city_on_paper_multiplies_the_measured_tile_runs():
    # 4,000 cameras in 64 tiles here; 100,000 cameras are 1,600 tiles, 400 a colour, in 2 rounds of 4 passes.
    from ptz3d.bench.scale import city_on_paper

    runs = {"run_s": [1.0, 2.0, 3.0], "samples": [10, 20, 30], "cameras": [60, 64, 70], "halo_cameras": [1, 2, 3],
            "sent_bytes": [1000, 1000, 1000], "returned_bytes": [100, 100, 100]}
    tiled = {"tiles": {"count": 64, "worker_peak_rss_bytes": 2**30} | runs}
    res = {"cities": [{"size_m": 2000.0, "cameras": 4000,
                       "commands": {"tiled_1": tiled, "scene_read_bytes": 2**20, "scene_file_bytes": 2**19}}]}
    paper = city_on_paper(res)
    assert paper["tiles"] == 1600 and paper["passes"] == 8 and paper["tile_run_s"] == 2.0
    assert paper["wall_s"] == {"10": 8 * 40 * 2.0, "100": 8 * 4 * 2.0}
    assert paper["worker_bytes"] == 2**30 + 24 * 2**20           # the scene held: 25 MiB instead of 1 MiB
    assert paper["sent_bytes"] == 1000 * 1600 * 2
