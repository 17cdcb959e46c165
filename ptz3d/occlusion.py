"""Pedestrians as occluders: the ground samples and the other pedestrians their bodies hide.

A pedestrian's body is its upright box (:func:`ptz3d.pedestrians.body_corners`:
``width x width x height`` turned to its heading, standing on the terrain).
From one camera position:

* a ground sample is *in a shadow* when the segment from the camera centre to
  the sample (its 3D point on the terrain) passes through the interior of a
  pedestrian's box; the samples of a pedestrian's own cell are exempt from its
  own box (they stand for the pedestrian in eq. 4's pedestrian coverage);
* pedestrian j is *hidden* when the segment from the camera centre to the
  middle of its body (half its height up) passes through another one's box.

Shadows depend on the camera's position and on where the pedestrians stand,
never on pan, tilt or zoom: :class:`OccludedVisibility` computes them per
camera position when first asked and keeps them, and answers like the site's
:class:`~ptz3d.visibility.Visibility` (whose cache it shares and never
changes) with the shadows taken out. A :class:`~ptz3d.control.base.Problem`
(one per time step when tracking) builds one when its scene's
``pedestrians_occlude`` is on. The rule is in docs/conventions.md,
"Pedestrians as occluders".
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.grid import GroundGrid
from ptz3d.pedestrians import body_corners
from ptz3d.scene import Pedestrian
from ptz3d.visibility import CameraVisibility, Request, Visibility

# Past this half angle (radians) of a box seen from a camera not above its top,
# a shadow's window is the whole range window (the wedge's box would be no smaller).
_WIDE_HALF_ANGLE = math.radians(80.0)


# --------------------------------------------------------------------------
# segments against oriented boxes
# --------------------------------------------------------------------------

def segments_hit_boxes(start: np.ndarray, end: np.ndarray, centre: np.ndarray, heading: np.ndarray,
                       half: np.ndarray) -> np.ndarray:
    """Whether each segment passes through the interior of its upright box (the slab method).

    The box of index ``...`` is ``|x'| < half[0], |y'| < half[1], |z'| < half[2]``
    in its own frame: origin ``centre``, x' along the heading, z' up. Each
    segment ``start + t (end - start)``, ``t in [0, 1]``, is moved into its
    box's frame and clipped by the three slabs; it hits when what is left has
    a positive length (``t_in < t_out``). A segment that only touches a face,
    an edge or a corner does not hit; one that ends inside the box does.

    Parameters
    ----------
    start, end : (..., 3) float
        Segment ends, world frame, metres.
    centre : (..., 3) float
        Middle of each box, world frame, metres.
    heading : (...,) float
        Direction of each box's x' axis, radians counter-clockwise from +x.
    half : (..., 3) float
        Half extents along x', y', z', metres (> 0).

    All arguments broadcast against each other.

    Returns
    -------
    (...) bool
    """
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    centre, half = np.asarray(centre, dtype=float), np.asarray(half, dtype=float)
    heading = np.asarray(heading, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    o = start - centre
    d = end - start
    # Into the box frame: rotate x, y by -heading; z stays.
    ox, oy = c * o[..., 0] + s * o[..., 1], -s * o[..., 0] + c * o[..., 1]
    dx, dy = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]
    t_in = np.zeros(np.broadcast_shapes(ox.shape, dx.shape, half.shape[:-1]))
    t_out = np.ones_like(t_in)
    with np.errstate(divide="ignore", invalid="ignore"):
        for oa, da, ha in ((ox, dx, half[..., 0]), (oy, dy, half[..., 1]), (o[..., 2], d[..., 2], half[..., 2])):
            inv = 1.0 / da  # +-inf along a segment parallel to the slab
            t1, t2 = (-ha - oa) * inv, (ha - oa) * inv
            # fmin/fmax drop the NaN of 0 * inf (parallel, on the slab's face): the slab then keeps nothing.
            t_in = np.maximum(t_in, np.fmin(t1, t2))
            t_out = np.minimum(t_out, np.fmax(t1, t2))
    return t_in < t_out


class Bodies(NamedTuple):
    """The pedestrians' bodies as oriented boxes.

    centre : (k, 3) float
        Middle of each body (half its height above its ground), world frame, metres.
    heading : (k,) float
        Radians counter-clockwise from +x.
    half : (k, 3) float
        Half width, half width, half height, metres.
    corners : (k, 8, 3) float
        :func:`ptz3d.pedestrians.body_corners`.
    """

    centre: np.ndarray
    heading: np.ndarray
    half: np.ndarray
    corners: np.ndarray


def body_boxes(pedestrians: Sequence[Pedestrian], ground_z: float | np.ndarray = 0.0) -> Bodies:
    """The upright boxes of the pedestrians standing on ``ground_z`` (scalar or (k,), metres)."""
    n = len(pedestrians)
    if n == 0:
        return Bodies(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 8, 3)))
    xy = np.array([p.position for p in pedestrians], dtype=float)
    w = np.array([p.width for p in pedestrians], dtype=float)
    h = np.array([p.height for p in pedestrians], dtype=float)
    z0 = np.broadcast_to(np.asarray(ground_z, dtype=float), (n,))
    centre = np.column_stack([xy, z0 + 0.5 * h])
    half = np.column_stack([0.5 * w, 0.5 * w, 0.5 * h])
    return Bodies(centre, np.radians([p.heading for p in pedestrians]), half, body_corners(pedestrians, z0))


# --------------------------------------------------------------------------
# shadows on the ground
# --------------------------------------------------------------------------

def shadow_windows(grid: GroundGrid, centre: np.ndarray, bodies: Bodies, reach: float) -> np.ndarray:
    """The grid window that holds each body's ground shadow seen from ``centre``, within ``reach``.

    A shadow runs from the box away from the camera. From a camera above the
    box's top it ends where the rays over the top corners meet the lowest
    ground (the footprint scaled about the camera's foot by
    ``(z_c - z_low) / (z_c - z_top)``); otherwise it is capped at ``reach``
    (the box of the wedge from the camera through the footprint, out to
    ``reach``; the whole range box when the wedge is wider than 160 degrees).
    Every window is clipped to the box of the disk of radius ``reach``.

    Parameters
    ----------
    grid : GroundGrid
    centre : (3,) float
        The camera centre, metres.
    bodies : Bodies
    reach : float
        Horizontal cap, metres.

    Returns
    -------
    (k, 4) int64
        ``row0, row1, col0, col1`` of each window (empty when ``row0 == row1`` or ``col0 == col1``).
    """
    c = np.asarray(centre, dtype=float)
    foot = bodies.corners[:, ::2, :2]                        # (k, 4, 2): the bottom corners
    rel = foot - c[:2]
    top = bodies.corners[:, 1, 2]
    above = c[2] > top
    lo = grid.height_range[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(above, (c[2] - lo) / (c[2] - top), 1.0)[:, None]
        # The wedge: the triangle whose far side is tangent to the range circle holds its sector.
        mid = bodies.centre[:, None, :2] - c[:2]
        angles = np.arctan2(mid[..., 0] * rel[..., 1] - mid[..., 1] * rel[..., 0], np.sum(rel * mid, axis=-1))
        span = np.max(np.abs(angles), axis=1)
        dist = np.linalg.norm(rel, axis=-1)
        wedge = reach / np.cos(np.minimum(span, _WIDE_HALF_ANGLE))[:, None] / dist
    scale = np.where(above[:, None], scale, wedge)
    far = c[:2] + rel * scale[..., None]
    pts = np.concatenate([foot, far], axis=1)
    low, high = pts.min(axis=1), pts.max(axis=1)
    whole = ~above & ((span > _WIDE_HALF_ANGLE) | ~np.all(dist > 0, axis=1) | ~np.isfinite(high).all(axis=1)
                      | ~np.any(mid[:, 0] != 0, axis=1))
    cap_lo, cap_hi = c[:2] - reach, c[:2] + reach
    low = np.where(whole[:, None], cap_lo, np.maximum(low, cap_lo))
    high = np.where(whole[:, None], cap_hi, np.minimum(high, cap_hi))
    # GroundGrid.window's rule (the cells whose centres lie in the box), for every box at once.
    h, ny, nx = grid.interval, grid.shape[0], grid.shape[1]
    c0 = np.maximum(np.ceil(low[:, 0] / h - 0.5), 0).astype(np.int64)
    c1 = np.minimum(np.floor(high[:, 0] / h - 0.5) + 1, nx).astype(np.int64)
    r0 = np.maximum(np.ceil(low[:, 1] / h - 0.5), 0).astype(np.int64)
    r1 = np.minimum(np.floor(high[:, 1] / h - 0.5) + 1, ny).astype(np.int64)
    return np.column_stack([r0, np.maximum(r0, r1), c0, np.maximum(c0, c1)])


def shadowed_cells(grid: GroundGrid, centre: np.ndarray, bodies: Bodies, own: tuple[np.ndarray, np.ndarray],
                   reach: float) -> np.ndarray:
    """The ground cells in the pedestrians' shadows seen from one camera position.

    Only bodies whose nearest point may lie within ``reach`` of the camera
    matter (the rest cast their shadows beyond it), and only the cells of each
    shadow's window (:func:`shadow_windows`) are tested: one segment per cell
    and body, in bounded vectorised chunks.

    Parameters
    ----------
    grid : GroundGrid
    centre : (3,) float
        The camera centre, metres.
    bodies : Bodies
    own : ((k,) int, (k,) int)
        Row and column of each pedestrian's own cell, exempt from its own box.
    reach : float
        ``R(L_max)`` of the camera, metres.

    Returns
    -------
    (m,) int64
        Sorted cell numbers ``row * nx + col`` of the ground cells in a shadow.
    """
    c = np.asarray(centre, dtype=float)
    none = np.zeros(0, dtype=np.int64)
    if not len(bodies.heading):
        return none
    radius = np.linalg.norm(bodies.half, axis=1)
    near = np.flatnonzero(np.linalg.norm(bodies.centre - c, axis=1) - radius <= reach)
    if not len(near):
        return none
    win = shadow_windows(grid, c, Bodies(*(a[near] for a in bodies)), reach)
    width = win[:, 3] - win[:, 2]
    size = (win[:, 1] - win[:, 0]) * width
    if not size.sum():
        return none
    # Every cell of every window, flattened: body k's cells are its window in row-major order.
    which = np.repeat(np.arange(len(near)), size)
    local = np.arange(len(which)) - np.repeat(np.cumsum(size) - size, size)
    rows = win[which, 0] + local // width[which]
    cols = win[which, 2] + local % width[which]
    body = near[which]
    keep = grid.ground[rows, cols] & ~((rows == own[0][body]) & (cols == own[1][body]))
    nx = grid.shape[1]
    flat, body = (rows * nx + cols)[keep], body[keep]
    hit = np.zeros(len(flat), dtype=bool)
    points = grid.cells.reshape(-1, 3)
    chunk = defaults.RAY_CHUNK
    for a in range(0, len(flat), chunk):
        f, b = flat[a:a + chunk], body[a:a + chunk]
        hit[a:a + chunk] = segments_hit_boxes(c, points[f], bodies.centre[b], bodies.heading[b], bodies.half[b])
    return np.unique(flat[hit])


# --------------------------------------------------------------------------
# pedestrians hiding each other
# --------------------------------------------------------------------------

def pedestrians_hidden(centres: np.ndarray, bodies: Bodies) -> np.ndarray:
    """(n_cam, n_ped) bool: the segment from each camera centre to each body's middle passes through another body.

    centres : (n_cam, 3) float, camera centres, metres. A body never hides itself.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    n = len(bodies.heading)
    out = np.zeros((len(centres), n), dtype=bool)
    if n < 2:
        return out
    others = ~np.eye(n, dtype=bool)
    step = max(1, defaults.RAY_CHUNK // (n * n))
    for a in range(0, len(centres), step):
        c = centres[a:a + step, None, None, :]              # (m, 1, 1, 3)
        hit = segments_hit_boxes(c, bodies.centre[None, :, None, :], bodies.centre[None, None, :, :],
                                 bodies.heading[None, None, :], bodies.half[None, None, :, :])  # (m, j, k)
        out[a:a + step] = (hit & others).any(axis=2)
    return out


# --------------------------------------------------------------------------
# the coverage model's line of sight, with the pedestrians' shadows
# --------------------------------------------------------------------------

def pedestrian_visibility(visibility: Visibility, pedestrians: Sequence[Pedestrian], occlude: bool = True,
                          ground_z: np.ndarray | None = None) -> Visibility | OccludedVisibility:
    """The coverage model's line of sight with these pedestrians standing where they are.

    ``visibility`` itself when they occlude nothing (``occlude`` off, the
    scene's ``pedestrians_occlude``, or no pedestrians); otherwise an
    :class:`OccludedVisibility` over it, the bodies on ``ground_z`` (default:
    :meth:`GroundGrid.ground_height` under each, the one rule).
    """
    if not occlude or not len(pedestrians):
        return visibility
    if ground_z is None:
        ground_z = visibility.grid.ground_height(np.array([p.position for p in pedestrians], dtype=float))
    return OccludedVisibility(visibility, pedestrians, ground_z)


class OccludedVisibility:
    """A :class:`~ptz3d.visibility.Visibility` whose answers leave out what pedestrians hide.

    Everything is the site's line of sight (its cache is shared and never
    changed); :meth:`ensure`, :meth:`visible`, :meth:`visible_cells` and
    :meth:`domain` also take out the cells in a pedestrian's shadow
    (:func:`shadowed_cells`), computed per camera position when first asked
    and kept. Any other attribute is the site's.

    Parameters
    ----------
    visibility : Visibility
        The site's line of sight.
    pedestrians : sequence of Pedestrian
        Where they stand now.
    ground_z : (k,) float
        The terrain under each (:attr:`Problem.pedestrian_ground`), metres.
    """

    def __init__(self, visibility: Visibility, pedestrians: Sequence[Pedestrian], ground_z: np.ndarray | float = 0.0):
        self.base = visibility
        self.pedestrians = tuple(pedestrians)
        self.bodies = body_boxes(self.pedestrians, ground_z)
        if self.pedestrians:
            self.own = visibility.grid.cell_of(np.array([p.position for p in self.pedestrians], dtype=float))
        else:
            self.own = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        self._shadows: dict[tuple, np.ndarray] = {}
        self._hidden: dict[tuple, np.ndarray] = {}

    # What the site's line of sight holds, under its own names.
    grid = property(lambda self: self.base.grid)
    raycaster = property(lambda self: self.base.raycaster)
    rho_min = property(lambda self: self.base.rho_min)
    rays_cast = property(lambda self: self.base.rays_cast)

    def __getattr__(self, name: str):
        # Only called for names this class does not define: the site's (cached_bytes, clear_cache, ...).
        if name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    def full_range(self, cam: PTZCamera) -> float:
        return self.base.full_range(cam)

    def range_window(self, cam: PTZCamera) -> tuple[slice, slice]:
        return self.base.range_window(cam)

    # ------------------------------------------------------------------
    # shadows
    # ------------------------------------------------------------------

    def shadows(self, cam: PTZCamera) -> np.ndarray:
        """(m,) int64 sorted cell numbers ``row * nx + col`` in a shadow from the camera's position."""
        reach = self.base.full_range(cam)
        key = (tuple(cam.position), reach)
        found = self._shadows.get(key)
        if found is None:
            found = shadowed_cells(self.grid, cam.center, self.bodies, self.own, reach)
            self._shadows[key] = found
        return found

    def shadow_mask(self, cam: PTZCamera, rows: slice, cols: slice) -> np.ndarray:
        """(h, w) bool: the cells of a window in a shadow from the camera's position."""
        out = np.zeros((rows.stop - rows.start, cols.stop - cols.start), dtype=bool)
        cells = self.shadows(cam)
        if not len(cells) or not out.size:
            return out
        nx = self.grid.shape[1]
        a, b = np.searchsorted(cells, [rows.start * nx, rows.stop * nx])
        r, c = np.divmod(cells[a:b], nx)
        keep = (c >= cols.start) & (c < cols.stop)
        out[r[keep] - rows.start, c[keep] - cols.start] = True
        return out

    def hidden_pedestrians(self, cameras: Sequence[PTZCamera]) -> np.ndarray:
        """(n_cam, n_ped) bool: another pedestrian hides the middle of the pedestrian's body (:func:`pedestrians_hidden`).

        Computed once per camera position and kept (a pedestrian stage asks
        for many poses of a few positions).
        """
        keys = [tuple(c.position) for c in cameras]
        new: dict[tuple, PTZCamera] = {}
        for key, cam in zip(keys, cameras):
            if key not in self._hidden:
                new.setdefault(key, cam)
        if new:
            rows = pedestrians_hidden(np.array([c.center for c in new.values()], dtype=float), self.bodies)
            self._hidden.update(zip(new, rows))
        out = np.zeros((len(cameras), len(self.pedestrians)), dtype=bool)
        for i, key in enumerate(keys):
            out[i] = self._hidden[key]
        return out

    # ------------------------------------------------------------------
    # the interface of Visibility
    # ------------------------------------------------------------------

    def ensure(self, requests: Sequence[Request]) -> list[np.ndarray]:
        """:meth:`Visibility.ensure`, the cells in a shadow taken out."""
        out = self.base.ensure(requests)
        for q, visible in zip(requests, out):
            if visible.any():
                visible &= ~self.shadow_mask(q.camera, q.rows, q.cols)
        return out

    def ensure_cells(self, cameras: Sequence[PTZCamera], which: np.ndarray, rows: np.ndarray,
                     cols: np.ndarray) -> np.ndarray:
        """:meth:`Visibility.ensure_cells`, the cells in a shadow taken out."""
        out = self.base.ensure_cells(cameras, which, rows, cols)
        if not out.any():
            return out
        flat = np.asarray(rows, dtype=np.int64) * self.grid.shape[1] + np.asarray(cols, dtype=np.int64)
        bounds = np.searchsorted(which, np.arange(len(cameras) + 1)).tolist()
        for i, cam in enumerate(cameras):
            a, b = bounds[i], bounds[i + 1]
            if a == b or not out[a:b].any():
                continue
            cells = self.shadows(cam)
            if len(cells):
                k = np.minimum(np.searchsorted(cells, flat[a:b]), len(cells) - 1)
                out[a:b] &= cells[k] != flat[a:b]
        return out

    def visible(self, cam: PTZCamera, rows: slice, cols: slice, need: np.ndarray) -> np.ndarray:
        """:meth:`Visibility.visible`, the cells in a shadow taken out."""
        return self.ensure([Request(cam, rows, cols, need)])[0]

    def visible_cells(self, cam: PTZCamera, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """:meth:`Visibility.visible_cells`, the cells in a shadow taken out."""
        out = self.base.visible_cells(cam, rows, cols)
        cells = self.shadows(cam)
        if len(cells) and out.any():
            rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
            out[out] = ~np.isin(rows[out] * self.grid.shape[1] + cols[out], cells)
        return out

    def domain(self, cam: PTZCamera, radius: float | None = None) -> CameraVisibility:
        """:meth:`Visibility.domain`, the cells in a shadow taken out."""
        d = self.base.domain(cam, radius)
        return CameraVisibility(d.rows, d.cols, d.visible & ~self.shadow_mask(cam, d.rows, d.cols))
