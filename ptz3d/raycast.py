"""The one Open3D raycasting scene of a site, and rays cast through it in bounded chunks.

A :class:`~ptz3d.site.Site` builds one ``RaycastingScene`` (Embree) of its
occluders; the heightmap of a mesh scene, the line of sight of the ground
grid, facades and pedestrians all cast through it. Rays are float32 world
metres, as Open3D takes them. No call allocates more than ``chunk`` rays at a
time, however many it is asked for.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ptz3d import defaults


def raycasting_scene(mesh: trimesh.Trimesh):
    """An Open3D ``RaycastingScene`` (Embree) of a mesh's triangles, float32 world metres."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    return scene


def first_hits(raycaster, origins: np.ndarray, directions: np.ndarray, chunk: int = defaults.RAY_CHUNK) -> np.ndarray:
    """Distance along each ray to its first hit, ``inf`` where it hits nothing.

    Parameters
    ----------
    raycaster : open3d.t.geometry.RaycastingScene
    origins : (m, 3) or (3,) float
        World metres; one origin is shared by every ray.
    directions : (m, 3) float
        Unit vectors (distances are then metres).
    chunk : int
        Most rays cast in one call.

    Returns
    -------
    (m,) float32
    """
    import open3d as o3d

    directions = np.asarray(directions)
    origins = np.asarray(origins)
    out = np.empty(len(directions), dtype=np.float32)
    for start in range(0, len(directions), chunk):
        stop = min(start + chunk, len(directions))
        rays = np.empty((stop - start, 6), dtype=np.float32)
        rays[:, :3] = origins if origins.ndim == 1 else origins[start:stop]
        rays[:, 3:] = directions[start:stop]
        out[start:stop] = raycaster.cast_rays(o3d.core.Tensor(rays), nthreads=0)["t_hit"].numpy()
    return out


def line_of_sight(raycaster, origins: np.ndarray, targets: np.ndarray, eps: float = defaults.LOS_EPS,
                  chunk: int = defaults.RAY_CHUNK) -> np.ndarray:
    """True where the segment origin -> target is not blocked by the mesh.

    A segment is clear when the first hit along the ray lies no nearer than
    ``eps`` metres before the target (so a mesh ground right under a sample
    does not hide it).

    Parameters
    ----------
    raycaster : open3d.t.geometry.RaycastingScene
    origins : (m, 3) or (3,) float
        World metres; one origin may serve every target.
    targets : (m, 3) float
        World metres.

    Returns
    -------
    (m,) bool
    """
    targets = np.asarray(targets, dtype=float)
    out = np.empty(len(targets), dtype=bool)
    origins = np.asarray(origins, dtype=float)
    for start in range(0, len(targets), chunk):
        stop = min(start + chunk, len(targets))
        o = origins if origins.ndim == 1 else origins[start:stop]
        d = targets[start:stop] - o
        dist = np.linalg.norm(d, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = d / dist[:, None]
        out[start:stop] = first_hits(raycaster, o, unit, chunk) >= dist - eps
    return out
