"""The 2026 paper's pedestrian scenes (section 4.2 and Appendix E).

* :func:`static_scene`: 70 m x 70 m, four buildings, eight cameras 10 m high,
  four standing pedestrians (section 4.2, Figures 7-8);
* :func:`crowd_scene`: 50 m x 50 m, ten cameras 10 m high at random points,
  50 or 100 pedestrians (section 4.2, Figure 9);
* :func:`street_scene`: a 60 m x 15 m street, three buildings, ten cameras 3 m
  high along both sides, initially nadir, with one pedestrian walking the
  centre line end to end (``"line"``) or three walking a circle at a crossing
  (``"circle"``), 0.5 m/s (Appendix E, Figure D1).

The paper gives its lens as "a focal length of 50 mm" without the sensor; we
read it as a full-frame (36 mm wide) equivalent, a horizontal field of view of
2 atan(18 / 50) = 39.6 degrees at zoom 1. It does not give the layouts
either: the buildings, camera positions and pedestrians here are our own,
fixed (static, street) or seeded (crowd), and stated in each function.
"""

from __future__ import annotations

import math

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.grid import building_mask
from ptz3d.scene import Building, Pedestrian, Scene

LENS_HFOV = 2.0 * math.atan(18.0 / 50.0)   # radians: 50 mm on a 36 mm wide sensor
WIDE_1960 = (1960, 1080)                   # the paper's "1960x1080"
HD_720 = (1280, 720)


def _camera(name: str, x: float, y: float, z: float, resolution: tuple[int, int]) -> PTZCamera:
    return PTZCamera(name, (x, y, z), hfov=LENS_HFOV, resolution=resolution)


def static_scene() -> Scene:
    """Section 4.2's static scene: 70 m x 70 m, four 12-20 m buildings, eight cameras, four pedestrians.

    The buildings stand in the four quadrants around a crossing of two 20 m
    streets; the cameras stand in the streets at 10 m, aimed by whatever
    controller runs first (the paper starts from its scene coverage solution);
    the pedestrians stand in the streets facing different ways. Their bodies
    occlude nothing (``pedestrians_occlude`` off): the paper's static table
    has no such occlusion.
    """
    buildings = (
        Building((5.0, 5.0), (20.0, 20.0, 20.0)),
        Building((45.0, 5.0), (20.0, 18.0, 12.0)),
        Building((5.0, 45.0), (18.0, 20.0, 16.0)),
        Building((45.0, 45.0), (20.0, 20.0, 14.0)),
    )
    spots = [(30.0, 8.0), (40.0, 30.0), (62.0, 32.0), (38.0, 62.0), (28.0, 40.0), (8.0, 38.0), (35.0, 35.0), (2.0, 2.0)]
    cameras = tuple(_camera(f"C{i + 1}", x, y, 10.0, WIDE_1960) for i, (x, y) in enumerate(spots))
    pedestrians = (
        Pedestrian("P1", (32.0, 20.0), heading=90.0),
        Pedestrian("P2", (55.0, 36.0), heading=180.0),
        Pedestrian("P3", (36.0, 52.0), heading=270.0),
        Pedestrian("P4", (14.0, 33.0), heading=0.0),
    )
    return Scene("pedestrians-static", (70.0, 70.0), 1.0, buildings=buildings, pedestrians=pedestrians, cameras=cameras,
                 pedestrians_occlude=False)


# Least distance between two pedestrians of a crowd, metres: more than the 0.57 m diagonal of two
# 0.4 m bodies, so that no two bodies overlap whatever their headings.
CROWD_SPACING = 0.6


def crowd_scene(n_pedestrians: int, seed: int = 0, n_cameras: int = 10) -> Scene:
    """Section 4.2's crowd: 50 m x 50 m, ``n_cameras`` at random points 10 m high, a seeded crowd.

    The crowd gathers in three groups (Gaussian, sigma 4 m, centres drawn in
    the middle 60 % of the ROI), so that it has dense and empty parts as in
    the paper's Figure 9; headings are uniform. No two stand closer than
    :data:`CROWD_SPACING` (two bodies cannot share the ground, and one
    standing inside another would be hidden from every camera): a pedestrian
    too close to an earlier one is drawn again from its group.
    """
    rng = np.random.default_rng(seed)
    size = 50.0
    cams = tuple(_camera(f"C{i + 1}", *rng.uniform(0.5, size - 0.5, 2), 10.0, WIDE_1960) for i in range(n_cameras))
    centres = rng.uniform(0.2 * size, 0.8 * size, size=(3, 2))
    group = rng.integers(0, 3, n_pedestrians)

    def draw(k):
        return np.clip(centres[group[k]] + rng.normal(0.0, 4.0, k.shape + (2,)), 0.5, size - 0.5)

    xy = draw(np.arange(n_pedestrians))
    for k in range(1, n_pedestrians):  # at most 100 pedestrians, each redrawn rarely: not a hot path
        while np.min(np.hypot(*(xy[:k] - xy[k]).T)) < CROWD_SPACING:
            xy[k] = draw(np.array(k))
    heading = rng.uniform(0.0, 360.0, n_pedestrians)
    peds = tuple(Pedestrian(f"P{k + 1}", (float(x), float(y)), heading=float(h)) for k, ((x, y), h) in enumerate(zip(xy, heading)))
    return Scene(f"pedestrians-crowd-{n_pedestrians}-{seed}", (size, size), 1.0, pedestrians=peds, cameras=cams)


STREET_BUILDINGS = (
    Building((8.0, 11.0), (12.0, 4.0, 8.0)),
    Building((30.0, 0.0), (8.0, 4.0, 10.0)),
    Building((44.0, 11.0), (12.0, 4.0, 6.0)),
)
CROSSING = (25.0, 7.5)


def street_scene(trajectory: str = "line", circle_radius: float = 3.0) -> Scene:
    """Appendix E's street: 60 m (x) x 15 m (y), three buildings, ten cameras, walking pedestrians.

    Cameras stand 3 m high 0.5 m inside both kerbs, five per side, off the
    buildings, all starting nadir. ``"line"``: one pedestrian walks the centre
    line y = 7.5 from x = 0.5 to x = 59.5. ``"circle"``: three walk clockwise
    round a circle of ``circle_radius`` at the crossing x = 25, a third of the
    way apart. Everyone walks at 0.5 m/s.
    """
    xs_south = (3.0, 15.0, 26.0, 42.0, 54.0)
    xs_north = (3.0, 24.0, 34.0, 40.0, 58.0)
    cams = tuple(_camera(f"C{i + 1}", x, y, 3.0, HD_720)
                 for i, (x, y) in enumerate([(x, 0.5) for x in xs_south] + [(x, 14.5) for x in xs_north]))
    if trajectory == "line":
        peds = (Pedestrian("P1", (0.5, 7.5), path=((59.5, 7.5),), speed=0.5),)
    elif trajectory == "circle":
        peds = tuple(
            Pedestrian(f"P{k + 1}", _circle_point(k / 3.0, circle_radius), path=_circle_path(k / 3.0, circle_radius),
                       speed=0.5, loop=True)
            for k in range(3))
    else:
        raise ValueError(f"unknown trajectory {trajectory!r}; use 'line' or 'circle'")
    return Scene(f"pedestrians-street-{trajectory}", (60.0, 15.0), 0.5, buildings=STREET_BUILDINGS,
                 pedestrians=peds, cameras=cams)


def _circle_point(fraction: float, radius: float) -> tuple[float, float]:
    a = -2.0 * math.pi * fraction  # clockwise
    return (CROSSING[0] + radius * math.cos(a), CROSSING[1] + radius * math.sin(a))


def _circle_path(start: float, radius: float, n: int = 48) -> tuple[tuple[float, float], ...]:
    """Waypoints round the circle from ``start`` (fraction of a turn), clockwise; the loop closes it."""
    return tuple(_circle_point(start + k / n, radius) for k in range(1, n))


def check_layout(scene: Scene) -> None:
    """Raise ValueError if a camera or pedestrian stands inside a building (a layout bug)."""
    for what, xy in [("camera " + c.name, c.position[:2]) for c in scene.cameras] + \
                    [("pedestrian " + p.name, p.position) for p in scene.pedestrians]:
        if building_mask(np.array([xy[0]]), np.array([xy[1]]), scene.buildings).any():
            raise ValueError(f"{scene.name}: {what} at {xy} stands inside a building")
