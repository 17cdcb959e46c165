"""The benchmark and the docs figures run end to end (numbers are reported, not asserted)."""

import subprocess
import sys
from pathlib import Path

from ptz3d.bench import aimed_cameras, run_benchmark, run_controller_benchmark
from ptz3d.experiments.protocol import protocol_scene

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_reports_every_number():
    res = run_benchmark(repeat=2, interval=2.0)
    ctl = run_controller_benchmark("pq-vpf", intervals=(4.0,), repeat=1, iterations=3)
    assert ctl[0]["solve_ms"] > 0 and ctl[0]["iterations"] == 3
    assert res["cameras"] == 20 and res["samples"] > 0
    assert res["visibility_ms"] > 0
    for label in ("nadir", "aimed"):
        r = res["configurations"][label]
        assert r["evaluation_ms"] > 0 and r["unculled_ms"] > 0
        assert 0 < r["coverage"] <= 1
    assert res["configurations"]["aimed"]["coverage"] > res["configurations"]["nadir"]["coverage"]


def test_aimed_cameras_are_seeded():
    s = protocol_scene("empty", 0)
    assert aimed_cameras(s, 3) == aimed_cameras(s, 3)
    assert aimed_cameras(s, 3) != aimed_cameras(s, 4)


def test_docs_figures_tool_writes_its_figures(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_docs_figures.py"), "-o", str(tmp_path)], check=True, capture_output=True)
    for name in ("camera_frustum.png", "sample_plaza_coverage.png", "sample_plaza_quality.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
