"""Camera mounts: where a camera could go, checked against a site's grid, and found automatically.

A mount (:class:`ptz3d.scene.Mount`) is a pole, a wall bracket or a roof
edge. Its camera centre is its ``position`` (x, y, z), or for a pole the
ground height under its foot ``ground`` (x, y) plus its ``height``
(:func:`mount_positions`). Lengths are metres in the world frame of the
scene (x east, y north, z up, the ROI from (0, 0) to ``scene.size``); cells
are those of the site's ground grid (:class:`ptz3d.grid.GroundGrid`,
rasters ``(ny, nx)``, row = y).

* :func:`check_mounts` refuses a mount inside a building or under the
  ground, a pole standing on a building and a mount outside the region of
  interest, each with a :class:`~ptz3d.errors.SceneError` naming its field.
* :func:`auto_mounts` proposes candidates for ``ptz3d plan``: poles on open
  ground (:func:`open_ground_mounts`, denser than ``scene init``'s), wall
  brackets on facades that face open ground, and brackets on roof edges,
  each kind spread by farthest-point sampling and all of them capped by
  :data:`~ptz3d.defaults.PLAN_MAX_AUTO_MOUNTS`.

Every selection is vectorised over the grid's cells; only the
farthest-point loops run in Python, once per chosen mount.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.errors import SceneError
from ptz3d.grid import GroundGrid
from ptz3d.mesh import units_hint
from ptz3d.raycast import first_hits
from ptz3d.scene import Mount
from ptz3d.site import Site

MountKind = Literal["pole", "wall", "roof"]
KINDS: tuple[MountKind, ...] = ("pole", "wall", "roof")

# The 4-neighbours as (row step, column step) and the unit vector (x, y) from a building cell to that neighbour.
_NEIGHBOURS = (((0, 1), (1.0, 0.0)), ((0, -1), (-1.0, 0.0)), ((1, 0), (0.0, 1.0)), ((-1, 0), (0.0, -1.0)))


class PoleSpot(NamedTuple):
    """A pole on open ground (:func:`open_ground_mounts`).

    position : (x, y, z) metres, the camera centre :data:`~ptz3d.defaults.POLE_HEIGHT` above the ground.
    clearance : metres to the nearest obstacle or the ROI border.
    pan_deg : degrees, the pan that faces the ROI's centre (file convention).
    """

    position: tuple[float, float, float]
    clearance: float
    pan_deg: float


# --- poles on open ground ---------------------------------------------------------------------


def open_ground_mounts(site: Site, count: int | None = None, area: float = defaults.POLE_AREA,
                       limit: int = defaults.DRAFT_MAX_CAMERAS, spacing: float | None = None) -> list[PoleSpot]:
    """Camera mounts on poles over the open ground of a site, at the centres of its free space.

    The clearance of a ground cell is its distance to the nearest obstacle
    cell or the ROI border (scipy's Euclidean distance transform). Candidates
    are the cells whose clearance is at least
    :data:`~ptz3d.defaults.POLE_CLEARANCE` and that lie within
    :data:`~ptz3d.defaults.POLE_REACH` of a building (streets, not the empty
    land around a city; without buildings, any open ground). The first mount
    takes the most open candidate; each next one the candidate that maximises
    its distance to the mounts chosen times the square root of its clearance,
    halved off the medial axis (farthest-point sampling that prefers street
    centre lines, junctions and squares to the kerb).

    It stops at ``count`` poles, by default one per ``area`` square metres of
    open ground, at most ``limit``; and, with ``spacing`` None (``scene
    init``'s rule), at the first pick under twice the clearance from a chosen
    pole; with a ``spacing`` in metres, it skips the candidates closer than
    that to a chosen pole and stops when none is left. ``scene init`` asks for
    :data:`~ptz3d.defaults.POLE_AREA` and
    :data:`~ptz3d.defaults.DRAFT_MAX_CAMERAS`; ``plan``'s candidates
    (:func:`auto_mounts`) for :data:`~ptz3d.defaults.PLAN_POLE_AREA`,
    :data:`~ptz3d.defaults.PLAN_MAX_AUTO_MOUNTS` and
    :data:`~ptz3d.defaults.PLAN_MOUNT_SPACING`.

    Only cells where the mesh has ground count (not the void of a bounding box
    the mesh does not fill). Each pole stands
    :data:`~ptz3d.defaults.POLE_HEIGHT` above the ground of its cell;
    ``pan_deg`` faces the ROI's centre.
    """
    return _spread_poles(site, open_ground_region(site), count, area, limit, spacing)


def _spread_poles(site: Site, free: np.ndarray, count: int | None, area: float, limit: int,
                  spacing: float | None) -> list[PoleSpot]:
    """:func:`open_ground_mounts` on the open cells ``free`` (ny, nx) bool."""
    from scipy import ndimage

    grid = site.grid
    if not free.any():
        return []
    h = grid.interval
    # Metres to the nearest obstacle (cells off the ground) and to the ROI border (a padding of obstacles).
    # (scipy measures from a phantom corner cell when there is no obstacle at all: then nothing is near one.)
    obstacle = ~grid.ground
    to_building = ndimage.distance_transform_edt(~obstacle) * h if obstacle.any() else np.full(obstacle.shape, np.inf)
    clear = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * h
    wide = free & (clear >= defaults.POLE_CLEARANCE)
    # Streets and squares: open ground within reach of a building; open land far from any is the fallback.
    near = wide & (to_building <= defaults.POLE_REACH)
    candidates = near if near.any() else wide
    if not candidates.any():  # no open ground that wide: the most open cells
        candidates = free & (clear >= clear[free].max())
    # The medial axis (the clearance peaks among its 3 x 3 neighbours: street centre lines, the
    # middle of squares) is preferred two to one; the rest keeps a wide square from one cluster.
    ridge = clear >= ndimage.maximum_filter(clear, size=3)
    if count is None:
        count = int(np.clip(round(free.sum() * h * h / area), 1, limit))
    rows, cols = np.nonzero(candidates)
    xy = np.column_stack([grid.xs[cols], grid.ys[rows]])
    weight = np.sqrt(clear[rows, cols]) * np.where(ridge[rows, cols], 1.0, 0.5)
    chosen = [int(np.argmax(clear[rows, cols]))]
    nearest = np.linalg.norm(xy - xy[chosen[0]], axis=1)
    least = 2 * defaults.POLE_CLEARANCE if spacing is None else spacing
    for _ in range(min(count, len(xy)) - 1):
        score = nearest * weight
        if spacing is not None:  # only the candidates far enough from every pole chosen
            score = np.where(nearest >= spacing, score, -1.0)
        k = int(np.argmax(score))
        if nearest[k] < least:  # the rest would crowd the poles chosen
            break
        chosen.append(k)
        nearest = np.minimum(nearest, np.linalg.norm(xy - xy[k], axis=1))
    centre = np.array(site.scene.size) / 2
    spots = []
    for k in chosen:
        r, c = rows[k], cols[k]
        x, y = float(grid.xs[c]), float(grid.ys[r])
        pan = math.degrees(math.atan2(centre[1] - y, centre[0] - x)) % 360.0 if np.hypot(*(centre - (x, y))) > h else 0.0
        spots.append(PoleSpot((x, y, float(grid.height[r, c]) + defaults.POLE_HEIGHT), float(clear[r, c]), round(pan, 1)))
    return spots


def open_ground_region(site: Site) -> np.ndarray:
    """(ny, nx) bool: the ground cells of the ROI where the mesh has ground (a pole's foot may stand there)."""
    return site.grid.ground & site.roi & _under_the_mesh(site)


def _under_the_mesh(site: Site) -> np.ndarray:
    """The grid cells a downward ray from above hits (ny, nx): where the mesh has ground, not the void around it.

    A scanned or modelled city often covers less than its bounding box; a pole
    there would stand on nothing. Without terrain of the scene's own (flat
    ground at z = 0 under its box buildings) every cell counts.
    """
    grid = site.grid
    if site.raycaster is None or site.mesh is None or not site.scene.has_terrain:
        return np.ones(grid.ground.shape, dtype=bool)
    top = float(site.mesh.bounds[1][2]) + 1.0
    origins = np.column_stack([grid.cells[..., 0].ravel(), grid.cells[..., 1].ravel(), np.full(grid.cells[..., 0].size, top)])
    down = np.broadcast_to([0.0, 0.0, -1.0], origins.shape)
    return np.isfinite(first_hits(site.raycaster, origins, down)).reshape(grid.ground.shape)


# --- camera centres and their checks ------------------------------------------------------------


def mount_positions(mounts: Sequence[Mount], grid: GroundGrid) -> np.ndarray:
    """(n, 3) float, each mount's camera centre, metres in the world frame.

    Its ``position``; or, for a pole, the ground height of the cell under its
    foot ``ground`` (:meth:`~ptz3d.grid.GroundGrid.ground_height`) plus its ``height``.

    Raises
    ------
    ValueError
        A mount with neither a position nor a ground and a height.
    """
    out = np.zeros((len(mounts), 3))
    poles = []
    for i, m in enumerate(mounts):
        if m.position is not None:
            out[i] = m.position
        elif m.ground is not None and m.height is not None:
            poles.append(i)
        else:
            raise ValueError(f"mounts[{i}] ({m.name}): give a position, or a ground and a height")
    if poles:
        feet = np.array([mounts[i].ground for i in poles], dtype=float)
        out[poles, :2] = feet
        out[poles, 2] = grid.ground_height(feet) + np.array([mounts[i].height for i in poles], dtype=float)
    return out


def mount_region(grid: GroundGrid, roi: np.ndarray) -> np.ndarray:
    """(ny, nx) bool, the cells a mount may stand over: the ROI and every building that touches it.

    A site's ROI holds ground cells only (building cells are not samples), but
    a wall bracket or a roof edge stands over a building. A building (a
    4-connected footprint of ``grid.building``) with a cell beside a ROI cell
    counts whole: a roof in the middle of a block the ROI surrounds is in it.

    roi : (ny, nx) bool, the region of interest (:attr:`ptz3d.site.Site.roi`).
    """
    from scipy import ndimage

    roi = np.asarray(roi, dtype=bool)
    if not grid.building.any():
        return roi.copy()
    labels, _ = ndimage.label(grid.building)
    touching = np.unique(labels[grid.building & ndimage.binary_dilation(roi)])
    return roi | np.isin(labels, touching[touching > 0])


# Why a mount is refused (0: it is not), in the order they are checked.
_OK, _OFF_GRID, _FOOT_ON_BUILDING, _INSIDE, _OUTSIDE_ROI = range(5)


def _refusals(mounts: Sequence[Mount], positions: np.ndarray, grid: GroundGrid,
              region: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n,) int refusal codes, and the row and column of the cell under each mount (the foot's for a pole)."""
    n = len(mounts)
    pole = np.array([m.position is None for m in mounts], dtype=bool)
    xy = positions[:, :2].copy()
    if pole.any():
        xy[pole] = [mounts[i].ground for i in np.flatnonzero(pole)]
    r, c = grid.cell_of(xy)
    ny, nx = grid.shape
    off = ~((r >= 0) & (r < ny) & (c >= 0) & (c < nx) & np.isfinite(positions).all(axis=1))
    r, c = np.clip(r, 0, ny - 1), np.clip(c, 0, nx - 1)
    code = np.zeros(n, dtype=int)
    inside = positions[:, 2] <= grid.surface[r, c]
    checks = ((off, _OFF_GRID), (pole & grid.building[r, c], _FOOT_ON_BUILDING), (inside, _INSIDE),
              (~region[r, c], _OUTSIDE_ROI))
    for refused, why in reversed(checks):  # the last assignment wins: the first check in order
        code[refused] = why
    return code, r, c


def check_mounts(mounts: Sequence[Mount], positions: np.ndarray, grid: GroundGrid, roi: np.ndarray,
                 source=None) -> None:
    """Refuse a mount that no camera could use: the first one, as a :class:`~ptz3d.errors.SceneError`.

    In this order, a mount (``mounts[i].position``, for a pole ``mounts[i].ground``):

    * off the grid: "outside the region of interest";
    * a pole whose foot stands on a building or obstacle cell;
    * a camera centre at or below the surface of its cell (``grid.surface``):
      inside a building of the mesh, or below the ground (for a pole, its
      ``height``), as :func:`ptz3d.site.check_mounts` refuses a camera;
    * over a cell outside :func:`mount_region` (the ROI and the buildings it
      touches): "outside the region of interest".

    positions : (n, 3) float, metres, the camera centres (:func:`mount_positions`).
    roi : (ny, nx) bool, the region of interest (:attr:`ptz3d.site.Site.roi`).
    source : the scene file, for the message.
    """
    if not len(mounts):
        return
    positions = np.asarray(positions, dtype=float).reshape(len(mounts), 3)
    code, r, c = _refusals(mounts, positions, grid, mount_region(grid, roi))
    bad = np.flatnonzero(code)
    if not len(bad):
        return
    i = int(bad[0])
    m, p, why = mounts[i], positions[i], code[i]
    pole = m.position is None
    where = f"({p[0]:g}, {p[1]:g}, {p[2]:g})"
    top = float(grid.surface[r[i], c[i]])
    tall = float(top - grid.height[r[i], c[i]])  # an obstacle taller than any building: wrong units?
    if why in (_OFF_GRID, _OUTSIDE_ROI):
        at = f"the foot ({m.ground[0]:g}, {m.ground[1]:g})" if pole else where
        size = (grid.shape[1] * grid.interval, grid.shape[0] * grid.interval)
        raise SceneError(source, f"mounts[{i}].{'ground' if pole else 'position'}",
                         f"{at} is outside the region of interest (from (0, 0) to ({size[0]:g}, {size[1]:g}) m, "
                         "less the cells its roi_mask leaves out); move it into the ROI")
    if why == _FOOT_ON_BUILDING:
        raise SceneError(source, f"mounts[{i}].ground",
                         f"the foot ({m.ground[0]:g}, {m.ground[1]:g}) stands on a building of the mesh (roof at "
                         f"{top:.2f} m there); move it onto open ground, or give the mount a position on the roof"
                         + units_hint(tall / defaults.MESH_MAX_HEIGHT))
    what = "inside a building of the mesh" if grid.building[r[i], c[i]] else "below the ground of the mesh"
    field, fix = (("height", "give it a height above 0 m") if pole else
                  ("position", f"raise it above {top:.2f} m or move it"))
    raise SceneError(source, f"mounts[{i}].{field}", f"{where} is {what} (surface at {top:.2f} m there); {fix}"
                     + units_hint(tall / defaults.MESH_MAX_HEIGHT))


# --- automatic candidates --------------------------------------------------------------------------


def auto_mounts(site: Site, kinds: Sequence[MountKind] = KINDS) -> list[Mount]:
    """Candidate mounts for ``ptz3d plan``: poles, wall brackets and roof edges, each passing :func:`check_mounts`.

    * ``"pole"``: :func:`open_ground_mounts` at most one per
      :data:`~ptz3d.defaults.PLAN_POLE_AREA` of open ground and
      :data:`~ptz3d.defaults.PLAN_MOUNT_SPACING` apart, each
      ``Mount(name, ground=(x, y), height=POLE_HEIGHT, kind="pole")``.
    * ``"wall"``: a bracket on each facade element, a building cell (an
      obstacle of the grid) with a 4-neighbour of open ground in the ROI where
      the mesh has ground. It stands at the centre of that open cell (the
      grid's facade is a cell edge and the mesh's wall may stand anywhere in
      the cell; its centre is the one point of it the heightmap saw open), at
      :data:`~ptz3d.defaults.WALL_MOUNT_HEIGHT` above that cell's ground, or
      :data:`~ptz3d.defaults.WALL_ROOF_MARGIN` under the roof where that is
      lower; a facade too low to keep it
      :data:`~ptz3d.defaults.MOUNT_MIN_HEIGHT` above the ground has none.
      Brackets are spread :data:`~ptz3d.defaults.PLAN_MOUNT_SPACING` apart
      among those facing the same way (a bracket sees away from its wall:
      the four facings never crowd each other out).
    * ``"roof"``: a bracket on the parapet of each roof-edge cell (a building
      cell with such an open 4-neighbour), over its centre,
      :data:`~ptz3d.defaults.ROOF_MOUNT_OFFSET` above the roof
      (``grid.surface``), where that is at least ``MOUNT_MIN_HEIGHT`` above
      the ground and at most :data:`~ptz3d.defaults.MAX_CAMERA_HEIGHT`;
      spread :data:`~ptz3d.defaults.PLAN_MOUNT_SPACING` apart in 3D.

    Past :data:`~ptz3d.defaults.PLAN_MAX_AUTO_MOUNTS` in all, the mounts of
    every kind are thinned together by farthest-point order in 3D, keeping the
    most spread-out. Names are ``pole-1``, ``wall-1``, ``roof-1``, ... in
    each kind's spreading order; positions are rounded to the millimetre.

    Raises
    ------
    ValueError
        An unknown kind.
    """
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ValueError(f"unknown mount kinds {unknown}; choose from {list(KINDS)}")
    grid = site.grid
    free = open_ground_region(site)
    found: list[tuple[MountKind, np.ndarray]] = []  # (kind, (m, 3) centres in spreading order)
    if "pole" in kinds:
        spots = _spread_poles(site, free, None, defaults.PLAN_POLE_AREA, defaults.PLAN_MAX_AUTO_MOUNTS,
                              defaults.PLAN_MOUNT_SPACING)
        found.append(("pole", np.array([s.position for s in spots], dtype=float).reshape(-1, 3)))
    if "wall" in kinds:
        found.append(("wall", _wall_brackets(grid, free)))
    if "roof" in kinds:
        found.append(("roof", _roof_edges(grid, free)))
    total = sum(len(p) for _, p in found)
    keep = [np.ones(len(p), dtype=bool) for _, p in found]
    if total > defaults.PLAN_MAX_AUTO_MOUNTS:
        order = _farthest_points(np.concatenate([p for _, p in found]), 0.0, defaults.PLAN_MAX_AUTO_MOUNTS)
        kept = np.zeros(total, dtype=bool)
        kept[order] = True
        keep = np.split(kept, np.cumsum([len(p) for _, p in found])[:-1])
    mounts: list[Mount] = []
    for (kind, centres), k in zip(found, keep):
        for j, p in enumerate(np.round(centres[k], 3), start=1):
            x, y, z = (float(v) for v in p)
            if kind == "pole":
                mounts.append(Mount(f"pole-{j}", ground=(x, y), height=defaults.POLE_HEIGHT, kind="pole"))
            else:
                mounts.append(Mount(f"{kind}-{j}", position=(x, y, z), kind=kind))
    if not mounts:
        return mounts
    code, _, _ = _refusals(mounts, mount_positions(mounts, grid), grid, mount_region(grid, site.roi))
    return [m for m, ok in zip(mounts, code == _OK) if ok]  # by construction all of them


def _facades(grid: GroundGrid, free: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every (building cell, open 4-neighbour) pair: rows, columns of each, and the facing (x, y) unit vector.

    free : (ny, nx) bool, the open cells a bracket may stand over.
    Returns (rb, cb, rg, cg, facing): (m,) int four times and (m, 2) float.
    """
    padded = np.pad(free, 1)
    ny, nx = grid.shape
    parts = []
    for (dr, dc), facing in _NEIGHBOURS:
        beside = padded[1 + dr:1 + dr + ny, 1 + dc:1 + dc + nx]  # the cell (r + dr, c + dc) is free
        rb, cb = np.nonzero(grid.building & beside)
        parts.append((rb, cb, rb + dr, cb + dc, np.broadcast_to(facing, (len(rb), 2))))
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(5))


def _wall_brackets(grid: GroundGrid, free: np.ndarray) -> np.ndarray:
    """(m, 3) float, the wall brackets of :func:`auto_mounts`, in spreading order."""
    rb, cb, rg, cg, facing = _facades(grid, free)
    ground = grid.height[rg, cg]
    z = np.minimum(ground + defaults.WALL_MOUNT_HEIGHT, grid.surface[rb, cb] - defaults.WALL_ROOF_MARGIN)
    ok = z >= ground + defaults.MOUNT_MIN_HEIGHT
    centres = np.column_stack([grid.xs[cg], grid.ys[rg], z])[ok]
    # The facing, scaled past the spacing, as extra coordinates: brackets facing differently never crowd each other.
    key = np.column_stack([centres, facing[ok] * 2 * defaults.PLAN_MOUNT_SPACING])
    return centres[_farthest_points(key, defaults.PLAN_MOUNT_SPACING, defaults.PLAN_MAX_AUTO_MOUNTS)]


def _roof_edges(grid: GroundGrid, free: np.ndarray) -> np.ndarray:
    """(m, 3) float, the roof-edge brackets of :func:`auto_mounts`, in spreading order."""
    rb, cb, _, _, _ = _facades(grid, free)
    edge = np.zeros(grid.shape, dtype=bool)
    edge[rb, cb] = True
    r, c = np.nonzero(edge)
    z = grid.surface[r, c] + defaults.ROOF_MOUNT_OFFSET
    ok = (z >= grid.height[r, c] + defaults.MOUNT_MIN_HEIGHT) & (z <= defaults.MAX_CAMERA_HEIGHT)
    centres = np.column_stack([grid.xs[c], grid.ys[r], z])[ok]
    return centres[_farthest_points(centres, defaults.PLAN_MOUNT_SPACING, defaults.PLAN_MAX_AUTO_MOUNTS)]


def _farthest_points(points: np.ndarray, spacing: float, limit: int) -> np.ndarray:
    """(k,) int, the farthest-point order of ``points`` (m, d) from the first, to ``limit`` or ``spacing``.

    Each next point is the one farthest from those chosen; the order stops
    when that distance is under ``spacing`` (0: only at duplicates). The
    chosen points are at least ``spacing`` apart, and every point lies within
    ``spacing`` of one.
    """
    if not len(points):
        return np.zeros(0, dtype=int)
    chosen = [0]
    nearest = np.linalg.norm(points - points[0], axis=1)
    while len(chosen) < limit:
        k = int(np.argmax(nearest))
        if nearest[k] < spacing or nearest[k] == 0.0:
            break
        chosen.append(k)
        nearest = np.minimum(nearest, np.linalg.norm(points - points[k], axis=1))
    return np.array(chosen, dtype=int)
