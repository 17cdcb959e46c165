"""Camera views rendered with pyrender: colour, depth, labels and pedestrian instances per camera."""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, Literal, NamedTuple, Sequence

import numpy as np
import trimesh

from ptz3d.camera import PTZCamera
from ptz3d.render.body import humanoid_bodies
from ptz3d.errors import RenderError
from ptz3d.scene import Pedestrian, Scene

if TYPE_CHECKING:
    from ptz3d.grid import GroundGrid

Backend = Literal["egl", "osmesa"]
BACKENDS: tuple[Backend, ...] = ("egl", "osmesa")
# What a pedestrian is drawn as: the humanoid figure (ptz3d.render.body), or its analytic box (for comparison).
BodyKind = Literal["humanoid", "box"]

# Class colours (RGBA) of a mesh without colours of its own, and of the flat ground and box buildings.
GROUND_COLOUR = (150, 150, 140, 255)   # grey: the terrain
WALL_COLOUR = (228, 200, 152, 255)     # warm beige: building faces that face sideways
ROOF_COLOUR = (140, 66, 46, 255)       # red-brown: building faces that face up
SKY_COLOUR = (200, 220, 240)
# A building face whose unit normal has an up component above this is a roof (slopes under about 45 degrees).
ROOF_NORMAL_Z = 0.7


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
    instances : (height, width) uint16 or None
        ``k + 1`` where pedestrian ``k`` (its index in ``scene.pedestrians``)
        is the nearest surface, 0 elsewhere.
    unoccluded : (n_ped,) int64 or None
        Pixels each pedestrian covers when drawn alone (no ground, buildings
        or other pedestrians in front of it), 0 for one with no pixel in
        ``instances`` (wholly hidden or outside the image). Visible pixels over
        these is its visible fraction.
    """

    camera: str
    color: np.ndarray
    depth: np.ndarray | None
    segmentation: np.ndarray | None
    backend: str
    instances: np.ndarray | None = None
    unoccluded: np.ndarray | None = None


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
# Pedestrian bodies are shaded smooth (vertex normals): no facet edges inside a limb for a detector to see.
PEDESTRIAN_SMOOTH = True
# RGB of each label in a colourised segmentation image (:func:`label_colours`): the class colours.
LABEL_PALETTE = np.array([SKY_COLOUR, GROUND_COLOUR[:3], WALL_COLOUR[:3], PEDESTRIAN_COLOUR[:3]], dtype=np.uint8)


def label_colours(labels: np.ndarray) -> np.ndarray:
    """``(h, w, 3)`` uint8: a segmentation image ``(h, w)`` of :data:`LABELS` in :data:`LABEL_PALETTE` colours.

    Sky (0) is the sky colour, ground grey, building beige, pedestrian blue;
    a value beyond the palette is black.
    """
    labels = np.asarray(labels)
    out = np.zeros((*labels.shape, 3), dtype=np.uint8)
    known = labels < len(LABEL_PALETTE)
    out[known] = LABEL_PALETTE[labels[known]]
    return out


def has_own_colours(mesh: trimesh.Trimesh) -> bool:
    """True when a mesh carries colours: vertex or face colours, or a texture, of more than one colour.

    A mesh without visuals, with one flat colour, or with a one-colour
    placeholder texture (a PLY with UVs and no image) is uncoloured and is drawn
    in the class colours (:func:`class_coloured`).
    """
    visual = mesh.visual
    if visual is None or visual.kind is None:
        return False
    try:
        if visual.kind == "texture":
            colours = visual.to_color().vertex_colors
        else:
            colours = visual.face_colors if visual.kind == "face" else visual.vertex_colors
    except Exception:  # a texture trimesh cannot sample: draw it in class colours
        return False
    rgb = np.asarray(colours).reshape(-1, np.shape(colours)[-1])[:, :3]
    return bool(len(rgb)) and bool((rgb != rgb[0]).any())


def class_coloured(mesh: trimesh.Trimesh, building: np.ndarray) -> trimesh.Trimesh:
    """A copy of ``mesh`` with class face colours: ground grey, walls beige, roofs red-brown.

    building : (m,) bool
        The faces that belong to a building (the rest are ground). A building
        face is a roof when its normal's up component exceeds
        :data:`ROOF_NORMAL_Z`, else a wall.
    """
    roof = building & (mesh.face_normals[:, 2] > ROOF_NORMAL_Z)
    colours = np.where(building[:, None], np.where(roof[:, None], ROOF_COLOUR, WALL_COLOUR), GROUND_COLOUR)
    m = mesh.copy()
    m.visual = trimesh.visual.ColorVisuals(m, face_colors=colours.astype(np.uint8))
    return m


def _face_subset(mesh: trimesh.Trimesh, faces: np.ndarray) -> trimesh.Trimesh:
    """The faces ``faces`` of a mesh, with their own face colours (trimesh's submesh would average them per vertex)."""
    part = mesh.submesh([faces], append=True)
    if mesh.visual.kind == "face":
        part.visual = trimesh.visual.ColorVisuals(part, face_colors=mesh.visual.face_colors[faces])
    return part


def _coloured(m: trimesh.Trimesh, colour) -> trimesh.Trimesh:
    m = m.copy()
    if not isinstance(m.visual, trimesh.visual.ColorVisuals) or m.visual.kind is None:
        m.visual = trimesh.visual.ColorVisuals(m, face_colors=colour)
    return m


def pedestrian_ground(scene: Scene, mesh: trimesh.Trimesh | None, pedestrians: Sequence[Pedestrian] | None = None,
                      grid: "GroundGrid | None" = None) -> np.ndarray:
    """(n,) float: the ground height (metres) that each pedestrian's body stands on.

    0 on a flat scene (the ground is z = 0). On a scene with its own terrain,
    the one rule :meth:`GroundGrid.ground_height` (the terrain of the cell that
    holds the position, the nearest edge cell off the grid), on ``grid``, the
    scene's grid (:func:`ptz3d.grid.make_grid`) unless given. The analytic
    boxes of :meth:`ptz3d.control.base.Problem.pedestrian_views` use the same
    rule, so the bodies drawn are the bodies boxed.

    Parameters
    ----------
    pedestrians : sequence of Pedestrian, optional
        Default: the scene's.
    grid : GroundGrid, optional
        The scene's grid, to avoid building it again.
    """
    peds = scene.pedestrians if pedestrians is None else pedestrians
    if not scene.has_terrain or not len(peds):
        return np.zeros(len(peds))
    if grid is None:
        from ptz3d.grid import make_grid

        grid = make_grid(scene, mesh)
    return grid.ground_height(np.array([p.position for p in peds], dtype=float))


def _body_faces() -> np.ndarray:
    """(12, 3) outward-wound triangles over the 8 corners of :func:`ptz3d.pedestrians.body_corners`.

    Corner k there is ``4 * forward + 2 * side + top`` (each 0 or 1), a
    right-handed (forward, side, up) frame, so the faces of trimesh's box
    (corners at +-1) carry over with the same winding.
    """
    template = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    k = (template.vertices > 0).astype(int) @ np.array([4, 2, 1])
    return k[template.faces]


_BODY_FACES = _body_faces()


def pedestrian_bodies(pedestrians: Sequence[Pedestrian], ground_z: float | np.ndarray = 0.0) -> list[trimesh.Trimesh]:
    """Each pedestrian's box proxy: a box mesh whose vertices are exactly its :func:`~ptz3d.pedestrians.body_corners`.

    Not what is rendered (:func:`~ptz3d.render.body.humanoid_bodies` is);
    kept to measure the detector on the box against the humanoid (tools/hog_bodies.py).

    ``ground_z`` is the ground height under each pedestrian (scalar or (n,)),
    see :func:`pedestrian_ground`.
    """
    from ptz3d.pedestrians import body_corners

    return [_coloured(trimesh.Trimesh(vertices=c, faces=_BODY_FACES, process=False), PEDESTRIAN_COLOUR)
            for c in body_corners(pedestrians, ground_z)]


def building_faces(scene: Scene, mesh: trimesh.Trimesh, grid: "GroundGrid | None" = None) -> np.ndarray:
    """(m,) bool: the mesh faces that belong to buildings (all of them on flat ground, where the mesh is the boxes),
    else those whose centre stands more than OBSTACLE_HEIGHT above the ground."""
    from ptz3d import defaults

    if not scene.has_terrain:
        return np.ones(len(mesh.faces), dtype=bool)  # box buildings on the flat ground
    if grid is None:
        from ptz3d.grid import make_grid

        grid = make_grid(scene, mesh)
    centroids = mesh.triangles_center
    return centroids[:, 2] > grid.ground_height(centroids[:, :2]) + defaults.OBSTACLE_HEIGHT


def shown_mesh(mesh: trimesh.Trimesh, building: np.ndarray) -> trimesh.Trimesh:
    """The mesh as ptz3d draws it: with its own colours or texture, or, uncoloured, in the class colours."""
    return mesh.copy() if has_own_colours(mesh) else class_coloured(mesh, building)


def _parts(scene: Scene, mesh: trimesh.Trimesh | None, grid: "GroundGrid | None" = None, time: float = 0.0,
           bodies: BodyKind = "humanoid") -> dict[str, list[trimesh.Trimesh]]:
    """The pieces of :func:`labelled_parts` before joining: one mesh per pedestrian, in scene order."""
    parts: dict[str, list[trimesh.Trimesh]] = {"ground": [], "building": [], "pedestrian": []}
    if mesh is not None:
        tall = building_faces(scene, mesh, grid)
        coloured = shown_mesh(mesh, tall)
        for label, faces in (("building", np.flatnonzero(tall)), ("ground", np.flatnonzero(~tall))):
            if len(faces) == len(mesh.faces):
                parts[label].append(coloured)
            elif len(faces):
                parts[label].append(_face_subset(coloured, faces))
    if not scene.has_terrain:
        sx, sy = scene.size
        ground = trimesh.Trimesh(vertices=[[0, 0, 0], [sx, 0, 0], [sx, sy, 0], [0, sy, 0]], faces=[[0, 1, 2], [0, 2, 3]])
        parts["ground"].append(_coloured(ground, GROUND_COLOUR))
    # Humanoid bodies, inside their analytic boxes (ptz3d.render.body): a detector can see them, a box it cannot.
    ground = pedestrian_ground(scene, mesh, grid=grid)
    if bodies == "box":
        parts["pedestrian"] = pedestrian_bodies(scene.pedestrians, ground)
    elif bodies == "humanoid":
        parts["pedestrian"] = humanoid_bodies(scene.pedestrians, ground, time=time)
    else:
        raise ValueError(f"bodies={bodies!r}: give 'humanoid' or 'box'")
    return parts


def labelled_parts(scene: Scene, mesh: trimesh.Trimesh | None, grid: "GroundGrid | None" = None,
                   time: float = 0.0) -> dict[str, trimesh.Trimesh]:
    """What is drawn, split by segmentation label: ground, buildings, pedestrian bodies.

    A flat scene gets the ROI's ground at z = 0. A mesh's faces are split by
    the scene's terrain (:func:`ptz3d.grid.make_grid`): a face whose centroid
    stands more than the obstacle height above the terrain under it is a
    building. Pedestrians are humanoid bodies (:mod:`ptz3d.render.body`) inside
    their analytic boxes (:func:`ptz3d.pedestrians.body_corners`: width x width
    x height, turned to their heading), standing on the terrain under them
    (:func:`pedestrian_ground`), walkers posed at ``time`` seconds
    (:func:`ptz3d.render.body.gait_phase`). ``grid`` is the
    scene's grid (a Site's), made here when not given.
    """
    return {k: trimesh.util.concatenate(v) if len(v) > 1 else v[0] for k, v in _parts(scene, mesh, grid, time).items() if v}


def render_mesh(scene: Scene, mesh: trimesh.Trimesh | None, grid: "GroundGrid | None" = None) -> trimesh.Trimesh:
    """Everything drawn, as one mesh (see :func:`labelled_parts`)."""
    return trimesh.util.concatenate(list(labelled_parts(scene, mesh, grid).values()))


def render_views(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None,
                 backend: Backend = "egl", depth: bool = False, segmentation: bool = False,
                 fallback: bool = True, instances: bool = False, grid: "GroundGrid | None" = None,
                 time: float = 0.0, unoccluded: bool = False, bodies: BodyKind = "humanoid") -> list[View]:
    """Render every camera's view.

    Parameters
    ----------
    scene : Scene
    cameras : sequence of PTZCamera
        With the pan, tilt and zoom to render.
    mesh : trimesh.Trimesh or None
        The scene's occluders (:func:`ptz3d.site.scene_mesh`).
    backend : "egl" or "osmesa"
        OpenGL platform to try first.
    depth : bool
        Also return the depth maps.
    segmentation : bool
        Also return the label images (ground, building, pedestrian).
    fallback : bool
        Try the other platform when ``backend`` does not work.
    instances : bool
        Also return the pedestrian instance images (one more flat pass per camera).
    grid : GroundGrid, optional
        The scene's grid (a Site's); on a scene with terrain it splits ground
        from buildings and places the pedestrians, and is made here when not given.
    time : float
        Seconds: the walkers' gait phase (:func:`ptz3d.render.body.gait_phase`);
        the pedestrians' positions are the scene's (move them with
        :func:`ptz3d.pedestrians.pedestrians_at`).
    unoccluded : bool
        Also count each visible pedestrian's pixels drawn alone
        (:attr:`View.unoccluded`; implies ``instances``; one more flat pass
        per visible pedestrian).
    bodies : "humanoid" or "box"
        The pedestrians' figures (:mod:`ptz3d.render.body`), or their analytic box proxies.

    Raises
    ------
    RenderError
        When no platform can render.
    """
    return _with_fallback(lambda b: _render(scene, cameras, mesh, b, depth, segmentation, instances or unoccluded,
                                            grid=grid, time=time, with_unoccluded=unoccluded, bodies=bodies),
                          backend, fallback)


def render_instances(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None,
                     backend: Backend = "egl", fallback: bool = True, grid: "GroundGrid | None" = None,
                     time: float = 0.0, bodies: BodyKind = "humanoid") -> list[np.ndarray]:
    """Only the instance images of :func:`render_views`: ``(height, width)`` uint16 per camera.

    One flat pass per camera and no shaded colour pass, for box extraction
    (:mod:`ptz3d.render.boxes`) where the colour is not looked at. ``time``
    and ``bodies`` as in :func:`render_views`.
    """
    views = _with_fallback(lambda b: _render(scene, cameras, mesh, b, False, False, True, with_color=False, grid=grid,
                                             time=time, bodies=bodies),
                           backend, fallback)
    return [v.instances for v in views]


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


def instance_colour(k: np.ndarray) -> np.ndarray:
    """SEG colour ``(..., 3)`` uint8 of pedestrian ``k``: ``k + 1`` in red (low byte) and green (high byte)."""
    k = np.asarray(k) + 1
    return np.stack([k & 0xFF, k >> 8, np.zeros_like(k)], axis=-1).astype(np.uint8)


def decode_instances(seg: np.ndarray) -> np.ndarray:
    """``(h, w)`` uint16 instance image from a SEG pass ``(h, w, 3)`` of :func:`instance_colour`."""
    return seg[..., 0].astype(np.uint16) | (seg[..., 1].astype(np.uint16) << 8)


MAX_INSTANCES = 0xFFFF - 1  # k + 1 must fit the uint16 instance image


def _world(pyrender, scene: Scene, mesh: trimesh.Trimesh | None, grid: "GroundGrid | None" = None,
           time: float = 0.0, bodies: BodyKind = "humanoid"):
    """The pyrender scene (parts, ambient light and a sun) and two SEG colour maps.

    Returns ``(world, labels, instances)``: each node's :data:`LABELS` colour,
    and each node's instance colour (0 for ground and buildings, which must
    still be drawn in that pass so that they occlude). Every pedestrian is
    its own node so that the instance pass can tell them apart.
    """
    world = pyrender.Scene(ambient_light=np.full(3, 0.45), bg_color=np.array([*SKY_COLOUR, 255]) / 255.0)
    seg_colours, instance_colours = {}, {}
    parts = _parts(scene, mesh, grid, time, bodies)
    if len(parts["pedestrian"]) > MAX_INSTANCES:
        raise ValueError(f"{len(parts['pedestrian'])} pedestrians: instance images hold at most {MAX_INSTANCES}")
    for label in ("ground", "building"):
        if parts[label]:
            part = trimesh.util.concatenate(parts[label]) if len(parts[label]) > 1 else parts[label][0]
            node = world.add(pyrender.Mesh.from_trimesh(part, smooth=False))
            seg_colours[node] = np.full(3, LABELS[label], dtype=np.uint8)
            instance_colours[node] = np.zeros(3, dtype=np.uint8)
    for k, body in enumerate(parts["pedestrian"]):
        smooth = PEDESTRIAN_SMOOTH and body.visual.kind == "vertex"   # a box proxy has face colours: flat
        node = world.add(pyrender.Mesh.from_trimesh(body, smooth=smooth))
        seg_colours[node] = np.full(3, LABELS["pedestrian"], dtype=np.uint8)
        instance_colours[node] = instance_colour(k)
    sun = np.eye(4)
    sun[:3, :3] = trimesh.transformations.euler_matrix(np.radians(-50), np.radians(25), 0)[:3, :3]
    world.add(pyrender.DirectionalLight(intensity=3.0), pose=sun)
    return world, seg_colours, instance_colours


def _far_plane(cam: PTZCamera, mesh: trimesh.Trimesh | None) -> float:
    """A far clipping distance that cuts off neither the camera's range nor any of the mesh."""
    far = cam.range(zoom=cam.zoom_range[1]) * 1.5
    if mesh is not None:
        corners = trimesh.bounds.corners(mesh.bounds)
        far = max(far, float(np.linalg.norm(corners - cam.center, axis=1).max()) + 1.0)
    return far


def _render(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None, backend: Backend,
            with_depth: bool, with_segmentation: bool, with_instances: bool = False,
            with_color: bool = True, grid: "GroundGrid | None" = None, time: float = 0.0,
            with_unoccluded: bool = False, bodies: BodyKind = "humanoid") -> list[View]:
    """The views; without ``with_color`` (internal, for :func:`render_instances`) color is None."""
    pyrender = _import_pyrender(backend)
    world, seg_colours, instance_colours = _world(pyrender, scene, mesh, grid, time, bodies)
    body_nodes = [n for n, c in instance_colours.items() if c.any()]   # pedestrian k's node at index k
    views = []
    if not len(cameras):
        return views
    # One renderer resized per camera: the world's meshes live in the GL context
    # that first drew them, so a second renderer (context) could not draw them.
    renderer = pyrender.OffscreenRenderer(*cameras[0].resolution)
    try:
        for cam in cameras:
            w, h = cam.resolution
            renderer.viewport_width, renderer.viewport_height = w, h
            f = cam.focal_px
            far = _far_plane(cam, mesh)
            node = world.add(pyrender.IntrinsicsCamera(fx=f, fy=f, cx=w / 2, cy=h / 2, znear=0.05, zfar=far), pose=cam.pose)
            color = depth = None
            if with_color or with_depth:
                color, depth = renderer.render(world)
            seg = inst = None
            if with_segmentation:
                labels, _ = renderer.render(world, flags=pyrender.RenderFlags.SEG, seg_node_map=seg_colours)
                seg = np.ascontiguousarray(labels[..., 0])
            if with_instances:
                # SEG passes draw flat colours without multisampling: exact per pixel, depth-tested.
                ids, _ = renderer.render(world, flags=pyrender.RenderFlags.SEG, seg_node_map=instance_colours)
                inst = decode_instances(ids)
            alone = None
            if with_unoccluded:
                # A SEG pass draws only the nodes in its map: one pedestrian alone, nothing in front of it.
                alone = np.zeros(len(body_nodes), dtype=np.int64)
                for k in np.unique(inst[inst > 0]).astype(np.int64) - 1:
                    ids, _ = renderer.render(world, flags=pyrender.RenderFlags.SEG,
                                             seg_node_map={body_nodes[k]: instance_colour(k)})
                    alone[k] = np.count_nonzero(ids[..., :2].any(axis=-1))
            world.remove_node(node)
            d = None
            if with_depth:
                d = depth.astype(np.float32)
                d[d <= 0] = np.nan
            rgb = np.ascontiguousarray(color[..., :3]) if with_color else None
            views.append(View(cam.name, rgb, d, seg, backend, inst, alone))
    finally:
        renderer.delete()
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
                    max_pixels: int = 2000, backend: Backend = "egl", fallback: bool = True,
                    grid: "GroundGrid | None" = None) -> Overview:
    """Render the scene from straight above with an orthographic camera over the ROI.

    The image covers the ROI exactly, at ``pixels_per_metre`` unless its longer
    side would exceed ``max_pixels``.
    """
    sx, sy = scene.size
    scale = min(pixels_per_metre, max_pixels / max(sx, sy))
    w, h = max(int(round(sx * scale)), 1), max(int(round(sy * scale)), 1)

    def draw(b: Backend) -> Overview:
        pyrender = _import_pyrender(b)
        world, _, _ = _world(pyrender, scene, mesh, grid)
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
                    backend: Backend = "egl", fallback: bool = True, grid: "GroundGrid | None" = None) -> Panorama:
    """Render the equirectangular panorama seen from ``camera``'s centre.

    Six cube-map faces (:func:`cube_faces`) rendered with pyrender, remapped
    and blended onto the sphere by :func:`ptz3d.render.panorama.stitch`.
    ``width`` must be even; the height is ``width / 2``.
    """
    from ptz3d.render.panorama import pinhole_of, stitch

    if width < 8 or width % 2:
        raise ValueError(f"panorama width {width} must be an even number of pixels >= 8")
    faces = cube_faces(camera, width)
    views = render_views(scene, faces, mesh, backend=backend, fallback=fallback, grid=grid)
    color, _ = stitch([v.color for v in views], [pinhole_of(c) for c in faces], (width, width // 2),
                      yaw_offset=camera.pano_yaw_offset)
    return Panorama(color, camera.pano_yaw_offset, views[0].backend)
