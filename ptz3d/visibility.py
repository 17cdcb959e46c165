"""Line of sight from camera positions to ground samples (Open3D RaycastingScene).

Line of sight depends only on a camera's position and the static mesh, so it
is computed once per position and cached; pan, tilt and zoom never change it.
Only samples the camera could ever cover are cast: those within the range
``R(L_max) = f_px(L_max) / rho_min`` of the largest zoom, taken from the
bounding box of that sphere's ground disk (the camera's *window*).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.grid import GroundGrid
from ptz3d.mesh import raycasting_scene


@dataclasses.dataclass(frozen=True, eq=False)
class CameraVisibility:
    """What one camera position can ever see.

    rows, cols : slice
        The camera's window on the grid.
    visible : (h, w) bool
        Ground cells of the window within ``R(L_max)`` and in line of sight.
    """

    rows: slice
    cols: slice
    visible: np.ndarray

    def indices(self, grid: GroundGrid) -> np.ndarray:
        """Sample numbers of the visible samples, sorted."""
        return grid.index[self.rows, self.cols][self.visible]

    def raster(self, grid: GroundGrid) -> np.ndarray:
        """(ny, nx) bool over the whole grid: the domain D_i of the potential map."""
        out = np.zeros(grid.shape, dtype=bool)
        out[self.rows, self.cols] = self.visible
        return out


class Visibility:
    """Cached line of sight of a grid, per camera position.

    Parameters
    ----------
    grid : GroundGrid
    mesh : trimesh.Trimesh or None
        Occluders in world metres; None for an empty scene.
    rho_min : float
        Density that bounds the range, px/m.
    """

    def __init__(self, grid: GroundGrid, mesh: trimesh.Trimesh | None, rho_min: float = defaults.RHO_MIN):
        self.grid = grid
        self.rho_min = rho_min
        self._cache: dict[tuple, CameraVisibility] = {}
        self._raycaster = raycasting_scene(mesh) if mesh is not None and len(mesh.faces) else None

    @property
    def raycaster(self):
        """The Open3D ``RaycastingScene`` of the occluders, or None when nothing occludes.

        For line of sight to points other than the grid's (facades, pedestrians),
        through :func:`line_of_sight`.
        """
        return self._raycaster

    def _key(self, cam: PTZCamera) -> tuple:
        return (cam.position, round(cam.range(self.rho_min, zoom=cam.zoom_range[1]), 9))

    def __call__(self, cam: PTZCamera) -> CameraVisibility:
        """Visibility of one camera, computed on first use."""
        key = self._key(cam)
        if key not in self._cache:
            self.precompute([cam])
        return self._cache[key]

    def precompute(self, cameras: list[PTZCamera] | tuple[PTZCamera, ...]) -> None:
        """Compute the visibility of every camera not cached yet, in one batch of rays."""
        todo = {}
        for cam in cameras:
            key = self._key(cam)
            if key not in self._cache and key not in todo:
                todo[key] = cam
        if not todo:
            return
        jobs = []
        for key, cam in todo.items():
            c = cam.center
            r = key[1]
            rows, cols = self.grid.window(c[0] - r, c[0] + r, c[1] - r, c[1] + r)
            p = self.grid.window_points(rows, cols)
            in_range = self.grid.ground[rows, cols] & (np.sum((p - c) ** 2, axis=-1) <= r * r)
            jobs.append((key, c, rows, cols, p, in_range))
        if self._raycaster is not None:
            origins = np.concatenate([np.broadcast_to(c, (int(m.sum()), 3)) for _, c, _, _, _, m in jobs])
            targets = np.concatenate([p[m] for _, _, _, _, p, m in jobs])
            clear = line_of_sight(self._raycaster, origins, targets)
        start = 0
        for key, c, rows, cols, p, in_range in jobs:
            visible = in_range.copy()
            if self._raycaster is not None:
                n = int(in_range.sum())
                visible[in_range] = clear[start:start + n]
                start += n
            self._cache[key] = CameraVisibility(rows, cols, visible)


def line_of_sight(raycaster, origins: np.ndarray, targets: np.ndarray, eps: float = defaults.LOS_EPS) -> np.ndarray:
    """True where the segment origin -> target is not blocked by the mesh.

    A segment is clear when the first hit along the ray lies no nearer than
    ``eps`` metres before the target (so a mesh ground right under a sample
    does not hide it).

    Parameters
    ----------
    raycaster : open3d.t.geometry.RaycastingScene
    origins, targets : (m, 3) float
        World metres.

    Returns
    -------
    (m,) bool
    """
    import open3d as o3d

    d = targets - origins
    dist = np.linalg.norm(d, axis=1)
    rays = np.empty((len(d), 6), dtype=np.float32)
    rays[:, :3] = origins
    with np.errstate(invalid="ignore", divide="ignore"):
        rays[:, 3:] = d / dist[:, None]
    hit = raycaster.cast_rays(o3d.core.Tensor(rays), nthreads=0)["t_hit"].numpy()
    return hit >= dist - eps
