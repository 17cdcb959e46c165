"""The humanoid pedestrian body: inside the analytic box at every phase, walking with time, dressed by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptz3d.pedestrians import body_corners
from ptz3d.render.body import STRIDE, Humanoid, clothing, gait_phase, humanoid_bodies
from ptz3d.scene import Pedestrian


@pytest.mark.parametrize("height, width", [(1.8, 0.4), (1.2, 0.3), (2.0, 0.6)])
def test_the_body_stays_in_its_analytic_box_at_every_phase_and_heading(height, width):
    body = Humanoid.build(height, width, "P")
    for heading in (0.0, 37.0, 90.0, 211.0):
        ped = Pedestrian("P", (5.0, -3.0), heading=heading, height=height, width=width)
        corners = body_corners([ped], 1.5)[0]
        # The box's own frame: forward along the heading, side to its left, up.
        a = math.radians(heading)
        axes = np.array([[math.cos(a), math.sin(a), 0.0], [-math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
        lo, hi = (corners @ axes.T).min(axis=0), (corners @ axes.T).max(axis=0)
        for phase in np.linspace(0.0, 2.0 * math.pi, 13):
            local = body.posed(phase, heading, (5.0, -3.0, 1.5)).vertices @ axes.T
            assert np.all(local >= lo - 1e-9) and np.all(local <= hi + 1e-9)
    # Standing, it is as tall as the box: crown at the top, soles on the ground; the arms reach its sides.
    rest = body.posed(0.0, 0.0, (0.0, 0.0, 0.0)).bounds
    np.testing.assert_allclose(rest[:, 2], [0.0, height], atol=1e-9)
    np.testing.assert_allclose(rest[:, 1], [-width / 2, width / 2], atol=1e-9)


def test_at_full_swing_a_foot_reaches_the_box_front():
    # sin(phase) = 1: the legs' swing is the largest that keeps the foot inside +-width/2 (module header).
    # The foot's facets (SECTIONS around) fall short of the true sphere's extreme by under 0.1 mm.
    bounds = Humanoid.build(1.8, 0.4, "P").posed(math.pi / 2, 0.0, (0.0, 0.0, 0.0)).bounds
    np.testing.assert_allclose(bounds[:, 0], [-0.2, 0.2], atol=1e-4)


def test_a_walker_steps_once_per_stride_and_a_stander_stands():
    walker = Pedestrian("W", (0.0, 0.0), path=((0.0, 0.0), (50.0, 0.0)), speed=1.2, height=1.7)
    period = STRIDE * walker.height / walker.speed          # seconds per gait cycle
    assert gait_phase(walker, period) - gait_phase(walker, 0.0) == pytest.approx(2.0 * math.pi)
    assert gait_phase(walker, 0.25 * period) - gait_phase(walker, 0.0) == pytest.approx(math.pi / 2)
    standing = Pedestrian("S", (0.0, 0.0))
    assert gait_phase(standing, 0.0) == gait_phase(standing, 17.3) == 0.0
    # Two walkers of one crowd start their cycles apart.
    other = Pedestrian("W2", (0.0, 0.0), path=walker.path, speed=walker.speed, height=walker.height)
    assert gait_phase(other, 0.0) != gait_phase(walker, 0.0)


def test_clothes_are_seeded_by_name():
    assert clothing("P1") == clothing("P1")
    assert len({clothing(f"P{k}") for k in range(20)}) > 5
    bodies = humanoid_bodies([Pedestrian("P1", (0.0, 0.0)), Pedestrian("P2", (3.0, 0.0))], np.array([0.0, 1.0]))
    assert len(bodies) == 2 and bodies[1].bounds[0, 2] == pytest.approx(1.0)
    colours = {tuple(c) for c in bodies[0].visual.face_colors[:, :3]}
    assert set(clothing("P1")) <= colours and len(colours) == 3   # shirt, trousers and skin


def test_a_body_is_built_once_and_posed_per_call():
    from ptz3d.render import body as body_module

    ped = Pedestrian("Once", (1.0, 2.0), path=((1.0, 2.0), (9.0, 2.0)), speed=1.0)
    assert body_module.built(ped.height, ped.width, ped.name) is body_module.built(ped.height, ped.width, ped.name)
    before = body_module.built.cache_info()
    first = humanoid_bodies([ped], time=0.0)[0]
    second = humanoid_bodies([ped], time=0.3)[0]
    after = body_module.built.cache_info()
    assert after.misses == before.misses and after.hits == before.hits + 2      # no rebuild on either call
    # Posing makes new meshes: the cached parts are left as built.
    rest = body_module.built(ped.height, ped.width, ped.name).posed(0.0, 0.0, (0.0, 0.0, 0.0))
    assert first is not second and rest.bounds[0, 2] == pytest.approx(0.0)


def test_a_walker_moves_its_limbs_with_time_and_a_stander_does_not():
    from ptz3d.render.views import labelled_parts
    from ptz3d.scene import Scene

    walker = Pedestrian("W", (5.0, 5.0), path=((5.0, 5.0), (20.0, 5.0)), speed=1.2)
    standing = Pedestrian("S", (8.0, 5.0))
    for ped, moves in ((walker, True), (standing, False)):
        scene = Scene("t", (30.0, 30.0), 1.0, pedestrians=(ped,))
        a = labelled_parts(scene, None, time=0.0)["pedestrian"].vertices
        b = labelled_parts(scene, None, time=0.4)["pedestrian"].vertices
        assert a.shape == b.shape
        assert (not np.allclose(a, b)) is moves
