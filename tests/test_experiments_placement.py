"""The placement goals' runners (tools/placement_goals.py) on reduced sizes: the code paths of docs/results/placement."""

from __future__ import annotations

import pytest

from ptz3d.experiments import placement as E
from ptz3d.files.scene_writer import write_scene
from ptz3d.scene import Building, Scene


def test_small_scenes_rows_hold_the_exact_bound():
    rows = E.small_scenes(seeds=[0], scores=(0.6,), mounts=8, size=(30.0, 25.0), time_limit=20.0)
    assert len(rows) == 2                                         # without and with buildings
    for r in rows:
        assert r["samples"] <= 750 and r["mounts"] == 8
        assert r["plan"] <= r["set_cover"]                        # plan starts from the set cover and only improves
        assert r["plan_score"] >= 0.6 - 1e-9
        if r["exact_proven"]:
            # The MILP's fewest is a lower bound for any choice of the same rows.
            assert r["exact"] <= r["plan_at_grid_poses"]


def test_pruning_keeps_fewer_than_the_design():
    rows = E.pruning(kinds=("empty",), seeds=[0], size=40.0, n_cameras=6)
    (r,) = rows
    assert r["score_goal"] == pytest.approx(r["today"] - 0.01)
    assert r["plan"] <= r["cameras"] and r["lowest_g"] <= r["cameras"]
    assert r["plan_score"] >= r["score_goal"] - 1e-9 and r["lowest_g_score"] >= r["score_goal"] - 1e-9


@pytest.mark.slow
def test_real_city_runs_the_command_and_the_random_poles(tmp_path):
    scene = Scene("blocks", (80.0, 60.0), 2.0, buildings=(Building((20.0, 15.0), (15.0, 12.0, 10.0)),
                                                          Building((50.0, 30.0), (12.0, 15.0, 14.0))))
    path = tmp_path / "blocks.toml"
    write_scene(scene, path)
    out = E.real_city(path, cameras=3, seeds=[0])
    assert out["plan"]["cameras"] == 3 and out["plan"]["peak_rss_bytes"] > 0
    assert len(out["random_poles"]) == 1
    assert out["ratio"] == pytest.approx(out["plan"]["score"] / out["random_mean_score"])
