"""Scene geometry as triangle meshes (trimesh): box buildings and mesh files.

The result is in the scene's world frame (metres, z up, ground at z = 0): a
mesh file is scaled by ``units``, turned z-up when it is y-up (glTF), and
shifted so that its point ``origin`` (metres) lands on the scene origin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ptz3d.scene import Building, Scene

# y-up to z-up: x stays, y becomes z, z becomes -y (a +90 degree turn about x).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def box_mesh(building: Building) -> trimesh.Trimesh:
    """The closed box of a building, standing on z = 0."""
    lx, ly, lz = building.size
    x0, y0 = building.corner
    return trimesh.creation.box(extents=(lx, ly, lz), transform=trimesh.transformations.translation_matrix((x0 + lx / 2, y0 + ly / 2, lz / 2)))


class MeshError(ValueError):
    """A mesh file that cannot be used; the text says why."""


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
    return mesh


def scene_mesh(scene: Scene) -> trimesh.Trimesh | None:
    """Every occluder of a scene as one mesh (buildings and the mesh file), or None if there is none."""
    parts = [box_mesh(b) for b in scene.buildings]
    if scene.mesh is not None:
        parts.append(load_mesh(scene.mesh, scene.up, scene.units, scene.origin))
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
