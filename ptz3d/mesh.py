"""Scene geometry as triangle meshes (trimesh): box buildings, mesh files, heightmaps.

The result is in the scene's world frame (metres, z up, ground at z = 0): a
mesh file is scaled by ``units``, turned z-up when it is y-up (glTF), and
shifted so that its point ``origin`` (metres) lands on the scene origin.

A mesh file may come from someone else. The files it refers to (glTF buffers
and images, OBJ materials and textures) are read only from the mesh file's
folder or below it (:class:`ContainedResolver`); a URL resource (``http:``,
``file:``...) is an error naming it (``data:`` base64 URIs are embedded, and
fine). Vertices that are not finite are an error, not dropped. A mesh whose
size looks like the wrong units (:func:`units_hint`, the rule of
:data:`ptz3d.defaults.MESH_MAX_HEIGHT`) gets a units hint in the messages it causes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple
from urllib.parse import unquote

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
# The formats a scene's mesh may have (what trimesh reads), as error messages list them.
READABLE = "glb, gltf, obj, ply, stl, off"

# y-up to z-up: x stays, y becomes z, z becomes -y (a +90 degree turn about x).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def box_mesh(building: Building) -> trimesh.Trimesh:
    """The closed box of a building, standing on z = 0."""
    lx, ly, lz = building.size
    x0, y0 = building.corner
    return trimesh.creation.box(extents=(lx, ly, lz), transform=trimesh.transformations.translation_matrix((x0 + lx / 2, y0 + ly / 2, lz / 2)))


def units_hint(too_big: float, units: float | None = None) -> str:
    """The ``"; is the mesh in centimetres? ..."`` hint of a message, or ``""``.

    ``too_big`` is a measured size over its plausible limit (an obstacle's
    height over :data:`~ptz3d.defaults.MESH_MAX_HEIGHT`, or a horizontal extent
    over :data:`~ptz3d.defaults.MESH_ROI_RATIO` times the ROI's side): above 1
    the units look wrong; up to 10 times over suggests centimetres, beyond
    millimetres. ``units`` is the scene's current value, when known.
    """
    if not too_big > 1.0:
        return ""
    name, factor = ("centimetres", 0.01) if too_big <= 10.0 else ("millimetres", 0.001)
    return f"; is the mesh in {name}? set scene.units = {(units if units is not None else 1.0) * factor:g}"


# A URI scheme ("http:", "file:", "s3:"...); two letters at least, so "C:" stays a (Windows) path.
_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]+:")


class ContainedResolver(trimesh.resolvers.FilePathResolver):
    """trimesh's file resolver, held to the mesh file's folder.

    trimesh's own resolver falls back to a resource's bare file name (so a
    buffer ``http://x/a.bin`` silently reads a local ``a.bin``) and its error
    advises a Python argument. This one reads a resource only by its path
    relative to the mesh (percent-decoded as glTF URIs are), refuses URLs and
    paths that leave the folder (symlinks resolved), and records each refusal
    in ``refused``: trimesh catches some loader errors (a missing texture), and
    :func:`load_mesh` raises the first refusal whatever trimesh did with it.
    """

    def __init__(self, source: str | Path, root: Path | None = None, refused: list[MeshError] | None = None,
                 read: list[Path] | None = None):
        super().__init__(str(source))
        self.root = Path(self.parent).resolve() if root is None else root
        self.refused = [] if refused is None else refused
        self.read = [] if read is None else read  # every resource file read, resolved
        self.missing: list[str] = []

    def namespaced(self, namespace: str) -> "ContainedResolver":
        return ContainedResolver(Path(self.parent) / namespace / "_", self.root, self.refused, self.read)

    def _refuse(self, message: str) -> MeshError:
        err = MeshError(message)
        self.refused.append(err)
        return err

    def get(self, name: str) -> bytes:
        raw = name.strip()
        if _URL.match(raw):
            raise self._refuse(f"{self.file_name}: resource {raw[:200]!r} is a URL; ptz3d reads only files in the mesh's folder: "
                               "download it there and refer to it by its path relative to the mesh")
        for candidate in dict.fromkeys((raw, unquote(raw))):
            target = (Path(self.parent) / candidate).resolve()
            if not target.is_relative_to(self.root):
                raise self._refuse(f"{self.file_name}: resource {raw[:200]!r} lies outside the mesh's folder {self.root}; "
                                   "copy it into that folder and refer to it by its path relative to the mesh")
            if target.is_file():
                self.read.append(target)
                return target.read_bytes()
        # Not a refusal: trimesh loads a mesh without a missing texture, and fails without a missing buffer.
        self.missing.append(f"{self.file_name}: resource {raw[:200]!r} does not exist (looked in {self.parent}); "
                            "put it beside the mesh, where the mesh file refers to it")
        raise FileNotFoundError(self.missing[-1])


# Formats that name no other file: their resources need no load to list.
SELF_CONTAINED = (".stl", ".off")


def mesh_resources(path: str | Path) -> list[Path]:
    """The files besides ``path`` that loading the mesh reads (glTF buffers and images, OBJ materials and textures).

    Each is resolved and lies in the mesh's folder or below
    (:class:`ContainedResolver`); the list is empty for a file that names none.

    Raises
    ------
    MeshError
        A resource that is a URL or lies outside the mesh's folder.
    """
    path = Path(path)
    if path.suffix.lower() in SELF_CONTAINED:
        return []
    known = _RESOURCES_READ.get(_file_key(path))
    if known is not None:  # load_mesh read this very file in this process: no second load
        return list(known)
    resolver = ContainedResolver(path)
    try:
        trimesh.load(str(path), force="mesh", resolver=resolver, process=False)
    except Exception:  # load_mesh reports an unreadable mesh; here only what it read counts
        pass
    if resolver.refused:
        raise resolver.refused[0]
    return list(dict.fromkeys(resolver.read))


# What load_mesh read beside each mesh file it loaded, by (resolved path, size, mtime): a
# solve loads the mesh for its site, then writes the scene with its files (mesh_resources).
_RESOURCES_READ: dict[tuple, tuple[Path, ...]] = {}


def _file_key(path: Path) -> tuple:
    st = path.stat()
    return (path.resolve(), st.st_size, st.st_mtime_ns)


def read_mesh_file(path: str | Path) -> trimesh.Trimesh:
    """The triangles of a mesh file as the file has them (its own units and axes), parts flattened.

    Resources the file refers to are read only from its folder
    (:class:`ContainedResolver`). Nothing is merged or moved: ``load_mesh``
    places the mesh in the world, ``ptz3d scene init`` guesses how to.

    Raises
    ------
    MeshError
        When trimesh cannot read the file, it holds no triangles, a resource
        is a URL or lies outside the mesh's folder, or a vertex is not finite.
    """
    path = Path(path)
    resolver = ContainedResolver(path)
    try:
        # process=False: trimesh would drop NaN vertices without a word; they are counted below.
        loaded = trimesh.load(str(path), force="mesh", resolver=resolver, process=False)
    except Exception as err:  # trimesh raises many types, by format
        if resolver.refused:
            raise resolver.refused[0] from None
        if resolver.missing:
            raise MeshError(resolver.missing[0]) from None
        raise MeshError(f"cannot read {path.name} ({type(err).__name__}: {err}); give a mesh trimesh reads ({READABLE})") from None
    if resolver.refused:
        raise resolver.refused[0]
    _RESOURCES_READ[_file_key(path)] = tuple(dict.fromkeys(resolver.read))
    mesh = loaded if isinstance(loaded, trimesh.Trimesh) else trimesh.util.concatenate(list(getattr(loaded, "geometry", {}).values()))
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"{path.name} holds no triangles; give a mesh of triangles ({READABLE})")
    bad = int((~np.isfinite(mesh.vertices).all(axis=1)).sum())
    if bad:
        raise MeshError(f"{path.name} has {bad} of {len(mesh.vertices)} vertices that are not finite numbers (NaN or inf); "
                        "remove or fix them in the mesh (or re-export it)")
    return mesh


def load_mesh(path: str | Path, up: str = "z", units: float = 1.0, origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
              raw: trimesh.Trimesh | None = None) -> trimesh.Trimesh:
    """Load a mesh file into the world frame; multi-part scenes are flattened with their transforms.

    :func:`read_mesh_file` reads it, unless ``raw`` is what it already read
    (it is not changed).

    Raises
    ------
    MeshError
        What :func:`read_mesh_file` raises, and a size or place implausible for a scene.
    """
    path = Path(path)
    mesh = read_mesh_file(path) if raw is None else raw
    mesh = mesh.copy()
    mesh.process()  # what trimesh.load does by default: merge duplicate vertices
    if up == "y":
        mesh.apply_transform(Y_UP_TO_Z_UP)
    mesh.apply_scale(units)
    mesh.apply_translation(-np.asarray(origin, dtype=float))
    extent = float(np.max(mesh.extents))
    if not MESH_EXTENT[0] <= extent <= MESH_EXTENT[1]:
        hint = units_hint(extent / MESH_EXTENT[1], units) if extent > MESH_EXTENT[1] else ""
        raise MeshError(f"{path.name} spans {extent:.3g} m at units = {units:g}, outside the plausible "
                        f"{MESH_EXTENT[0]:g} m .. {MESH_EXTENT[1]:g} m for a scene; check the scene's units (metres per mesh unit)"
                        + hint)
    far = float(np.max(np.abs(mesh.bounds)))
    if far > MESH_FAR:
        hint = units_hint(float(mesh.extents[2]) / defaults.MESH_MAX_HEIGHT, units)
        raise MeshError(f"{path.name} lies {far:.3g} m from the scene origin; set the scene's origin to a point "
                        f"of the mesh, for example {np.round(mesh.bounds[0] + np.asarray(origin), 1).tolist()}" + hint)
    return mesh


def check_overlap(mesh: trimesh.Trimesh, xs: np.ndarray, ys: np.ndarray) -> None:
    """Refuse a mesh whose bounds miss the ROI (cell centres ``xs``, ``ys``, metres) entirely.

    Its heightmap would be empty, and the scene silently flat.

    Raises
    ------
    MeshError
        Naming the mesh's bounds, the ROI, the fix (``scene.origin``), and a
        units hint when the mesh spans over :data:`~ptz3d.defaults.MESH_ROI_RATIO`
        times the ROI's larger side.
    """
    half = float(xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
    x0, x1, y0, y1 = xs[0] - half, xs[-1] + half, ys[0] - half, ys[-1] + half
    (mx0, my0, _), (mx1, my1, _) = mesh.bounds
    if mx0 <= x1 and mx1 >= x0 and my0 <= y1 and my1 >= y0:
        return
    side = max(x1 - x0, y1 - y0)
    spread = max(mx1 - mx0, my1 - my0)
    raise MeshError(f"the mesh's bounds x [{mx0:.4g}, {mx1:.4g}], y [{my0:.4g}, {my1:.4g}] m miss the ROI "
                    f"[{x0:.4g}, {x1:.4g}] x [{y0:.4g}, {y1:.4g}] m; add the mesh point that should be the ROI's "
                    f"south-west corner, for example [{mx0:.4g}, {my0:.4g}, 0], to scene.origin"
                    + units_hint(spread / (defaults.MESH_ROI_RATIO * side)))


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

    Raises
    ------
    MeshError
        When the mesh's bounds do not overlap the cells at all (a wrong origin
        or wrong units; the message carries a units hint when the size says so).
    """
    from scipy import ndimage

    check_overlap(mesh, xs, ys)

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
