"""Camera views rendered with pyrender: colour and depth per camera."""

from __future__ import annotations

import os
import sys
from typing import Literal, NamedTuple, Sequence

import numpy as np
import trimesh

from ptz3d.camera import PTZCamera
from ptz3d.scene import Scene

Backend = Literal["egl", "osmesa"]
BACKENDS: tuple[Backend, ...] = ("egl", "osmesa")

GROUND_COLOUR = (150, 150, 140, 255)
BUILDING_COLOUR = (170, 120, 95, 255)
SKY_COLOUR = (200, 220, 240)


class RenderError(RuntimeError):
    """No offscreen OpenGL platform works on this machine; the text says what was tried."""


class View(NamedTuple):
    """One camera's rendering.

    camera : str
        The camera's name.
    color : (height, width, 3) uint8
    depth : (height, width) float32 or None
        Metres along the optical axis; NaN where nothing was hit.
    segmentation : (height, width) uint8 or None
        :data:`LABELS` per pixel (0 where nothing was hit).
    backend : str
        The OpenGL platform that rendered it.
    """

    camera: str
    color: np.ndarray
    depth: np.ndarray | None
    segmentation: np.ndarray | None
    backend: str


def _import_pyrender(backend: Backend):
    """Import pyrender on ``backend``; pyrender binds its platform on first import."""
    current = os.environ.get("PYOPENGL_PLATFORM")
    if current is not None and current != backend and "pyrender" in sys.modules:
        raise RenderError(f"pyrender is already bound to {current!r} in this process; render with backend={current!r}")
    os.environ["PYOPENGL_PLATFORM"] = backend
    import pyrender

    return pyrender


# Labels of the segmentation image (uint8): 0 is nothing (sky).
LABELS = {"ground": 1, "building": 2, "pedestrian": 3}
PEDESTRIAN_COLOUR = (40, 90, 200, 255)


def _coloured(m: trimesh.Trimesh, colour) -> trimesh.Trimesh:
    m = m.copy()
    if not isinstance(m.visual, trimesh.visual.ColorVisuals) or m.visual.kind is None:
        m.visual = trimesh.visual.ColorVisuals(m, face_colors=colour)
    return m


def labelled_parts(scene: Scene, mesh: trimesh.Trimesh | None) -> dict[str, trimesh.Trimesh]:
    """What is drawn, split by segmentation label: ground, buildings, pedestrian proxies.

    A flat scene gets the ROI's ground at z = 0. A mesh's faces are split by
    the scene's terrain (:func:`ptz3d.grid.make_grid`): a face whose centroid
    stands more than the obstacle height above the terrain under it is a
    building. Pedestrians are upright boxes (width x width x height) turned to
    their heading.
    """
    from ptz3d import defaults

    parts: dict[str, list[trimesh.Trimesh]] = {"ground": [], "building": [], "pedestrian": []}
    if mesh is not None:
        if scene.mesh is None:
            parts["building"].append(_coloured(mesh, BUILDING_COLOUR))
        else:
            from ptz3d.grid import make_grid

            grid = make_grid(scene, mesh)
            centroids = mesh.triangles_center
            c = np.clip(np.floor(centroids[:, 0] / grid.interval).astype(int), 0, len(grid.xs) - 1)
            r = np.clip(np.floor(centroids[:, 1] / grid.interval).astype(int), 0, len(grid.ys) - 1)
            tall = centroids[:, 2] > grid.height[r, c] + defaults.OBSTACLE_HEIGHT
            coloured = _coloured(mesh, BUILDING_COLOUR)
            for label, faces in (("building", np.flatnonzero(tall)), ("ground", np.flatnonzero(~tall))):
                if len(faces):
                    parts[label].append(coloured.submesh([faces], append=True))
    if scene.mesh is None:
        sx, sy = scene.size
        ground = trimesh.Trimesh(vertices=[[0, 0, 0], [sx, 0, 0], [sx, sy, 0], [0, sy, 0]], faces=[[0, 1, 2], [0, 2, 3]])
        parts["ground"].append(_coloured(ground, GROUND_COLOUR))
    for p in scene.pedestrians:
        body = trimesh.creation.box(extents=(p.width, p.width, p.height))
        turn = trimesh.transformations.rotation_matrix(np.radians(p.heading), (0, 0, 1))
        body.apply_transform(trimesh.transformations.translation_matrix((*p.position, p.height / 2)) @ turn)
        parts["pedestrian"].append(_coloured(body, PEDESTRIAN_COLOUR))
    return {k: trimesh.util.concatenate(v) if len(v) > 1 else v[0] for k, v in parts.items() if v}


def render_mesh(scene: Scene, mesh: trimesh.Trimesh | None) -> trimesh.Trimesh:
    """Everything drawn, as one mesh (see :func:`labelled_parts`)."""
    return trimesh.util.concatenate(list(labelled_parts(scene, mesh).values()))


def render_views(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None,
                 backend: Backend = "egl", depth: bool = False, segmentation: bool = False,
                 fallback: bool = True) -> list[View]:
    """Render every camera's view.

    Parameters
    ----------
    scene : Scene
    cameras : sequence of PTZCamera
        With the pan, tilt and zoom to render.
    mesh : trimesh.Trimesh or None
        The scene's occluders (:func:`ptz3d.mesh.scene_mesh`).
    backend : "egl" or "osmesa"
        OpenGL platform to try first.
    depth : bool
        Also return the depth maps.
    segmentation : bool
        Also return the label images (ground, building, pedestrian).
    fallback : bool
        Try the other platform when ``backend`` does not work.

    Raises
    ------
    RenderError
        When no platform can render.
    """
    return _with_fallback(lambda b: _render(scene, cameras, mesh, b, depth, segmentation), backend, fallback)


def _with_fallback(draw, backend: Backend, fallback: bool):
    """Call ``draw(backend)`` on ``backend``, then on the other platform if that fails."""
    tried = [backend] + ([b for b in BACKENDS if b != backend] if fallback else [])
    errors = []
    for b in tried:
        try:
            return draw(b)
        except RenderError:
            raise
        except Exception as err:  # the platform's own errors vary by driver
            errors.append(f"{b}: {type(err).__name__}: {err}".splitlines()[0])
            if "pyrender" in sys.modules:
                break  # bound to a failing platform: the other cannot be tried in this process
    raise RenderError("no offscreen OpenGL platform works (" + "; ".join(errors)
                      + "); install Mesa's EGL (libegl1) or OSMesa (libosmesa6)")


def _world(pyrender, scene: Scene, mesh: trimesh.Trimesh | None):
    """The pyrender scene (parts, ambient light and a sun) and each part's segmentation colour."""
    world = pyrender.Scene(ambient_light=np.full(3, 0.45), bg_color=np.array([*SKY_COLOUR, 255]) / 255.0)
    seg_colours = {}
    for label, part in labelled_parts(scene, mesh).items():
        node = world.add(pyrender.Mesh.from_trimesh(part, smooth=False))
        seg_colours[node] = np.full(3, LABELS[label], dtype=np.uint8)
    sun = np.eye(4)
    sun[:3, :3] = trimesh.transformations.euler_matrix(np.radians(-50), np.radians(25), 0)[:3, :3]
    world.add(pyrender.DirectionalLight(intensity=3.0), pose=sun)
    return world, seg_colours


def _far_plane(cam: PTZCamera, mesh: trimesh.Trimesh | None) -> float:
    """A far clipping distance that cuts off neither the camera's range nor any of the mesh."""
    far = cam.range(zoom=cam.zoom_range[1]) * 1.5
    if mesh is not None:
        corners = trimesh.bounds.corners(mesh.bounds)
        far = max(far, float(np.linalg.norm(corners - cam.center, axis=1).max()) + 1.0)
    return far


def _render(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None, backend: Backend,
            with_depth: bool, with_segmentation: bool) -> list[View]:
    pyrender = _import_pyrender(backend)
    world, seg_colours = _world(pyrender, scene, mesh)
    views = []
    renderers: dict[tuple[int, int], object] = {}
    try:
        for cam in cameras:
            w, h = cam.resolution
            if (w, h) not in renderers:
                renderers[w, h] = pyrender.OffscreenRenderer(w, h)
            f = cam.focal_px
            far = _far_plane(cam, mesh)
            node = world.add(pyrender.IntrinsicsCamera(fx=f, fy=f, cx=w / 2, cy=h / 2, znear=0.05, zfar=far), pose=cam.pose)
            color, depth = renderers[w, h].render(world)
            seg = None
            if with_segmentation:
                labels, _ = renderers[w, h].render(world, flags=pyrender.RenderFlags.SEG, seg_node_map=seg_colours)
                seg = np.ascontiguousarray(labels[..., 0])
            world.remove_node(node)
            d = None
            if with_depth:
                d = depth.astype(np.float32)
                d[d <= 0] = np.nan
            views.append(View(cam.name, np.ascontiguousarray(color[..., :3]), d, seg, backend))
    finally:
        for r in renderers.values():
            r.delete()
    return views


class Overview(NamedTuple):
    """A top-down orthographic render of the whole scene.

    color : (height, width, 3) uint8
        North up, east right.
    extent : (x0, x1, y0, y1)
        World metres covered by the image (matplotlib ``imshow`` order).
    backend : str
    """

    color: np.ndarray
    extent: tuple[float, float, float, float]
    backend: str


def render_overview(scene: Scene, mesh: trimesh.Trimesh | None, pixels_per_metre: float = 10.0,
                    max_pixels: int = 2000, backend: Backend = "egl", fallback: bool = True) -> Overview:
    """Render the scene from straight above with an orthographic camera over the ROI.

    The image covers the ROI exactly, at ``pixels_per_metre`` unless its longer
    side would exceed ``max_pixels``.
    """
    sx, sy = scene.size
    scale = min(pixels_per_metre, max_pixels / max(sx, sy))
    w, h = max(int(round(sx * scale)), 1), max(int(round(sy * scale)), 1)

    def draw(b: Backend) -> Overview:
        pyrender = _import_pyrender(b)
        world, _ = _world(pyrender, scene, mesh)
        # pyrender's Scene.bounds uses np.infty, gone in NumPy 2: take the mesh's own.
        bottom, top = (float(mesh.bounds[0, 2]), float(mesh.bounds[1, 2])) if mesh is not None else (0.0, 0.0)
        top = max(top, max((p.height for p in scene.pedestrians), default=0.0))
        # OpenGL cameras look along their -z: the identity rotation looks down, x east, y north.
        pose = np.eye(4)
        pose[:3, 3] = (sx / 2, sy / 2, top + 10.0)
        world.add(pyrender.OrthographicCamera(xmag=sx / 2, ymag=sy / 2, znear=0.1,
                                              zfar=top - bottom + 20.0), pose=pose)
        renderer = pyrender.OffscreenRenderer(w, h)
        try:
            color, _ = renderer.render(world)
        finally:
            renderer.delete()
        return Overview(np.ascontiguousarray(color[..., :3]), (0.0, float(sx), 0.0, float(sy)), b)

    return _with_fallback(draw, backend, fallback)


# Cube-map faces of a rendered panorama: a little wider than 90 degrees so
# that neighbouring faces overlap and the stitch can feather across the seams.
CUBE_FACE_HFOV = np.radians(100.0)


class Panorama(NamedTuple):
    """An equirectangular panorama rendered from a camera's position.

    color : (width / 2, width, 3) uint8
        360 x 180 degrees, conventions of :mod:`ptz3d.render.panorama`.
    yaw_offset : float
        Radians, the world pan of the centre column (the camera's ``pano_yaw_offset``).
    backend : str
    """

    color: np.ndarray
    yaw_offset: float
    backend: str


def cube_faces(camera: PTZCamera, width: int) -> list[PTZCamera]:
    """Six square views from ``camera``'s centre covering the sphere, for a panorama ``width`` wide.

    Four look at the horizon every 90 degrees from the panorama's centre
    column, two straight up and down. Their focal length matches the
    panorama's pixels at the horizon, ``width / (2 pi)`` pixels per radian.
    """
    import dataclasses

    f = width / (2.0 * np.pi)
    n = int(np.ceil(2.0 * f * np.tan(CUBE_FACE_HFOV / 2)))
    hfov = 2.0 * float(np.arctan(n / (2.0 * f)))
    yaw = camera.pano_yaw_offset
    angles = [(yaw + k * np.pi / 2, 0.0) for k in range(4)] + [(yaw, -np.pi / 2), (yaw, np.pi / 2)]
    return [dataclasses.replace(camera, name=f"{camera.name}-face{k}", pan=float(pan % (2 * np.pi)), tilt=tilt,
                                zoom=1.0, zoom_range=(1.0, 1.0), hfov=hfov, resolution=(n, n),
                                tilt_range=(-np.pi / 2, np.pi / 2))
            for k, (pan, tilt) in enumerate(angles)]


def render_panorama(scene: Scene, camera: PTZCamera, mesh: trimesh.Trimesh | None, width: int = 4096,
                    backend: Backend = "egl", fallback: bool = True) -> Panorama:
    """Render the equirectangular panorama seen from ``camera``'s centre.

    Six cube-map faces (:func:`cube_faces`) rendered with pyrender, remapped
    and blended onto the sphere by :func:`ptz3d.render.panorama.stitch`.
    ``width`` must be even; the height is ``width / 2``.
    """
    from ptz3d.render.panorama import pinhole_of, stitch

    if width < 8 or width % 2:
        raise ValueError(f"panorama width {width} must be an even number of pixels >= 8")
    faces = cube_faces(camera, width)
    views = render_views(scene, faces, mesh, backend=backend, fallback=fallback)
    color, _ = stitch([v.color for v in views], [pinhole_of(c) for c in faces], (width, width // 2),
                      yaw_offset=camera.pano_yaw_offset)
    return Panorama(color, camera.pano_yaw_offset, views[0].backend)
