"""Procedural scenes: the bundled sample intersection (``assets/intersection.*``) and box cities.

A four-way crossing of two 14 m roads in a 70 m x 70 m ROI, after the real
intersection of the 2026 paper (section 4.3):

* asphalt, 3 m sidewalks raised 0.15 m, and zebra crossings (0.02 m) on every
  arm, in distinct colours;
* four corner buildings of different heights;
* four PTZ cameras on 3 m poles at the sidewalk corners, each looking at the
  centre of the crossing;
* a few pedestrians on the sidewalks and crossings (in the scene file only:
  pedestrians are dynamic occluders, not part of the static mesh).

Everything is built in the world frame (metres, z up); :func:`write_intersection`
stores the mesh as glTF binary, which is y-up by convention, and the scene file
says so (``up = "y"``).

:func:`box_city` draws the seeded cities of the scale benchmark (``ptz3d bench
--scale``): box buildings and pole-mounted cameras at fixed densities, so that
cities of different sizes differ only in size.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from scipy import ndimage

from ptz3d.camera import PTZCamera
from ptz3d.files.atomic import atomic_path
from ptz3d.files.scene_writer import write_scene
from ptz3d.mesh import Y_UP_TO_Z_UP
from ptz3d.scene import Pedestrian, Scene

SIZE = 70.0
ROAD_HALF = 7.0           # half the road width, metres
SIDEWALK = 3.0            # sidewalk width, metres
CURB = 0.15               # sidewalk height, metres
STRIPE = 0.02             # zebra stripe height, metres
BUILDING_HEIGHTS = (12.0, 20.0, 8.0, 30.0)   # SW, SE, NW, NE corners
CAMERA_HEIGHT = 3.0

COLOURS = {
    "road": (60, 60, 66, 255),
    "sidewalk": (180, 176, 168, 255),
    "stripe": (245, 245, 245, 255),
    "building": (166, 112, 86, 255),
}


def _box(lo, hi, colour) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    m = trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))
    m.visual.face_colors = colour
    return m


def intersection_mesh() -> trimesh.Trimesh:
    """The static mesh of the crossing, z up, ROI from (0, 0) to (70, 70)."""
    c = SIZE / 2
    road_lo, road_hi = c - ROAD_HALF, c + ROAD_HALF
    walk = SIDEWALK
    parts = [_box((0, 0, -0.1), (SIZE, SIZE, 0.0), COLOURS["road"])]
    corners = [((0, 0), (road_lo, road_lo)), ((road_hi, 0), (SIZE, road_lo)),
               ((0, road_hi), (road_lo, SIZE)), ((road_hi, road_hi), (SIZE, SIZE))]
    for (x0, y0), (x1, y1) in corners:
        parts.append(_box((x0, y0, 0.0), (x1, y1, CURB), COLOURS["sidewalk"]))
    for ((x0, y0), (x1, y1)), height in zip(corners, BUILDING_HEIGHTS):
        # The building keeps the sidewalk free along both roads.
        bx0, bx1 = (x0, x1 - walk) if x0 == 0 else (x0 + walk, x1)
        by0, by1 = (y0, y1 - walk) if y0 == 0 else (y0 + walk, y1)
        parts.append(_box((bx0, by0, CURB), (bx1, by1, CURB + height), COLOURS["building"]))
    # Zebra crossings on the four arms, just outside the central square: 0.5 m stripes every metre.
    offsets = np.arange(road_lo + 0.75, road_hi - 0.5, 1.0)
    for near, far in ((road_lo - 4.0, road_lo - 1.0), (road_hi + 1.0, road_hi + 4.0)):
        for o in offsets:
            parts.append(_box((o, near, 0.0), (o + 0.5, far, STRIPE), COLOURS["stripe"]))   # across the north-south road
            parts.append(_box((near, o, 0.0), (far, o + 0.5, STRIPE), COLOURS["stripe"]))   # across the east-west road
    return trimesh.util.concatenate(parts)


def intersection_scene(mesh_path: Path) -> Scene:
    """The scene of the crossing: the mesh, four corner cameras aimed at the centre, pedestrians."""
    c = SIZE / 2
    r = ROAD_HALF + 0.5
    centre = np.array([c, c, 0.0])
    cameras = tuple(
        PTZCamera(name, (c + dx * r, c + dy * r, CURB + CAMERA_HEIGHT)).aimed_at(centre)
        for name, (dx, dy) in zip(("C1", "C2", "C3", "C4"), ((-1, -1), (1, -1), (-1, 1), (1, 1)))
    )
    pedestrians = (
        Pedestrian("P1", (c - ROAD_HALF - 1.5, 20.0), heading=90.0),
        Pedestrian("P2", (c, c - ROAD_HALF - 2.5), heading=0.0),
        Pedestrian("P3", (50.0, c + ROAD_HALF + 1.5), heading=180.0),
        Pedestrian("P4", (c + 3.0, c + 2.0), heading=45.0),
    )
    return Scene(name="sample-intersection", size=(SIZE, SIZE), interval=0.5, cameras=cameras,
                 pedestrians=pedestrians, mesh=Path(mesh_path).resolve(), up="y", units=1.0)


def write_intersection(folder: str | Path, panorama_width: int | None = 2048) -> tuple[Path, Path]:
    """Write ``intersection.glb`` (y-up, as glTF is) and ``intersection.toml`` into ``folder``.

    With ``panorama_width``, also render each camera's equirectangular
    panorama (:func:`ptz3d.render.views.render_panorama`, centre column at the
    camera's initial pan) into ``intersection_panoramas/<camera>.jpg`` and name
    it in the scene file: stand-ins for the real panoramas a site survey would
    take, so ``ptz3d views`` has something to cut from.
    """
    import dataclasses

    folder = Path(folder)
    mesh = intersection_mesh()
    mesh.apply_transform(np.linalg.inv(Y_UP_TO_Z_UP))  # z-up world to glTF's y-up
    glb = folder / "intersection.glb"
    with atomic_path(glb) as tmp:
        tmp.write_bytes(mesh.export(file_type="glb"))
    scene = intersection_scene(glb)
    if panorama_width is not None:
        from PIL import Image

        from ptz3d.site import scene_mesh
        from ptz3d.render.views import render_panorama

        occluders = scene_mesh(scene)
        cameras = []
        for cam in scene.cameras:
            cam = dataclasses.replace(cam, pano_yaw_offset=cam.pan)
            pano = render_panorama(scene, cam, occluders, width=panorama_width)
            path = folder / "intersection_panoramas" / f"{cam.name}.jpg"
            with atomic_path(path) as tmp:
                Image.fromarray(pano.color).save(tmp, format="JPEG", quality=90)
            cameras.append(dataclasses.replace(cam, panorama=str(path.resolve())))
        scene = scene.with_cameras(cameras)
    toml = write_scene(scene, folder / "intersection.toml")
    return glb, toml


# --------------------------------------------------------------------------
# box cities (the scale benchmark)
# --------------------------------------------------------------------------

CITY_M2_PER_CAMERA = 1000.0        # one camera per 1,000 m^2
CITY_M2_PER_BUILDING = 3300.0      # one building per 3,300 m^2
CITY_BUILDING_SIDE = (10.0, 40.0)  # footprint side, metres
CITY_BUILDING_HEIGHT = (6.0, 40.0)  # metres
CITY_CAMERA_HEIGHT = 10.0          # metres, pole height
CITY_TILT_DEG = (15.0, 60.0)       # the cameras' starting tilt, degrees below the horizon


def box_city(size: float, seed: int = 0, n_cameras: int | None = None, interval: float = 1.0) -> Scene:
    """A seeded square city of box buildings with PTZ cameras on poles.

    One building per 3,300 m^2 (sides 10-40 m on the 1 m lattice, 6-40 m tall,
    kept 2 m apart) and, unless ``n_cameras`` says otherwise, one camera per
    1,000 m^2 on a 10 m pole at a free point of the ground, pointing at a
    random pan and a tilt of 15-60 degrees at zoom 1.

    Parameters
    ----------
    size : float
        Side of the square ROI, metres.
    seed : int
        One ``numpy.random.default_rng(seed)`` draws the buildings, then the cameras.
    """
    from ptz3d.scene import Building

    rng = np.random.default_rng(seed)
    cells = int(round(size))
    n_buildings = int(round(size * size / CITY_M2_PER_BUILDING))
    n_cameras = int(round(size * size / CITY_M2_PER_CAMERA)) if n_cameras is None else int(n_cameras)
    taken = np.zeros((cells, cells), dtype=bool)  # 1 m lattice, buildings grown by the 2 m gap
    buildings = []
    for _ in range(50 * max(n_buildings, 1)):
        if len(buildings) == n_buildings:
            break
        lx, ly = rng.integers(*CITY_BUILDING_SIDE, size=2, endpoint=True)
        x0, y0 = rng.integers(0, cells - lx + 1), rng.integers(0, cells - ly + 1)
        if taken[max(y0 - 2, 0):y0 + ly + 2, max(x0 - 2, 0):x0 + lx + 2].any():
            continue
        taken[y0:y0 + ly, x0:x0 + lx] = True
        height = float(np.round(rng.uniform(*CITY_BUILDING_HEIGHT), 1))
        buildings.append(Building(corner=(float(x0), float(y0)), size=(float(lx), float(ly), height)))
    # Cameras stand at inner lattice points (cell corners) at least 1 m from every building.
    near = ndimage.binary_dilation(taken, np.ones((3, 3), dtype=bool))
    free = ~(near[:-1, :-1] | near[:-1, 1:] | near[1:, :-1] | near[1:, 1:])  # point (c + 1, r + 1)
    rows, cols = np.nonzero(free)
    pick = rng.choice(len(rows), size=n_cameras, replace=False)
    pans = rng.uniform(0.0, 2.0 * np.pi, n_cameras)
    tilts = np.radians(rng.uniform(*CITY_TILT_DEG, n_cameras))
    cameras = tuple(
        PTZCamera(name=f"C{i + 1}", position=(float(cols[k] + 1), float(rows[k] + 1), CITY_CAMERA_HEIGHT),
                  pan=float(pans[i]), tilt=float(tilts[i]))
        for i, k in enumerate(pick)
    )
    return Scene(name=f"box-city-{size:g}m-{seed}", size=(float(size), float(size)), interval=interval,
                 buildings=tuple(buildings), cameras=cameras)
