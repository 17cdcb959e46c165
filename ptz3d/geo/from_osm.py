"""A scene from a map (``ptz3d scene from-osm``): buildings, lamp posts as mounts, cameras, requirements.

**The frame.** The scene's CRS is the UTM zone of the box's centre (or
``crs``), its (0, 0) the box's south-west corner, and its ROI the box: ``size``
is the extent of the box's four projected corners (a lon/lat box is not
quite a rectangle in metres; the few cells past its slanted edges are in the
ROI too). Without a box, the box of every element read.

**Buildings.** Each footprint (its real polygon, holes included) is extruded
from the ground (z = 0) to its height: ``height``; else ``building:levels``
plus ``roof:levels``, times :data:`STOREY_HEIGHT_M`; else
:data:`BUILDING_HEIGHT_M`. They are written with a ground plane under the
ROI and every building as one glTF binary (``.glb``, y up as glTF has it)
beside the scene. A building part raised off the ground (``min_height``, a
bridge) is extruded from the ground all the same.

**Mounts.** Street lamps inside the ROI become pole mounts ``lamp-n<id>`` of
their ``height`` (else :data:`LAMP_HEIGHT_M`).

**Cameras.** ``man_made=surveillance`` nodes inside the ROI, ``cam-n<id>``:

* PTZ when ``camera:type`` is ``dome`` or ``panning``, or ``revolving=yes``
  (how Helsinki's are mapped); ``camera:direction`` (a compass bearing) is
  their starting pan;
* fixed when ``camera:type=fixed``, or untyped with a ``camera:direction``:
  pan, tilt and zoom pinned (``fixed = true``), so no controller moves them;
* left out, and counted, when untyped and without a direction: where it
  looks is not known.

Their height is ``height`` (or ``est_height``), else by ``camera:mount``
(:data:`CAMERA_HEIGHT_M`). A camera or lamp whose grid cell is under a roof
(a wall camera mapped on the building's outline) moves to the centre of the
nearest open cell, and is counted.

**Requirements** (unless ``requirements=False``): crossings at ``recognise``
(``crossing-<id>``: ways buffered to half their ``width``, else
:data:`CROSSING_WIDTH_M`; nodes as discs of :data:`CROSSING_RADIUS_M`),
footways and pedestrian areas at ``observe`` (``footway-<id>``, ways
buffered to half of :data:`FOOTWAY_WIDTH_M` or their ``width``), each
clipped to the ROI. An area with no grid cell centre off the buildings (a
footway through a passage) has no ground sample to see, and is left out. A part of an element that the clipping splits is named
``-2``, ``-3``, ... after the first.

Tags that do not read as numbers (:mod:`ptz3d.geo.tags`) fall back to the
defaults, and every fallback is counted in :attr:`Built.summary`.
"""

from __future__ import annotations

import collections
import dataclasses
from pathlib import Path

import numpy as np
import shapely
import shapely.ops
import trimesh
from shapely.geometry import Point, Polygon, box

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.errors import UsageError
from ptz3d.geo.frame import GeoFrame, projected_crs, utm_crs
from ptz3d.geo.osm import Element, MapData
from ptz3d.geo.tags import read_count, read_direction, read_length
from ptz3d.grid import cell_centres_within
from ptz3d.mesh import Y_UP_TO_Z_UP
from ptz3d.scene import Mount, Requirement, Scene

STOREY_HEIGHT_M = 3.0        # one building level (OSM wiki: 3 m a storey is the usual assumption)
BUILDING_HEIGHT_M = 9.0      # a building with neither height nor levels: three storeys
MAX_HEIGHT_M = 1000.0        # taller than any building: a tag error, refused with the element's id
LAMP_HEIGHT_M = 6.0          # a street lamp's pole, where a camera bracket goes
CAMERA_HEIGHT_M = {"pole": 5.0, "wall": 4.0, "ceiling": 3.0, "street_lamp": 6.0}
CAMERA_DEFAULT_HEIGHT_M = 4.0
OPEN_CELL_SEARCH = 3         # cells each way a wall camera or lamp may move to stand on open ground
CROSSING_WIDTH_M = 3.0       # a zebra crossing's width, where the way gives none
CROSSING_RADIUS_M = 3.0      # a crossing node's disc
FOOTWAY_WIDTH_M = 2.0
INTERVAL_M = 2.0             # the default sampling step: a 1 x 1.7 km extract is 0.4 M cells
DISC_SEGMENTS = 4            # quarter-circle segments of a crossing node's disc (16 corners)
PTZ_TYPES = ("dome", "panning")


@dataclasses.dataclass(frozen=True)
class MapOptions:
    """``bbox`` (south, west, north, east) degrees or None; ``interval`` metres; ``crs`` or None (the UTM zone);
    ``requirements`` from crossings and footways."""

    bbox: tuple[float, float, float, float] | None = None
    interval: float = INTERVAL_M
    crs: str | None = None
    requirements: bool = True


@dataclasses.dataclass
class Built:
    """What :func:`scene_from_map` made: the scene (its ``mesh`` not yet written), the mesh (z up, scene metres),
    each building's footprint in the scene frame by id, and the counts of every fallback."""

    scene: Scene
    mesh: trimesh.Trimesh
    footprints: dict[str, shapely.Geometry]
    counts: collections.Counter

    def summary(self) -> str:
        """One line: what the scene holds, then each kind of fallback and what was left out."""
        s = self.scene
        held = (f"{len(self.footprints)} buildings, {len(s.mounts)} lamp mounts, {len(s.cameras)} cameras "
                f"({sum(c.fixed for c in s.cameras)} fixed), {len(s.requirements)} requirements")
        notes = ", ".join(f"{n} {k}" for k, n in sorted(self.counts.items()) if n)
        return held + (f"; {notes}" if notes else "")


def scene_from_map(data: MapData, name: str, options: MapOptions = MapOptions()) -> Built:
    """The scene of ``data`` (module header): every element of it that meets the ROI.

    The ROI is a little larger than the lon/lat box (its edges are slanted in the grid), so ``data`` is
    best the whole extract. UsageError for an extract or box that holds nothing, an unknown CRS, a box
    under two cells, or a height over :data:`MAX_HEIGHT_M`.
    """
    where = data.source
    inside = data.within(options.bbox) if options.bbox else data
    if not inside.buildings and not (inside.footways or inside.crossings or inside.other_highways):
        box_text = "within the bbox " if options.bbox else ""
        raise UsageError(f"{where}: holds no building and no highway {box_text}; give an extract (or a bbox) of a "
                         "place with streets or buildings")
    if options.bbox:
        south, west, north, east = options.bbox
    else:
        west, south, east, north = data.bounds()
    crs = options.crs or utm_crs((west + east) / 2.0, (south + north) / 2.0)
    try:
        projected_crs(crs)
    except ValueError as err:
        raise UsageError(f"--crs: {err}") from None
    frame = GeoFrame(crs, (west, south))
    cx, cy = frame.to_local([west, east, east, west], [south, south, north, north])
    size = (float(np.max(cx)), float(np.max(cy)))
    if min(size) < 2.0 * options.interval:
        raise UsageError(f"{where}: the box is {size[0]:.1f} x {size[1]:.1f} m, smaller than two cells of "
                         f"{options.interval:g} m; give a larger bbox or a smaller --interval")
    roi = box(0.0, 0.0, *size)
    counts: collections.Counter = collections.Counter()
    if data.repaired:
        counts["polygons repaired"] = data.repaired
    if data.broken:
        counts["elements without a whole geometry skipped"] = data.broken

    def local(geom):
        return shapely.transform(geom, lambda xy: np.column_stack(frame.to_local(xy[:, 0], xy[:, 1])))

    footprints, heights = {}, {}
    for b in data.buildings:
        footprint = local(b.geometry)
        if footprint.intersects(roi):            # kept whole where it crosses the ROI's edge
            footprints[b.id] = footprint
            heights[b.id] = _building_height(b, counts, where)
    mesh = _mesh(footprints, heights, size)
    buildings = shapely.union_all(list(footprints.values())) if footprints else Polygon()
    mounts = _lamp_mounts(data.lamps, local, roi, buildings, options.interval, size, counts, where)
    cameras = _cameras(data.cameras, frame, local, roi, buildings, options.interval, size, counts, where)
    requirements = (_requirements(data, local, roi, buildings, options.interval, counts) if options.requirements
                    else ())
    scene = Scene(name, size, float(options.interval), cameras=tuple(cameras), mounts=tuple(mounts),
                  requirements=tuple(requirements), up="y", crs=crs, geo_origin=(float(west), float(south)))
    return Built(scene, mesh, footprints, counts)


def write_mesh(mesh: trimesh.Trimesh, path: Path) -> None:
    """The z-up mesh as a glTF binary, y up (the inverse of :data:`ptz3d.mesh.Y_UP_TO_Z_UP`, which loads it)."""
    out = mesh.copy()
    out.apply_transform(np.linalg.inv(Y_UP_TO_Z_UP))
    path.write_bytes(out.export(file_type="glb"))


# --------------------------------------------------------------------------
# buildings
# --------------------------------------------------------------------------

def _checked(value: float, element: Element, key: str, where: Path) -> float:
    if value > MAX_HEIGHT_M:
        raise UsageError(f"{where}: {element.id}: {key}={element.tags.get(key)!r} is {value:g} m, above "
                         f"{MAX_HEIGHT_M:g} m; fix the tag in the extract, or leave the element out with --bbox")
    return value


def _building_height(b: Element, counts: collections.Counter, where: Path) -> float:
    """Metres from the ground to the roof (module header); every fallback counted."""
    h = read_length(b.tags.get("height"))
    if h.value is not None and h.value > 0:
        if h.how in ("unit", "list"):
            counts[f"building heights read from a {h.how}"] += 1
        return _checked(h.value, b, "height", where)
    if h.how == "unreadable" or (h.value is not None and h.value <= 0):
        counts["building heights unreadable"] += 1
    levels, roof = read_count(b.tags.get("building:levels")), read_count(b.tags.get("roof:levels"))
    if levels.value is not None and levels.value + (roof.value or 0.0) > 0:
        counts["building heights from levels"] += 1
        if levels.how == "list":
            counts["building levels read from a list"] += 1
        return _checked((levels.value + (roof.value or 0.0)) * STOREY_HEIGHT_M, b, "building:levels", where)
    if levels.how == "unreadable":
        counts["building levels unreadable"] += 1
    counts["building heights by default"] += 1
    return BUILDING_HEIGHT_M


def _mesh(footprints: dict, heights: dict, size: tuple[float, float]) -> trimesh.Trimesh:
    """Every footprint extruded to its height, on a ground plane under the ROI and them all (z up)."""
    parts = []
    for ident, geom in footprints.items():
        for poly in getattr(geom, "geoms", [geom]):
            parts.append(trimesh.creation.extrude_polygon(poly, heights[ident]))
    x0, y0, x1, y1 = shapely.total_bounds([box(0.0, 0.0, *size), *footprints.values()])
    ground = trimesh.Trimesh(vertices=[[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]],
                             faces=[[0, 1, 2], [0, 2, 3]], process=False)
    return trimesh.util.concatenate([ground, *parts])


# --------------------------------------------------------------------------
# lamps and cameras
# --------------------------------------------------------------------------

def _height_tag(e: Element, keys: tuple[str, ...], counts: collections.Counter, what: str, where: Path) -> float | None:
    for key in keys:
        r = read_length(e.tags.get(key))
        if r.value is not None and r.value > 0:
            if r.how in ("unit", "list"):
                counts[f"{what} heights read from a {r.how}"] += 1
            return _checked(r.value, e, key, where)
        if r.how == "unreadable":
            counts[f"{what} heights unreadable"] += 1
    return None


def _lamp_mounts(lamps, local, roi, buildings, interval, size, counts, where) -> list[Mount]:
    mounts = []
    for e in lamps:
        p = local(e.geometry)
        if not roi.covers(p):
            continue
        moved = _open_cell(p, buildings, interval, size)
        if moved is None:
            counts["lamps in a building left out"] += 1
            continue
        if moved is not p:
            counts["lamps by a wall moved to the nearest open cell"] += 1
        p = moved
        height = _height_tag(e, ("height",), counts, "lamp", where)
        if height is None:
            counts["lamp heights by default"] += 1
            height = LAMP_HEIGHT_M
        mounts.append(Mount(f"lamp-{e.id}", ground=(float(p.x), float(p.y)), height=float(height), kind="pole"))
    return mounts


def _open_cell(p: Point, buildings, interval: float, size: tuple[float, float]) -> Point | None:
    """``p``, or the nearest centre of a grid cell no footprint covers when p's own cell is covered: the grid
    takes a cell whose centre is under a roof for the building (:class:`~ptz3d.grid.GroundGrid`), and a
    camera there for one inside it. None when no open cell lies within :data:`OPEN_CELL_SEARCH` cells."""
    nx, ny = int(round(size[0] / interval)), int(round(size[1] / interval))
    c0, r0 = int(p.x // interval), int(p.y // interval)
    k = np.arange(-OPEN_CELL_SEARCH, OPEN_CELL_SEARCH + 1)
    cc, rr = np.meshgrid(np.clip(c0 + k, 0, nx - 1), np.clip(r0 + k, 0, ny - 1))
    x, y = (cc.ravel() + 0.5) * interval, (rr.ravel() + 0.5) * interval
    own = (min(max(c0, 0), nx - 1) + 0.5) * interval, (min(max(r0, 0), ny - 1) + 0.5) * interval
    if buildings.is_empty or not shapely.intersects_xy(buildings, *own):
        return p
    free = ~shapely.intersects_xy(buildings, x, y)
    if not free.any():
        return None
    d = np.hypot(x - p.x, y - p.y)
    i = int(np.argmin(np.where(free, d, np.inf)))
    return Point(float(x[i]), float(y[i]))


def _cameras(nodes, frame: GeoFrame, local, roi, buildings, interval, size, counts, where) -> list[PTZCamera]:
    cameras = []
    for e in nodes:
        p = local(e.geometry)
        if not roi.covers(p):
            continue
        kind = e.tags.get("camera:type", "").strip().lower()
        direction = read_direction(e.tags.get("camera:direction") or e.tags.get("direction"))
        ptz = kind in PTZ_TYPES or e.tags.get("revolving", "").lower() == "yes"
        fixed = not ptz and (kind == "fixed" or (not kind and direction.value is not None))
        if not (ptz or fixed):
            counts["cameras without a type or a direction left out"] += 1
            continue
        if direction.how == "unreadable":
            counts["camera directions unreadable"] += 1
        height = _height_tag(e, ("height", "est_height"), counts, "camera", where)
        if height is None:
            counts["camera heights by mount"] += 1
            height = CAMERA_HEIGHT_M.get(e.tags.get("camera:mount", "").strip().lower(), CAMERA_DEFAULT_HEIGHT_M)
        moved = _open_cell(p, buildings, interval, size)
        if moved is None:
            counts["cameras inside a building left out"] += 1
            continue
        if moved is not p:
            counts["wall cameras moved to the nearest open cell"] += 1
        pan = 0.0 if direction.value is None else frame.pan_of_bearing(e.geometry.x, e.geometry.y, direction.value)
        cam = PTZCamera(f"cam-{e.id}", (float(moved.x), float(moved.y), float(height)), pan=pan)
        if fixed:
            cam = cam.pinned()
        cameras.append(cam)
    return cameras


# --------------------------------------------------------------------------
# requirements
# --------------------------------------------------------------------------

def _width(e: Element, default: float, counts: collections.Counter) -> float:
    r = read_length(e.tags.get("width"))
    if r.how == "unreadable":
        counts["way widths unreadable"] += 1
    return r.value if r.value is not None and 0 < r.value < 100 else default


def _open_centres(poly: Polygon, buildings, interval: float) -> bool:
    """Whether some grid cell centre in ``poly`` is not under a roof: a requirement needs a ground sample."""
    x, y = cell_centres_within(poly.bounds, interval)
    inside = shapely.intersects_xy(poly, x, y)
    if not buildings.is_empty:
        inside &= ~shapely.intersects_xy(buildings, x, y)
    return bool(inside.any())


def _requirements(data: MapData, local, roi, buildings, interval, counts) -> list[Requirement]:
    out = []

    def add(prefix: str, e: Element, area, level: str) -> None:
        clipped = area.intersection(roi)
        parts = [g for g in getattr(clipped, "geoms", [clipped]) if g.geom_type == "Polygon" and g.area > 1e-6]
        for k, poly in enumerate(sorted(parts, key=lambda g: -g.area)):
            ring = shapely.set_precision(Polygon(poly.exterior), 1e-3)
            if ring.is_empty or ring.geom_type != "Polygon" or not ring.is_valid:
                continue
            if not _open_centres(ring, buildings, interval):
                counts["requirement areas without an open cell left out"] += 1
                continue
            coords = tuple((round(x, 3), round(y, 3)) for x, y in list(ring.exterior.coords)[:-1])
            suffix = "" if k == 0 else f"-{k + 1}"
            out.append(Requirement(f"{prefix}-{e.id}{suffix}", defaults.DORI_LEVELS[level], level=level, polygon=coords))

    for e in data.crossings:
        geom = local(e.geometry)
        if geom.geom_type == "Point":
            add("crossing", e, geom.buffer(CROSSING_RADIUS_M, quad_segs=DISC_SEGMENTS), "recognise")
        else:
            add("crossing", e, geom.buffer(_width(e, CROSSING_WIDTH_M, counts) / 2.0, cap_style="flat"), "recognise")
    for e in data.footways:
        geom = local(e.geometry)
        if geom.geom_type in ("Polygon", "MultiPolygon"):
            add("footway", e, geom, "observe")
        else:
            add("footway", e, geom.buffer(_width(e, FOOTWAY_WIDTH_M, counts) / 2.0, cap_style="flat"), "observe")
    return out
