"""The ``ptz3d`` command line, in-process through ``main(argv)`` and once as the console script."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import run_main
from ptz3d.cli import main
from ptz3d.experiments.protocol import KINDS
from ptz3d.grid import make_grid
from ptz3d.files.scene_file import read_scene

ASSET = Path(__file__).resolve().parents[1] / "assets" / "sample_plaza.toml"
SCRIPT = Path(sys.executable).parent / "ptz3d"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

EVALUATE_KEYS = {"coverage", "overlap", "target_coverage", "target_successes", "targets",
                 "pedestrian_coverage", "rho", "samples", "cameras"}
CAMERA_KEYS = {"name", "pan", "tilt", "zoom", "covered"}
FRACTIONS = ("coverage", "overlap", "target_coverage", "pedestrian_coverage")


def assert_one_error_line(err: str) -> None:
    assert err.startswith("ptz3d: error:"), err
    assert err.count("\n") == 1 and err.endswith("\n"), f"stderr is not exactly one line: {err!r}"


# --------------------------------------------------------------------------
# scene generate / check
# --------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_generate_then_check(tmp_path, capsys, kind):
    path = tmp_path / "scene.toml"
    rc, out, err = run_main(capsys, "scene", "generate", "--kind", kind, "--seed", "3", "-o", path)
    assert rc == 0, err
    assert path.is_file() and err == ""
    rc, out, err = run_main(capsys, "scene", "check", path)
    assert rc == 0, err
    assert "valid scene" in out
    rc, out, err = run_main(capsys, "scene", "check", path, "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["valid"] is True
    assert summary["cameras"] == 20
    assert summary["buildings"] == (3 if kind == "buildings" else 0)
    assert summary["targets"] == (1 if kind == "targets" else 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


@pytest.mark.parametrize("kind", KINDS)
def test_generate_is_deterministic_per_seed(tmp_path, capsys, kind):
    paths = {name: tmp_path / f"{name}.toml" for name in ("a", "b", "c")}
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        rc, _, err = run_main(capsys, "scene", "generate", "--kind", kind, "--seed", seed, "-o", paths[name])
        assert rc == 0, err
    assert paths["a"].read_bytes() == paths["b"].read_bytes()
    assert paths["a"].read_bytes() != paths["c"].read_bytes()


def test_generate_json_output(tmp_path, capsys):
    path = tmp_path / "scene.json"
    rc, _, err = run_main(capsys, "scene", "generate", "--kind", "targets", "--seed", "5", "--cameras", "4", "-o", path)
    assert rc == 0, err
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert doc["version"] == 1 and len(doc["cameras"]) == 4 and len(doc["targets"]) == 1
    rc, _, err = run_main(capsys, "scene", "check", path)
    assert rc == 0, err


# --------------------------------------------------------------------------
# evaluate
# --------------------------------------------------------------------------

def check_evaluation(ev: dict, scene_path: Path) -> None:
    assert EVALUATE_KEYS <= set(ev), EVALUATE_KEYS - set(ev)
    for key in FRACTIONS:
        assert 0.0 <= ev[key] <= 1.0, (key, ev[key])
    scene = read_scene(scene_path)
    assert ev["samples"] == make_grid(scene).n_samples
    assert ev["targets"] == len(scene.targets)
    assert 0 <= ev["target_successes"] <= ev["targets"]
    assert [c["name"] for c in ev["cameras"]] == [c.name for c in scene.cameras]
    for cam in ev["cameras"]:
        assert CAMERA_KEYS <= set(cam), CAMERA_KEYS - set(cam)
        assert isinstance(cam["covered"], int) and 0 <= cam["covered"] <= ev["samples"]
    # a sample covered by k cameras counts k times in the per-camera sums
    assert sum(c["covered"] for c in ev["cameras"]) >= ev["coverage"] * ev["samples"] - 1e-6


def test_evaluate_sample_plaza_json(capsys):
    rc, out, err = run_main(capsys, "evaluate", ASSET, "--json")
    assert rc == 0, err
    ev = json.loads(out)  # the whole of stdout is one JSON object
    assert isinstance(ev, dict)
    check_evaluation(ev, ASSET)
    assert ev["samples"] == make_grid(read_scene(ASSET)).n_samples
    assert len(ev["cameras"]) == 6
    c6 = ev["cameras"][5]
    assert (c6["name"], c6["pan"], c6["tilt"], c6["zoom"]) == ("C6", 270.0, 45.0, 1.5)  # degrees out
    assert ev["coverage"] > 0


def test_evaluate_generated_scene_json(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    assert run_main(capsys, "scene", "generate", "--kind", "buildings", "--seed", "2", "--cameras", "5", "-o", path)[0] == 0
    rc, out, err = run_main(capsys, "evaluate", path, "--json")
    assert rc == 0, err
    check_evaluation(json.loads(out), path)


def test_evaluate_text_output(capsys):
    rc, out, err = run_main(capsys, "evaluate", ASSET)
    assert rc == 0, err
    assert "sample-plaza" in out and "C6" in out


# --------------------------------------------------------------------------
# plot
# --------------------------------------------------------------------------

@pytest.mark.parametrize("layer", ["coverage", "quality", "potential", "overview"])
def test_plot_writes_png(tmp_path, capsys, layer):
    out_png = tmp_path / "map.png"
    rc, out, err = run_main(capsys, "plot", ASSET, "--layer", layer, "-o", out_png)
    assert rc == 0, err
    assert out_png.read_bytes()[:8] == PNG_MAGIC
    assert [p.name for p in tmp_path.iterdir()] == ["map.png"]  # no temp files left


def test_plot_potential_named_camera(tmp_path, capsys):
    out_png = tmp_path / "map.png"
    rc, _, err = run_main(capsys, "plot", ASSET, "--layer", "potential", "--camera", "C6", "-o", out_png)
    assert rc == 0, err
    assert out_png.read_bytes()[:8] == PNG_MAGIC


def test_plot_potential_unknown_camera(tmp_path, capsys):
    out_png = tmp_path / "out.png"
    rc, out, err = run_main(capsys, "plot", ASSET, "--layer", "potential", "--camera", "NOPE", "-o", out_png)
    assert rc == 2
    assert out == ""
    assert_one_error_line(err)
    assert "NOPE" in err
    assert not out_png.exists()
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------
# bad input through the CLI
# --------------------------------------------------------------------------

VALID = (
    "version = 1\n[scene]\nsize = [20.0, 10.0]\ninterval = 1.0\n"
    "[[buildings]]\ncorner = [10.0, 2.0]\nsize = [4.0, 4.0, 5.0]\n"
)
BAD_SCENES = {
    "unknown-key": VALID.replace("interval = 1.0\n", "interval = 1.0\ncolour = \"red\"\n"),
    "nan": VALID.replace("interval = 1.0", "interval = nan"),
    "camera-inside-building": VALID + '[[cameras]]\nname = "C1"\nposition = [12.0, 4.0, 3.0]\n',
    "empty-file": "",
}
COMMANDS = {
    "check": lambda f, o: ["scene", "check", f],
    "check-json": lambda f, o: ["scene", "check", f, "--json"],
    "evaluate-json": lambda f, o: ["evaluate", f, "--json"],
    "plot": lambda f, o: ["plot", f, "-o", o],
}


def test_valid_base_is_valid(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(VALID + '[[cameras]]\nname = "C1"\nposition = [12.0, 4.0, 6.0]\n', encoding="utf-8")
    rc, _, err = run_main(capsys, "scene", "check", path)
    assert rc == 0, err


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("bad", BAD_SCENES)
def test_bad_scene_file(tmp_path, capsys, bad, command):
    src = tmp_path / "in" / "scene.toml"
    src.parent.mkdir()
    src.write_text(BAD_SCENES[bad], encoding="utf-8")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out_png = out_dir / "out.png"
    rc, out, err = run_main(capsys, *COMMANDS[command](src, out_png))
    assert rc == 2
    assert out == ""
    assert_one_error_line(err)
    assert "scene.toml" in err
    assert not out_png.exists()
    assert list(out_dir.iterdir()) == []


def test_missing_file(tmp_path, capsys):
    rc, out, err = run_main(capsys, "evaluate", tmp_path / "nope.toml", "--json")
    assert rc == 2 and out == ""
    assert_one_error_line(err)
    assert "nope.toml" in err


# --------------------------------------------------------------------------
# the installed console script
# --------------------------------------------------------------------------

def test_console_script_evaluate_json():
    assert SCRIPT.is_file(), SCRIPT
    proc = subprocess.run([str(SCRIPT), "evaluate", str(ASSET), "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    ev = json.loads(proc.stdout)
    check_evaluation(ev, ASSET)


def test_console_script_bad_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_SCENES["camera-inside-building"], encoding="utf-8")
    proc = subprocess.run([str(SCRIPT), "evaluate", str(path), "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    assert_one_error_line(proc.stderr)
    assert "cameras[0].position" in proc.stderr


@pytest.mark.parametrize("content", ["ply\nformat ascii 1.0\ngarbage\n", ""])
def test_unreadable_mesh_is_one_line_exit_2(tmp_path, capsys, content):
    (tmp_path / "m.ply").write_text(content)
    scene = tmp_path / "s.toml"
    scene.write_text('version = 1\n[scene]\nsize = [20.0, 10.0]\ninterval = 1.0\nmesh = "m.ply"\n')
    out = tmp_path / "map.png"
    assert main(["plot", str(scene), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ptz3d: error:") and "scene.mesh" in err[0]
    assert not out.exists()


def test_solve_writes_result_scene_and_map(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    assert main(["scene", "generate", "--kind", "targets", "--seed", "2", "--cameras", "6", "-o", str(scene)]) == 0
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["solve", str(scene), "--method", "pq-vpf", "--iterations", "5", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("coverage", "overlap", "target_coverage", "target_successes", "targets", "rho", "samples", "cameras",
                "method", "iterations", "time_s", "history"):
        assert key in doc
    assert doc["method"] == "pq-vpf" and len(doc["history"]) >= 5
    assert json.loads((out / "result.json").read_text())["coverage"] == doc["coverage"]
    assert (out / "map.png").read_bytes()[:4] == b"\x89PNG"
    # The written scene carries the solved PTZ values and evaluates to the same metrics.
    solved = read_scene(out / "scene.toml")
    assert [round(c["pan"], 6) for c in doc["cameras"]] == [round(float(np.degrees(c.pan)), 6) for c in solved.cameras]
    assert main(["evaluate", str(out / "scene.toml"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["coverage"] == pytest.approx(doc["coverage"], abs=1e-9)


def test_solve_options_and_bad_values(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    main(["scene", "generate", "--kind", "empty", "--seed", "1", "--cameras", "4", "-o", str(scene)])
    capsys.readouterr()
    assert main(["solve", str(scene), "--method", "pq-vpf", "--iterations", "3", "--set", "alpha_g=2", "--set", "init=current", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["options"]["alpha_g"] == 2 and doc["options"]["init"] == "current"
    for argv, field in ((["--method", "nope"], "--method"), (["--method", "pq-vpf", "--set", "bogus=1"], "--set"),
                        (["--method", "pq-vpf", "--set", "novalue"], "--set")):
        out = tmp_path / "never"
        assert main(["solve", str(scene), *argv, "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"ptz3d: error: {field}")
        assert not out.exists()


def test_compare_writes_table_and_figure(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    main(["scene", "generate", "--kind", "targets", "--seed", "0", "--cameras", "4", "-o", str(scene)])
    capsys.readouterr()
    out = tmp_path / "cmp"
    assert main(["compare", str(scene), "--methods", "initial,vpf,pq-vpf", "--iterations", "3", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    for m in ("initial", "vpf", "pq-vpf"):
        assert f"| {m} |" in printed
    rows = json.loads((out / "compare.json").read_text())
    assert [r["method"] for r in rows] == ["initial", "vpf", "pq-vpf"]
    assert (out / "compare.png").read_bytes()[:4] == b"\x89PNG"
    assert "| pq-vpf |" in (out / "compare.md").read_text()
