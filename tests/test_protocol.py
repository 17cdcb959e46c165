"""The papers' simulation protocol (2026 Table 1)."""

import numpy as np
import pytest

from ptz3d.experiments.protocol import KINDS, protocol_scene
from ptz3d.metrics import evaluate


@pytest.mark.parametrize("kind", KINDS)
def test_protocol_scene_follows_table_1(kind):
    s = protocol_scene(kind, 5)
    assert s.size == (100.0, 100.0) and s.interval == 1.0
    assert len(s.cameras) == 20
    pos = np.array([c.position for c in s.cameras])
    assert np.all(pos[:, 2] == 10.0)
    assert len({tuple(p) for p in pos}) == 20
    np.testing.assert_allclose(pos[:, :2] % 1.0, 0.5)  # on sample points
    for c in s.cameras:
        assert np.degrees(c.hfov) == pytest.approx(60.0) and c.resolution == (1280, 960)
        assert c.pan == 0.0 and np.degrees(c.tilt) == pytest.approx(90.0) and c.zoom == 1.0
        assert not any(b.contains_xy(c.position[0], c.position[1]) for b in s.buildings)
    if kind == "buildings":
        assert len(s.buildings) == 3
        fractions = [b.size[0] * b.size[1] / 1e4 for b in s.buildings]
        assert all(0.05 <= f <= 0.10 for f in fractions)
        assert all(b.size[2] == 20.0 for b in s.buildings)
        for b in s.buildings:
            assert 0 <= b.corner[0] and b.corner[0] + b.size[0] <= 100
            assert 0 <= b.corner[1] and b.corner[1] + b.size[1] <= 100
    else:
        assert s.buildings == ()
    assert len(s.targets) == (1 if kind == "targets" else 0)
    if s.targets:
        assert s.targets[0].radius == 3.0


def test_protocol_is_deterministic_per_seed():
    for kind in KINDS:
        assert protocol_scene(kind, 11) == protocol_scene(kind, 11)
        assert protocol_scene(kind, 11) != protocol_scene(kind, 12)
    # empty and targets scenes of one seed share their cameras.
    assert protocol_scene("empty", 4).cameras == protocol_scene("targets", 4).cameras


def test_buildings_do_not_overlap():
    for seed in range(20):
        bs = protocol_scene("buildings", seed).buildings
        for i in range(3):
            for j in range(i + 1, 3):
                a, b = bs[i], bs[j]
                sep = (a.corner[0] + a.size[0] <= b.corner[0] or b.corner[0] + b.size[0] <= a.corner[0]
                       or a.corner[1] + a.size[1] <= b.corner[1] or b.corner[1] + b.size[1] <= a.corner[1])
                assert sep, (seed, i, j)


@pytest.mark.parametrize("kind", KINDS)
def test_initial_nadir_coverage_matches_the_papers(kind):
    # The papers report 17.63 % for their initial nadir configuration.
    cov = [evaluate(protocol_scene(kind, seed)).coverage for seed in range(20)]
    assert 0.15 <= np.mean(cov) <= 0.22
