"""Pedestrian boxes from rendered instance images: the box source that counts occlusion.

:func:`ptz3d.pedestrians.analytic_boxes` projects each body's corners and
ignores what stands in front of it. Here every camera's instance image is
rendered (:func:`ptz3d.render.views.render_instances`: each pedestrian's body
its own flat colour, depth-tested against the ground, the buildings and the
other pedestrians) and each pedestrian's box is the bounding box of the pixels
where it is the nearest surface.

Box convention (the same as the analytic source): ``(u, v, w, h)`` in the
continuous image frame, ``(u, v)`` the top-left corner. Pixel ``(i, j)``
(column i, row j) covers ``[i, i + 1] x [j, j + 1]``, so pixels of columns
``i0 .. i1`` give ``u = i0, w = i1 + 1 - i0``. The rasteriser fills a pixel
when its centre lies inside the projected body, so on an unoccluded body each
side of the render box lies within half a pixel of the analytic one (plus the
rasteriser's own rounding).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Sequence

import numpy as np
import trimesh

from ptz3d.camera import PTZCamera
from ptz3d.render.views import Backend, BodyKind, render_instances
from ptz3d.scene import Pedestrian, Scene

if TYPE_CHECKING:
    from ptz3d.grid import GroundGrid


def instance_boxes(instances: np.ndarray, n: int, min_pixels: int = 1) -> np.ndarray:
    """Each instance's pixel bounding box in one instance image: ``(n, 4)`` float ``(u, v, w, h)``.

    Parameters
    ----------
    instances : (height, width) int
        ``k + 1`` where instance ``k`` is seen, 0 elsewhere (values above
        ``n`` are ignored).
    n : int
        Number of instances.
    min_pixels : int
        An instance seen on fewer pixels gets no box.

    Returns
    -------
    (n, 4) float
        Pixels of columns ``i0..i1`` and rows ``j0..j1`` give
        ``(i0, j0, i1 + 1 - i0, j1 + 1 - j0)``; NaN rows for instances with
        fewer than ``min_pixels`` pixels (or none).
    """
    instances = np.asarray(instances)
    if instances.ndim != 2:
        raise ValueError(f"instances must be a (height, width) image, got shape {instances.shape}")
    width = instances.shape[1]
    flat = np.flatnonzero(instances)
    ids = instances.ravel()[flat].astype(np.int64)
    keep = ids <= n
    flat, ids = flat[keep], ids[keep] - 1
    rows, cols = np.divmod(flat, width)
    count = np.bincount(ids, minlength=n)
    # Per-instance extremes by unbuffered reductions over the pedestrian pixels only.
    big = np.iinfo(np.int64).max
    u0, v0 = np.full(n, big), np.full(n, big)
    u1, v1 = np.full(n, -1), np.full(n, -1)
    np.minimum.at(u0, ids, cols)
    np.minimum.at(v0, ids, rows)
    np.maximum.at(u1, ids, cols)
    np.maximum.at(v1, ids, rows)
    out = np.full((n, 4), np.nan)
    ok = count >= max(int(min_pixels), 1)
    out[ok] = np.column_stack([u0, v0, u1 + 1 - u0, v1 + 1 - v0])[ok]
    return out


def render_boxes(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None,
                 pedestrians: Sequence[Pedestrian] | None = None, backend: Backend = "egl",
                 min_pixels: int = 1, fallback: bool = True, grid: "GroundGrid | None" = None,
                 time: float = 0.0, bodies: BodyKind = "humanoid") -> np.ndarray:
    """Every pedestrian's visible box in every camera, occlusion included: ``(n_cam, n_ped, 4)``.

    Parameters
    ----------
    scene : Scene
        The ground and buildings (and, by default, the pedestrians).
    cameras : sequence of PTZCamera
        With the pan, tilt and zoom to render.
    mesh : trimesh.Trimesh or None
        The scene's occluders (:func:`ptz3d.site.scene_mesh`).
    pedestrians : sequence of Pedestrian, optional
        Where the pedestrians are, for example :func:`ptz3d.pedestrians.pedestrians_at`
        at time t; default the scene's. Each stands on the terrain under it
        (:func:`ptz3d.render.views.pedestrian_ground`).
    backend, fallback
        OpenGL platform, see :func:`ptz3d.render.render_views`.
    min_pixels : int
        A pedestrian seen on fewer pixels gets no box.
    grid : GroundGrid, optional
        The scene's grid (a Site's); made when the scene has terrain and none is given.
    time : float
        Seconds: the walkers' gait phase (:func:`ptz3d.render.body.gait_phase`).
    bodies : "humanoid" or "box"
        What the pedestrians are drawn as (see :func:`ptz3d.render.render_views`).

    Returns
    -------
    (n_cam, n_ped, 4) float
        ``(u, v, w, h)`` pixels, (u, v) the top-left corner, NaN where the
        pedestrian has fewer than ``min_pixels`` visible pixels.
    """
    if pedestrians is not None:
        scene = dataclasses.replace(scene, pedestrians=tuple(pedestrians))
    n = len(scene.pedestrians)
    out = np.full((len(cameras), n, 4), np.nan)
    if not n or not len(cameras):
        return out
    for i, inst in enumerate(render_instances(scene, cameras, mesh, backend=backend, fallback=fallback, grid=grid,
                                              time=time, bodies=bodies)):
        out[i] = instance_boxes(inst, n, min_pixels)
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class RenderBoxSource:
    """A :class:`ptz3d.pedestrians.BoxSource` that renders the scene: boxes with occlusion.

    Attributes
    ----------
    scene : Scene
        Its ground and buildings; its pedestrians are replaced by each call's.
    mesh : trimesh.Trimesh or None
        The scene's occluders (:func:`ptz3d.site.scene_mesh`).
    backend : "egl" or "osmesa"
    min_pixels : int
        See :func:`render_boxes`.
    bodies : "humanoid" or "box"
        What the pedestrians are drawn as, see :func:`render_boxes`.
    grid : GroundGrid, optional
        The scene's grid (a Site's): on a scene with terrain, without it every
        call would build the grid again to place the bodies.
    """

    scene: Scene
    mesh: trimesh.Trimesh | None
    backend: Backend = "egl"
    min_pixels: int = 1
    bodies: BodyKind = "humanoid"
    grid: "GroundGrid | None" = None

    def __call__(self, cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian],
                 ground_z: float | np.ndarray = 0.0, time: float = 0.0) -> np.ndarray:
        """``(n_cam, n_ped, 4)`` boxes at ``time`` seconds (the walkers' gait), see :func:`render_boxes`.

        ``ground_z`` is ignored: the bodies stand on the scene's own terrain.
        """
        return render_boxes(self.scene, cameras, self.mesh, pedestrians, backend=self.backend,
                            min_pixels=self.min_pixels, bodies=self.bodies, time=time, grid=self.grid)
