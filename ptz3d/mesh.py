"""Scene geometry as triangle meshes (trimesh): box buildings, mesh files, heightmaps.

The result is in the scene's world frame (metres, z up, ground at z = 0): a
mesh file is scaled by ``units``, turned z-up when it is y-up (glTF), and
shifted so that its point ``origin`` (metres) lands on the scene origin.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import trimesh

from ptz3d import defaults
from ptz3d.errors import MeshError
from ptz3d.raycast import first_hits, raycasting_scene
from ptz3d.scene import Building

# A scene mesh spans between these, metres (after units); beyond, the units are wrong.
MESH_EXTENT = (1.0, 50_000.0)
# Farther than this from the scene origin, float32 raycasting loses centimetres: re-centre.
MESH_FAR = 20_000.0

# y-up to z-up: x stays, y becomes z, z becomes -y (a +90 degree turn about x).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def box_mesh(building: Building) -> trimesh.Trimesh:
    """The closed box of a building, standing on z = 0."""
    lx, ly, lz = building.size
    x0, y0 = building.corner
    return trimesh.creation.box(extents=(lx, ly, lz), transform=trimesh.transformations.translation_matrix((x0 + lx / 2, y0 + ly / 2, lz / 2)))


def load_mesh(path: str | Path, up: str = "z", units: float = 1.0, origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Load a mesh file into the world frame; multi-part scenes are flattened with their transforms.

    Raises
    ------
    MeshError
        When trimesh cannot read the file or it holds no triangles.
    """
    path = Path(path)
    try:
        loaded = trimesh.load(str(path), force="mesh")
    except Exception as err:  # trimesh raises many types, by format
        raise MeshError(f"cannot read {path.name} ({type(err).__name__}: {err})") from None
    mesh = loaded if isinstance(loaded, trimesh.Trimesh) else trimesh.util.concatenate(list(getattr(loaded, "geometry", {}).values()))
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"{path.name} holds no triangles")
    mesh = mesh.copy()
    if up == "y":
        mesh.apply_transform(Y_UP_TO_Z_UP)
    mesh.apply_scale(units)
    mesh.apply_translation(-np.asarray(origin, dtype=float))
    extent = float(np.max(mesh.extents))
    if not MESH_EXTENT[0] <= extent <= MESH_EXTENT[1]:
        raise MeshError(f"{path.name} spans {extent:.3g} m at units = {units:g}, outside the plausible "
                        f"{MESH_EXTENT[0]:g} m .. {MESH_EXTENT[1]:g} m for a scene; check the scene's units (metres per mesh unit)")
    far = float(np.max(np.abs(mesh.bounds)))
    if far > MESH_FAR:
        raise MeshError(f"{path.name} lies {far:.3g} m from the scene origin; set the scene's origin to a point "
                        f"of the mesh, for example {np.round(mesh.bounds[0] + np.asarray(origin), 1).tolist()}")
    return mesh


# --------------------------------------------------------------------------
# heightmap: the ground and the obstacles of a mesh, on the sampling grid
# --------------------------------------------------------------------------

class Heightmap(NamedTuple):
    """What downward raycasts see of a mesh on a grid of cells, ``(ny, nx)`` each.

    top : float
        Height of the first surface hit from above, metres (NaN where the ray
        hits nothing).
    ground : float
        The terrain under it: the grey opening of ``top`` by a flat square of
        ``ground_window`` metres (objects narrower than the window are cut
        away), never above ``top`` nor above the lowest surface seen from
        below; where nothing was hit, the median ground. A slope is terrain,
        also where it runs off the grid.
    obstacle : bool
        Cells whose top stands more than ``threshold`` above the ground.
    """

    top: np.ndarray
    ground: np.ndarray
    obstacle: np.ndarray


def heightmap(mesh: trimesh.Trimesh, xs: np.ndarray, ys: np.ndarray, threshold: float = defaults.OBSTACLE_HEIGHT,
              ground_window: float = defaults.GROUND_WINDOW, raycaster=None) -> Heightmap:
    """Top surface, terrain and obstacle cells of a mesh at cell centres (DSM, DTM, their difference).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        World metres, z up.
    xs, ys : (nx,), (ny,) float
        Cell centres, metres.
    threshold : float
        Height above the ground that makes a cell an obstacle, metres.
    ground_window : float
        Side of the opening's square, metres; it must exceed the widest
        building, or that building's roof is taken for terrain.
    raycaster : open3d.t.geometry.RaycastingScene, optional
        The mesh's (:func:`ptz3d.raycast.raycasting_scene`), to avoid building it twice.
    """
    from scipy import ndimage

    top_z, low_z = float(mesh.bounds[1, 2]) + 1.0, float(mesh.bounds[0, 2]) - 1.0
    x, y = np.meshgrid(xs, ys)
    scene = raycasting_scene(mesh) if raycaster is None else raycaster

    def first_hit(z0: float, dz: float) -> np.ndarray:
        origins = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z0)])
        t = first_hits(scene, origins, np.broadcast_to([0.0, 0.0, dz], (x.size, 3))).reshape(x.shape)
        return np.where(np.isfinite(t), z0 + dz * t, np.nan)

    top = first_hit(top_z, -1.0)
    # The lowest surface, seen from below: a ground plane under the buildings, or
    # a building's floor. Where the mesh has one, it bounds the terrain from above,
    # even for a building that the opening cannot remove (one that runs off the grid).
    bottom = first_hit(low_z, 1.0)
    hit = np.isfinite(top)
    if not hit.any():
        zero = np.zeros(x.shape)
        return Heightmap(top, zero, np.zeros(x.shape, dtype=bool))
    spacing = float(xs[1] - xs[0]) if len(xs) > 1 else 1.0
    size = max(1, int(round(ground_window / spacing)))
    filled = np.where(hit, top, np.nanmin(top))
    # The opening is taken on two paddings and the higher kept (both are <= top):
    # repeating the edge keeps the level of flat ground at the border, extending
    # the slope (odd reflection) keeps a ramp that runs off the border from
    # reading as an obstacle.
    pad = min(size, 2 * max(filled.shape) - 1)
    openings = []
    for mode in ({"mode": "edge"}, {"mode": "reflect", "reflect_type": "odd"}):
        padded = np.pad(filled, pad, **mode)
        openings.append(ndimage.grey_opening(padded, size=(size, size), mode="nearest")[pad:-pad, pad:-pad])
    ground = np.minimum(np.maximum(*openings), filled)
    ground = np.where(np.isfinite(bottom), np.minimum(ground, bottom), ground)
    ground = np.where(hit, ground, float(np.median(ground[hit])))
    obstacle = hit & (top - ground > threshold)
    return Heightmap(top, ground, obstacle)
