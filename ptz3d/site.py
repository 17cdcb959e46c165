"""The Site: everything about a place that does not depend on where the cameras point.

Built once per command (or once per server process) and shared by every
controller, experiment, tracker and renderer:

* the scene, as read and validated;
* its occluder mesh, loaded once;
* one Open3D raycasting scene of it, used by the heightmap and the line of sight;
* the ground grid, the region of interest and the validated camera mounts;
* the line-of-sight cache (:class:`~ptz3d.visibility.Visibility`), which
  depends only on camera positions.

A problem is a site plus cameras (:class:`ptz3d.control.base.Problem`); a
controller gets both through it, and any number of problems share one site.
Before anything is built, :func:`check_budget` estimates the site's memory
and refuses one that cannot fit, with a :class:`~ptz3d.errors.BudgetError`.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Sequence

import numpy as np
import trimesh

from ptz3d import budget, defaults
from ptz3d.camera import PTZCamera, focal_px
from ptz3d.errors import MeshError, RasterError, SceneError
from ptz3d.files.rasters import load_heightmap, roi_mask
from ptz3d.grid import GroundGrid, make_grid
from ptz3d.mesh import box_mesh, load_mesh, units_hint
from ptz3d.raycast import raycasting_scene
from ptz3d.scene import Scene
from ptz3d.terrain import heightmap_mesh
from ptz3d.visibility import Visibility


def scene_mesh(scene: Scene) -> trimesh.Trimesh | None:
    """Every occluder of a scene as one ``trimesh.Trimesh`` in world metres, or None if there is none.

    The box buildings, and the mesh file or the blocky surface of the
    heightmap (:func:`ptz3d.terrain.heightmap_mesh`, cells ``scene.interval``
    metres square).

    Raises
    ------
    MeshError
        When the mesh file or the heightmap cannot be used.
    """
    parts = [box_mesh(b) for b in scene.buildings]
    if scene.heightmap is not None:
        try:
            heights = load_heightmap(scene.heightmap, scene.height_scale)
        except RasterError as err:
            raise MeshError(str(err)) from None
        parts.append(heightmap_mesh(heights, scene.interval))
    elif scene.mesh is not None:
        parts.append(load_mesh(scene.mesh, scene.up, scene.units, scene.origin))
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)


def estimate_bytes(scene: Scene, faces: int = 0, rho_min: float = defaults.RHO_MIN) -> int:
    """Peak memory of a job on a site of this scene and its cameras, bytes (:func:`ptz3d.budget.site_bytes`)."""
    window = budget.footprint_windows(camera_ranges(scene.cameras, rho_min), scene.interval, scene.size)
    return budget.site_bytes(scene.size, scene.interval, faces, len(scene.cameras), int(window.max(initial=0)))


def camera_ranges(cameras: Sequence[PTZCamera], rho_min: float = defaults.RHO_MIN) -> np.ndarray:
    """(n,) float, each camera's range ``R(L)`` at its current zoom, metres."""
    if not len(cameras):
        return np.zeros(0)
    hfov = np.array([c.hfov for c in cameras])
    width = np.array([c.resolution[0] for c in cameras], dtype=float)
    zoom = np.array([c.zoom for c in cameras])
    return focal_px(hfov, width, zoom) / rho_min


def check_budget(scene: Scene, faces: int = 0, budget_bytes: int | None = None,
                 cameras: Sequence[PTZCamera] | None = None, rho_min: float = defaults.RHO_MIN) -> None:
    """Refuse a job on this scene that cannot fit: its samples (and mesh), its cameras, the rays they cast.

    ``cameras`` default to the scene's; ``budget_bytes`` to :func:`ptz3d.budget.memory_budget`.
    Each refusal is one line saying what to change.

    Raises
    ------
    BudgetError
    """
    cams = scene.cameras if cameras is None else cameras
    # The count first: the ranges below are one pass over the cameras.
    budget.check_cameras(len(cams), scene.source)
    ranges = camera_ranges(cams, rho_min)
    window = int(budget.footprint_windows(ranges, scene.interval, scene.size).max(initial=0))
    budget.check_samples(scene.size, scene.interval, faces, scene.source, budget=budget_bytes, cameras=len(cams),
                         window=window)
    budget.check_rays(ranges, scene.interval, scene.size, scene.source)


def check_render(scene: Scene, cameras: Sequence[PTZCamera], depth: bool = False, segmentation: bool = False,
                 budget_bytes: int | None = None) -> None:
    """Refuse views of ``cameras`` that cannot be rendered beside the scene's site; the line names ``cameras[i].resolution``.

    Raises
    ------
    BudgetError
    """
    budget.check_views([c.resolution for c in cameras], [f"cameras[{i}].resolution" for i in range(len(cameras))],
                       depth, segmentation, scene.source, budget_bytes, base=estimate_bytes(scene))


def check_mounts(cameras: Sequence[PTZCamera], grid: GroundGrid, source=None) -> None:
    """Refuse a camera that stands inside an obstacle or under the ground of the grid.

    The scene file's own check knows only box buildings; this one also sees the
    buildings of a mesh (its heightmap). Raises :class:`~ptz3d.errors.SceneError`.
    """
    if not len(cameras):
        return
    r, c = grid.cell_under(np.array([cam.position[:2] for cam in cameras]))
    for i, cam in enumerate(cameras):
        top = grid.surface[r[i], c[i]]
        if cam.position[2] <= top:
            what = "inside a building of the mesh" if grid.building[r[i], c[i]] else "below the ground of the mesh"
            tall = float(top - grid.height[r[i], c[i]])  # an obstacle taller than any building: wrong units?
            raise SceneError(source, f"cameras[{i}].position",
                             f"({cam.position[0]:g}, {cam.position[1]:g}, {cam.position[2]:g}) is {what} "
                             f"(surface at {top:.2f} m there); raise it above {top:.2f} m or move it"
                             + units_hint(tall / defaults.MESH_MAX_HEIGHT))


@dataclasses.dataclass(frozen=True, eq=False)
class Site:
    """A place made ready once: scene, mesh, one raycaster, grid, ROI, line-of-sight cache.

    Build it with :meth:`from_scene`; then ``Problem(site, cameras)`` for each
    camera configuration to solve or score.

    Attributes
    ----------
    scene : Scene
        As read; its cameras are the installed configuration.
    mesh : trimesh.Trimesh or None
        Every occluder in world metres (:func:`ptz3d.site.scene_mesh`).
    raycaster : open3d.t.geometry.RaycastingScene or None
        The one raycasting scene of ``mesh``; None when nothing occludes.
    grid : GroundGrid
    roi : (ny, nx) bool
        The region of interest (ground cells only).
    visibility : Visibility
        Line of sight per camera position, cast on demand.
    rho_min : float
        Minimum pixel density of the coverage model, px/m.
    """

    scene: Scene
    mesh: object
    raycaster: object
    grid: GroundGrid
    roi: np.ndarray
    visibility: Visibility
    rho_min: float = defaults.RHO_MIN

    @classmethod
    def from_scene(cls, scene: Scene, rho_min: float = defaults.RHO_MIN, mesh=None,
                   budget: int | None = None) -> "Site":
        """Load the mesh (unless given), build the raycaster, the grid and the ROI, check the mounts.

        Raises
        ------
        BudgetError
            Before anything large is built, when the site would not fit in ``budget`` bytes
            (default :func:`ptz3d.budget.memory_budget`), or its cameras or rays pass their limits.
        SceneError
            A camera inside a building or under the ground of the mesh.
        MeshError
            A mesh file that cannot be used.
        """
        check_budget(scene, 0, budget, rho_min=rho_min)
        mesh = scene_mesh(scene) if mesh is None else mesh
        faces = len(mesh.faces) if mesh is not None else 0
        if faces:  # the triangles are known only now
            check_budget(scene, faces, budget, rho_min=rho_min)
        raycaster = raycasting_scene(mesh) if faces else None
        grid = make_grid(scene, mesh, raycaster)
        check_mounts(scene.cameras, grid, scene.source)
        return cls(scene, mesh, raycaster, grid, roi_mask(scene, grid), Visibility(grid, raycaster, rho_min), rho_min)

    @property
    def cameras(self) -> tuple[PTZCamera, ...]:
        """The cameras as the scene file installs them."""
        return self.scene.cameras

    def at_density(self, rho: float) -> "Site":
        """The same place with the coverage model at ``rho`` px/m (``self`` when that is its own).

        Shares the scene, mesh, raycaster and grid. Above the site's
        ``rho_min`` its line-of-sight cache serves too (it reaches farther);
        below, a new one reaches out to ``rho``'s range. Made once per density
        and kept as long as this site lives, so the caches keyed by site
        (reachable samples) are found again.
        """
        rho = float(rho)
        if rho == self.rho_min:
            return self
        found = self._at_density.get(rho)
        if found is None:
            vis = self.visibility if rho > self.rho_min else Visibility(self.grid, self.raycaster, rho)
            found = dataclasses.replace(self, visibility=vis, rho_min=rho)
            self._at_density[rho] = found
        return found

    @functools.cached_property
    def _at_density(self) -> dict[float, "Site"]:
        return {}

    def at_interval(self, interval: float, cameras: Sequence[PTZCamera] = ()) -> "Site":
        """The same place sampled every ``interval`` metres, with ``cameras`` installed; mesh and raycaster shared.

        A plan chooses on a coarser grid than the scene's (:mod:`ptz3d.placement`).
        ``cameras`` stand where this site's own grid allows (checked there): a
        coarser grid's cells are wider, and one beside a facade may count as the
        building, so they are not checked again. Not for a heightmap or an ROI
        mask (their rasters are at the scene's step).
        """
        if self.scene.heightmap is not None or self.scene.roi_mask is not None:
            raise ValueError("a heightmap or ROI-mask scene is sampled at its rasters' step only")
        scene = dataclasses.replace(self.scene, interval=float(interval), cameras=tuple(cameras))
        faces = len(self.mesh.faces) if self.mesh is not None else 0
        check_budget(scene, faces, rho_min=self.rho_min)
        grid = make_grid(scene, self.mesh, self.raycaster)
        return dataclasses.replace(self, scene=scene, grid=grid, roi=roi_mask(scene, grid),
                                   visibility=Visibility(grid, self.raycaster, self.rho_min))

    @functools.cached_property
    def roi_samples(self) -> np.ndarray:
        """(N,) bool, the samples inside the region of interest."""
        return self.roi[self.grid.ground]
