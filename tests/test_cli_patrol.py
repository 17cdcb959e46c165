"""``ptz3d patrol`` as a user runs it: tours.json's fields, and one line for each bad input."""

from __future__ import annotations

import json

import pytest

from conftest import PATROL_YARD, assert_bad_input, run_main

SCENE = PATROL_YARD + "{extra}\n"


def write(tmp_path, extra: str = ""):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE.format(extra=extra))
    return path


def test_patrol_writes_tours_json(tmp_path, capsys):
    path = write(tmp_path)
    rc, out, err = run_main(capsys, "patrol", path, "--cycle", "30", "--max-stops", "4", "-o", tmp_path / "out")
    assert rc == 0, err
    doc = json.loads((tmp_path / "out" / "tours.json").read_text())
    assert doc["cycle_s"] == 30.0
    assert [c["name"] for c in doc["cameras"]] == ["C1", "C2"]
    for cam in doc["cameras"]:
        assert 1 <= len(cam["stops"]) <= 4
        length = sum(s["dwell_s"] + s["move_s"] for s in cam["stops"])
        assert length == pytest.approx(30.0)                  # every tour takes the cycle
        assert all(s["dwell_s"] >= 2.0 - 1e-9 for s in cam["stops"])
        assert all(0.0 <= s["pan"] < 360.0 and 0.0 <= s["tilt"] <= 90.0 for s in cam["stops"])
    (req,) = doc["requirements"]
    assert set(req) == {"name", "time_share", "seen_per_cycle", "gap_s"}
    assert req["seen_per_cycle"] >= doc["static"]["requirements"][0]["seen_per_cycle"]
    assert set(req["gap_s"]) == {"median", "p95", "max"}
    assert "time-averaged requirement score" in out


def test_a_cycle_shorter_than_the_slowest_shortest_move_is_one_line(tmp_path, capsys):
    path = write(tmp_path).read_text().replace('name = "C2"', 'name = "C2"\npan_speed = 2.0')
    (tmp_path / "slow.toml").write_text(path)
    rc, out, err = run_main(capsys, "patrol", tmp_path / "slow.toml", "--cycle", "5", "-o", tmp_path / "out")
    assert_bad_input(rc, err, "--cycle 5", "C2: 7.50 s")
    assert not (tmp_path / "out").exists()


def test_a_dwell_above_the_cycle_is_one_line(tmp_path, capsys):
    path = write(tmp_path)
    rc, out, err = run_main(capsys, "patrol", path, "--cycle", "30", "--min-dwell", "31", "-o", tmp_path / "out")
    assert_bad_input(rc, err, "--min-dwell 31", "outside [0, the cycle 30 s]")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["0", "-2", "nan", "inf"])
def test_a_speed_that_is_not_positive_and_finite_is_one_line(tmp_path, capsys, value):
    path = write(tmp_path, extra="")
    text = path.read_text().replace('name = "C1"', f'name = "C1"\ntilt_speed = {value}')
    path.write_text(text)
    rc, out, err = run_main(capsys, "patrol", path, "--cycle", "30", "-o", tmp_path / "out")
    assert rc == 2 and "cameras[0].tilt_speed" in err
    assert not (tmp_path / "out").exists()


def test_simulate_prints_every_method_on_the_same_targets(tmp_path, capsys):
    path = write(tmp_path)
    rc, out, err = run_main(capsys, "patrol", path, "--simulate", "--targets", "6", "--steps", "40", "--seed", "2", "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert set(doc["methods"]) == {"patrol", "hill-climb", "s-alul-5", "s-alul-10", "s-alul-15"}
    for m in doc["methods"].values():
        assert set(m) == {"acquire", "tracked", "coverage"}
        assert 0.0 <= m["coverage"] <= 1.0


def test_patrol_without_a_cycle_is_one_line(tmp_path, capsys):
    rc, out, err = run_main(capsys, "patrol", write(tmp_path), "-o", tmp_path / "out")
    assert_bad_input(rc, err, "--cycle")
