"""ALUL (pi * Area / Perimeter), Max-ALUL and the unmonitored-time utility, against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptz3d.alul import CONCAVE_CORRECTION, UnmonitoredTime, log2_utility, max_alul, uncovered_regions


def disk(r: float) -> np.ndarray:
    n = int(2 * r + 6)
    c = (n - 1) / 2
    y, x = np.mgrid[:n, :n]
    return (x - c) ** 2 + (y - c) ** 2 <= r * r


@pytest.mark.parametrize("r", [10, 12, 15, 20, 35])
def test_a_disk_of_radius_r_cells_gives_pi_r_over_2(r):
    assert max_alul(disk(r)) == pytest.approx(math.pi * r / 2, rel=0.05)


@pytest.mark.parametrize("a", [3, 10, 25])
def test_a_square_of_side_a_gives_pi_a_over_4(a):
    m = np.zeros((a + 4, a + 4), dtype=bool)
    m[2:2 + a, 2:2 + a] = True
    assert max_alul(m) == pytest.approx(math.pi * a / 4, rel=0.02)


def test_an_l_shape_by_hand():
    # A 20 x 20 square less its 10 x 10 corner: area 300, perimeter 80 along the
    # outline, so ALUL = pi * 300 / 80. The one concave corner costs the estimate
    # CONCAVE_CORRECTION (0.73) of the 80: within 1 %.
    m = np.zeros((24, 24), dtype=bool)
    m[2:22, 2:22] = True
    m[2:12, 12:22] = False
    r = uncovered_regions(m)
    assert r.area.tolist() == [300.0]
    assert r.perimeter[0] == pytest.approx(80.0 - CONCAVE_CORRECTION)
    assert r.alul[0] == pytest.approx(math.pi * 300 / 80, rel=0.01)


def test_cell_size_scales_lengths():
    m = np.zeros((14, 14), dtype=bool)
    m[2:12, 2:12] = True
    r = uncovered_regions(m, cell_size=5.0)
    assert r.area[0] == 100 * 25.0 and r.perimeter[0] == pytest.approx(40 * 5.0)
    assert r.max_alul == pytest.approx(math.pi * 50 / 4)


def test_regions_are_four_connected_and_max_is_the_largest():
    m = np.zeros((20, 20), dtype=bool)
    m[1:4, 1:4] = True      # a 3 x 3 square
    m[4:14, 4:14] = True    # a 10 x 10 square touching it only at a corner
    r = uncovered_regions(m)
    assert sorted(r.area.tolist()) == [9.0, 100.0]
    assert r.max_alul == pytest.approx(math.pi * 10 / 4)


def test_nothing_uncovered_gives_zero():
    r = uncovered_regions(np.zeros((5, 5), dtype=bool))
    assert len(r.alul) == 0 and r.max_alul == 0.0


@pytest.mark.parametrize("bad", [np.zeros(5, dtype=bool), np.zeros((2, 2, 2), dtype=bool)])
def test_refuses_a_raster_that_is_not_2d(bad):
    with pytest.raises(ValueError, match="2-D"):
        uncovered_regions(bad)


def test_refuses_a_non_positive_cell_size():
    with pytest.raises(ValueError, match="cell_size"):
        uncovered_regions(np.ones((3, 3), dtype=bool), cell_size=0.0)


def test_utility_is_the_sum_of_two_to_the_unseen_steps():
    u = np.array([0, 3, 5, 1])
    seen = np.array([True, True, False, True])
    assert 2 ** log2_utility(seen, u) == pytest.approx(1 + 8 + 2)
    assert log2_utility(np.zeros(4, dtype=bool), u) == -math.inf


def test_utility_does_not_overflow_on_long_runs():
    u = np.array([5000, 5000, 3])
    # 2^5000 + 2^5000 = 2^5001: far beyond a float, exact in log2.
    assert log2_utility(np.array([True, True, False]), u) == pytest.approx(5001.0)


def test_unmonitored_time_counts_steps_since_last_seen():
    t = UnmonitoredTime(3)
    t.step(np.array([True, False, False]))
    t.step(np.array([False, False, True]))
    t.step(np.array([False, False, False]))
    assert t.u.tolist() == [2, 3, 1]
    assert 2 ** t.log2_utility(np.array([True, True, False])) == pytest.approx(4 + 8)


# --------------------------------------------------------------------------
# the commands
# --------------------------------------------------------------------------

CAMPUS = __import__("pathlib").Path(__file__).resolve().parents[1] / "assets" / "campus" / "campus.toml"


def test_alul_cli_json_on_the_campus(capsys):
    import json

    from ptz3d.cli import main

    assert main(["alul", str(CAMPUS), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"max_alul", "regions", "visible_fraction", "occluded_fraction"} <= set(doc)
    assert doc["roi_cells"] == 1708 and doc["cell_size"] == 5.0
    assert doc["visible_fraction"] + doc["occluded_fraction"] == pytest.approx(1.0)
    assert 0 < doc["occluded_fraction"] < 0.1  # a few cells no camera can ever see
    assert doc["max_alul"] == pytest.approx(max(r["alul"] for r in doc["regions"]))
    assert doc["max_alul_cells"] == pytest.approx(doc["max_alul"] / 5.0)
    # Regions are sorted, largest ALUL first, and their areas add up to the uncovered ROI.
    assert [r["alul"] for r in doc["regions"]] == sorted((r["alul"] for r in doc["regions"]), reverse=True)
    uncovered = sum(r["area"] for r in doc["regions"]) / 25.0
    assert uncovered == pytest.approx(round(doc["roi_cells"] * (1 - doc["covered_fraction"])))


def test_alul_cli_refuses_a_pan_step_that_does_not_divide_360(capsys):
    from ptz3d.cli import main

    assert main(["alul", str(CAMPUS), "--pan-step", "7"]) == 2
    err = capsys.readouterr().err
    assert "--pan-step" in err and err.count("\n") == 1


@pytest.mark.slow
def test_acquisition_experiment_reduced_writes_its_tables(tmp_path, capsys):
    from ptz3d.cli import main

    rc = main(["experiment", "acquisition", "--steps", "30", "--targets", "8", "--sets", "D,AD", "-o", str(tmp_path)])
    assert rc == 0
    text = (tmp_path / "tables.md").read_text()
    for title in ("Table I", "Table II", "Table III", "Table IV", "Correlation"):
        assert title in text
    rows = (tmp_path / "runs.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2 + 5  # header, two static runs per set, four panning runs and the patrol for A,D
    assert any(",patrol," in r for r in rows)
    assert (tmp_path / "alul_per_step.png").read_bytes()[:4] == b"\x89PNG"


def test_acquisition_experiment_refuses_unknown_cameras(tmp_path, capsys):
    from ptz3d.cli import main

    assert main(["experiment", "acquisition", "--sets", "AX", "-o", str(tmp_path / "x")]) == 2
    assert "--sets" in capsys.readouterr().err


def test_evaluate_reports_the_region_of_interest_as_alul_sees_it(capsys):
    import json

    from ptz3d.cli import main

    assert main(["evaluate", str(CAMPUS), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert main(["alul", str(CAMPUS), "--json"]) == 0
    al = json.loads(capsys.readouterr().out)
    assert ev["roi_samples"] == al["roi_cells"] == 1708
    assert ev["roi_coverage"] == pytest.approx(al["covered_fraction"])
    assert ev["roi_coverage"] > ev["coverage"]  # the cameras look at the ROI, not at the whole map
