"""Pedestrians: where they walk, their proxy body, their box in an image, and its quality.

* Motion: a pedestrian stands at ``position`` at time 0 and, with a ``path``,
  walks from there through its waypoints at ``speed`` (m/s), stopping at the
  last one, or going round (back to ``position``) with ``loop``. Its heading
  is the direction it walks (degrees counter-clockwise from east, like pan);
  a standing pedestrian keeps its own ``heading``.
* Body: an upright box ``width x width x height`` turned to the heading,
  standing on the ground (z = ``ground_z``).
* Box: a detection box ``(u, v, w, h)`` in pixels, ``(u, v)`` its top-left
  corner (u right, v down, the camera model's image frame), as the 2026 paper's
  B = {u, v, w, h}. Arrays of boxes are ``(..., 4)``, NaN where a camera does
  not see the pedestrian. :func:`analytic_boxes` projects the body's corners
  (fast, no occlusion); the render-based source in :mod:`ptz3d.render.boxes`
  counts occlusion.
* Quality (2026 eq. 18-23, DESIGN.md section 4): occupancy
  ``rho = max(w / W, h / H)``, ``Q_pr = logistic(k_pr (rho - rho_0))``; the
  distance ``d`` of the box centre from the image centre over the half
  diagonal, ``Q_pv = 1 / (1 + exp(k_pv (d / d_I - d_0)))``, decreasing away
  from the centre (the paper's text; its printed eq. 22 has the sign flipped);
  ``Q_p = a_pr Q_pr + a_pv Q_pv``. The paper does not give ``a_pr, a_pv``:
  0.5 each keeps Q_p in [0, 1].
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera, to_camera_frame
from ptz3d.scene import Pedestrian

# A box needs every body corner at least this far in front of the camera.
MIN_DEPTH = 0.05


# --------------------------------------------------------------------------
# motion
# --------------------------------------------------------------------------

def _route(p: Pedestrian) -> np.ndarray:
    """(k, 2) the polyline walked: the start, the waypoints, and the start again when looping."""
    pts = [np.asarray(p.position, dtype=float)] + [np.asarray(w, dtype=float) for w in p.path]
    if p.loop and len(pts) > 1:
        pts.append(pts[0])
    route = np.array(pts)
    if len(route) > 1:  # zero-length legs (a path starting at the position) carry no direction
        keep = np.r_[True, np.linalg.norm(np.diff(route, axis=0), axis=1) > 1e-9]
        route = route[keep]
    return route


def at_time(p: Pedestrian, t: float) -> Pedestrian:
    """The pedestrian at time ``t`` seconds: a copy with its position and heading then.

    A copy keeps its name, size and path, so ``at_time(at_time(p, t), s)`` is
    not ``at_time(p, t + s)``; always start from the scene's record.
    """
    route = _route(p)
    if len(route) < 2 or p.speed <= 0.0 or t <= 0.0:
        if len(route) >= 2 and t <= 0.0:
            d = route[1] - route[0]
            return dataclasses.replace(p, heading=math.degrees(math.atan2(d[1], d[0])) % 360.0)
        return p
    legs = np.diff(route, axis=0)
    lengths = np.linalg.norm(legs, axis=1)
    ends = np.cumsum(lengths)
    s = p.speed * t
    if p.loop:
        s = s % ends[-1]
    elif s >= ends[-1]:
        d = legs[-1]
        return dataclasses.replace(p, position=tuple(float(v) for v in route[-1]),
                                   heading=math.degrees(math.atan2(d[1], d[0])) % 360.0)
    k = int(np.searchsorted(ends, s, side="right"))
    k = min(k, len(legs) - 1)
    start = ends[k] - lengths[k]
    pos = route[k] + legs[k] * ((s - start) / lengths[k])
    return dataclasses.replace(p, position=(float(pos[0]), float(pos[1])),
                               heading=math.degrees(math.atan2(legs[k][1], legs[k][0])) % 360.0)


def pedestrians_at(pedestrians: Sequence[Pedestrian], t: float) -> tuple[Pedestrian, ...]:
    """Every pedestrian at time ``t`` (see :func:`at_time`)."""
    return tuple(at_time(p, t) for p in pedestrians)


# --------------------------------------------------------------------------
# body
# --------------------------------------------------------------------------

def body_corners(pedestrians: Sequence[Pedestrian], ground_z: float | np.ndarray = 0.0) -> np.ndarray:
    """(n, 8, 3) world corners of each pedestrian's upright box, turned to its heading.

    ``ground_z`` is the ground height under each pedestrian (scalar or (n,)).
    """
    n = len(pedestrians)
    if n == 0:
        return np.zeros((0, 8, 3))
    pos = np.array([p.position for p in pedestrians], dtype=float)
    half = 0.5 * np.array([p.width for p in pedestrians], dtype=float)
    height = np.array([p.height for p in pedestrians], dtype=float)
    a = np.radians([p.heading for p in pedestrians])
    fwd = np.column_stack([np.cos(a), np.sin(a)]) * half[:, None]
    side = np.column_stack([-np.sin(a), np.cos(a)]) * half[:, None]
    z0 = np.broadcast_to(np.asarray(ground_z, dtype=float), (n,))
    out = np.empty((n, 8, 3))
    k = 0
    for sf in (-1.0, 1.0):
        for ss in (-1.0, 1.0):
            for top in (0.0, 1.0):
                out[:, k, :2] = pos + sf * fwd + ss * side
                out[:, k, 2] = z0 + top * height
                k += 1
    return out


def body_centres(pedestrians: Sequence[Pedestrian], ground_z: float | np.ndarray = 0.0) -> np.ndarray:
    """(n, 3) the middle of each body, half its height above the ground."""
    if not pedestrians:
        return np.zeros((0, 3))
    pos = np.array([p.position for p in pedestrians], dtype=float)
    z = np.asarray(ground_z, dtype=float) + 0.5 * np.array([p.height for p in pedestrians])
    return np.column_stack([pos, np.broadcast_to(z, (len(pedestrians),))])


# --------------------------------------------------------------------------
# boxes
# --------------------------------------------------------------------------

class BoxSource(Protocol):
    """Where pedestrian boxes come from: a callable giving ``(n_cameras, n_pedestrians, 4)``.

    ``(u, v, w, h)`` per camera and pedestrian, NaN where the camera does not
    see it. The scene supplies the mesh and ground; a detector adapter may
    render images and detect in them. ``time`` (seconds) is the moment shown,
    which poses the rendered walkers (their gait); the pedestrians passed
    already stand where they are then.
    """

    def __call__(self, cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian],
                 ground_z: float | np.ndarray = 0.0, time: float = 0.0) -> np.ndarray: ...


def projected_extents(cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian],
                      ground_z: float | np.ndarray = 0.0) -> np.ndarray:
    """Each body's projected corners' bounding box, not clipped: ``(n_cam, n_ped, 4)`` ``(u0, v0, u1, v1)`` pixels.

    NaN where a corner lies no more than ``MIN_DEPTH`` in front of the camera.
    """
    corners = body_corners(pedestrians, ground_z).reshape(-1, 3)
    out = np.full((len(cameras), len(pedestrians), 4), np.nan)
    if not len(pedestrians):
        return out
    for i, cam in enumerate(cameras):
        p = to_camera_frame(corners, cam.center, cam.rotation).reshape(len(pedestrians), 8, 3)
        z = p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = 0.5 * cam.resolution[0] + cam.focal_px * p[..., 0] / z
            v = 0.5 * cam.resolution[1] + cam.focal_px * p[..., 1] / z
        front = z.min(axis=1) > MIN_DEPTH
        out[i, front] = np.column_stack([u.min(axis=1), v.min(axis=1), u.max(axis=1), v.max(axis=1)])[front]
    return out


def analytic_boxes(cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian],
                   ground_z: float | np.ndarray = 0.0) -> np.ndarray:
    """Each body's projected corners' bounding box, clipped to the image: ``(n_cam, n_ped, 4)``.

    No occlusion: a pedestrian behind a building still gets its box (pair
    this with the coverage model's line of sight, or use the render source).
    NaN where a corner lies behind the camera or the box misses the image.
    """
    extents = projected_extents(cameras, pedestrians, ground_z)
    out = np.full(extents.shape, np.nan)
    for i, cam in enumerate(cameras):
        w, h = cam.resolution
        u0, v0, u1, v1 = np.clip(extents[i], 0.0, [w, h, w, h]).T
        with np.errstate(invalid="ignore"):
            ok = (u1 > u0) & (v1 > v0)                      # False where the extent is NaN (behind the camera)
        out[i, ok] = np.column_stack([u0, v0, u1 - u0, v1 - v0])[ok]
    return out


# --------------------------------------------------------------------------
# quality (2026 eq. 18-23)
# --------------------------------------------------------------------------

def _image_wh(image_size) -> tuple[np.ndarray, np.ndarray]:
    size = np.asarray(image_size, dtype=float)
    return size[..., 0], size[..., 1]


def occupancy(boxes: np.ndarray, image_size) -> np.ndarray:
    """rho (eq. 18): ``max(w / W, h / H)``; NaN boxes give NaN."""
    W, H = _image_wh(image_size)
    return np.maximum(boxes[..., 2] / W, boxes[..., 3] / H)


def resolution_quality(boxes: np.ndarray, image_size, k_pr: float = defaults.K_PR, rho_0: float = defaults.RHO_0) -> np.ndarray:
    """Q_pr (eq. 19): logistic in the occupancy, 0 where there is no box."""
    q = 1.0 / (1.0 + np.exp(-k_pr * (occupancy(boxes, image_size) - rho_0)))
    return np.nan_to_num(q, nan=0.0)


def centre_distance(boxes: np.ndarray, image_size) -> np.ndarray:
    """d / d_I (eq. 20-21): box centre to image centre over the half diagonal, in [0, 1]."""
    W, H = _image_wh(image_size)
    du = boxes[..., 0] + 0.5 * boxes[..., 2] - 0.5 * W
    dv = boxes[..., 1] + 0.5 * boxes[..., 3] - 0.5 * H
    return np.hypot(du, dv) / (0.5 * np.hypot(W, H))


def view_quality(boxes: np.ndarray, image_size, k_pv: float = defaults.K_PV, d_0: float = defaults.D_0) -> np.ndarray:
    """Q_pv (eq. 22, decreasing away from the centre): 0 where there is no box."""
    q = 1.0 / (1.0 + np.exp(k_pv * (centre_distance(boxes, image_size) - d_0)))
    return np.nan_to_num(q, nan=0.0)


def pedestrian_quality(boxes: np.ndarray, image_size, a_pr: float = defaults.ALPHA_PR, a_pv: float = defaults.ALPHA_PV,
                       **params: float) -> np.ndarray:
    """Q_p (eq. 23) = a_pr Q_pr + a_pv Q_pv; 0 where there is no box.

    ``params`` passes ``k_pr, rho_0`` and ``k_pv, d_0`` on to the two terms.
    """
    q_r = resolution_quality(boxes, image_size, **{k: v for k, v in params.items() if k in ("k_pr", "rho_0")})
    q_v = view_quality(boxes, image_size, **{k: v for k, v in params.items() if k in ("k_pv", "d_0")})
    q = a_pr * q_r + a_pv * q_v
    return np.where(np.isnan(boxes[..., 0]), 0.0, q)


def camera_pedestrian_quality(cameras: Sequence[PTZCamera], boxes: np.ndarray, **params: float) -> np.ndarray:
    """(n_cam, n_ped) Q_p of every pedestrian in every camera (each camera's own image size)."""
    sizes = np.array([c.resolution for c in cameras], dtype=float).reshape(-1, 1, 2)
    return pedestrian_quality(boxes, sizes, **params)


def best_cameras(quality: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each pedestrian, the camera with the highest Q_p and that Q_p (-1 and 0 if none sees it)."""
    if quality.size == 0:
        return np.full(quality.shape[1:], -1), np.zeros(quality.shape[1:])
    best = quality.argmax(axis=0)
    q = quality.max(axis=0)
    return np.where(q > 0.0, best, -1), q


def zoom_for_box(box: np.ndarray, image_size, zoom: float, zoom_range: tuple[float, float]) -> float | np.ndarray:
    """Eq. 32: ``floor(min(W / w, H / h) * L_cur)``, clamped to the zoom range.

    The zoom that makes the box fill the image along its tighter side. A
    missing box keeps the current zoom. One box ``(4,)`` gives a float; boxes
    ``(..., 4)`` give an array of their zooms.
    """
    b = np.asarray(box, dtype=float)
    W, H = _image_wh(image_size)
    ok = ~np.isnan(b[..., 0]) & (b[..., 2] > 0) & (b[..., 3] > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        best = np.clip(np.floor(np.minimum(W / b[..., 2], H / b[..., 3]) * zoom), *zoom_range)
    out = np.where(ok, best, float(zoom))
    return float(out) if out.ndim == 0 else out
