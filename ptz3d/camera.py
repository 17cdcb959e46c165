"""The PTZ camera: intrinsics, pan/tilt/zoom, pose, projection, footprint.

Frames and units (stated once, see ``docs/conventions.md``):

* World: right-handed, metres, x east, y north, z up.
* Pan ``theta``: azimuth of the optical axis, radians, counter-clockwise from +x.
* Tilt ``phi``: depression of the optical axis below the horizon, radians;
  ``pi/2`` looks straight down (nadir), ``0`` at the horizon.
* Zoom ``L``: optical factor, focal length ``f(L) = f(1) * L``.
* Camera frame (the projection's): x right, y down, z forward along the optical
  axis (OpenCV). The OpenGL camera-to-world pose that pyrender uses has x
  right, y up and looks down its -z axis; :func:`pose_opengl` gives it.
* Image: ``width x height`` pixels, u right, v down, continuous coordinates
  with the image spanning ``[0, width] x [0, height]``; the principal point is
  the image centre. Focal length in pixels ``f_px(L) = (width/2) / tan(hfov(L)/2)``.

Everything here is a pure function on arrays; :class:`PTZCamera` is a thin
frozen record that delegates to them.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np
import shapely

from ptz3d import defaults


# --------------------------------------------------------------------------
# intrinsics
# --------------------------------------------------------------------------

def focal_px(hfov1: float, width: int, zoom: float | np.ndarray) -> float | np.ndarray:
    """Focal length in pixels at zoom ``L``: ``(width/2) * L / tan(hfov1/2)``.

    Parameters
    ----------
    hfov1 : float
        Horizontal field of view at zoom 1, radians.
    width : int
        Image width, pixels.
    zoom : float or (n,) float
        Optical zoom factor(s) L.
    """
    return 0.5 * width * np.asarray(zoom, dtype=float) / np.tan(0.5 * hfov1)


def fov(hfov1: float, resolution: tuple[int, int], zoom: float) -> tuple[float, float]:
    """Horizontal and vertical field of view at zoom ``L``, radians.

    ``hfov(L) = 2 atan(tan(hfov1/2) / L)``; square pixels, so
    ``vfov(L) = 2 atan((height/2) / f_px(L))``.
    """
    f = focal_px(hfov1, resolution[0], zoom)
    return 2.0 * float(np.arctan(0.5 * resolution[0] / f)), 2.0 * float(np.arctan(0.5 * resolution[1] / f))


def max_range(hfov1: float, width: int, zoom: float, rho_min: float = defaults.RHO_MIN) -> float:
    """Range limit ``R(L) = f_px(L) / rho_min`` in metres.

    Beyond this distance from the camera centre a point is imaged with fewer
    than ``rho_min`` pixels per metre and does not count as covered.
    """
    return float(focal_px(hfov1, width, zoom)) / rho_min


# --------------------------------------------------------------------------
# extrinsics
# --------------------------------------------------------------------------

def rotation(pan: float, tilt: float) -> np.ndarray:
    """Camera-to-world rotation, columns = camera x (right), y (down), z (forward).

    Parameters
    ----------
    pan, tilt : float
        Radians, see the module header.

    Returns
    -------
    (3, 3) float
        ``R`` such that a direction ``d_cam`` in the camera frame is
        ``R @ d_cam`` in the world frame.
    """
    cp, sp = np.cos(pan), np.sin(pan)
    ct, st = np.cos(tilt), np.sin(tilt)
    # Columns: right = (sin p, -cos p, 0), down = forward x right, forward.
    return np.array([
        [sp, -st * cp, ct * cp],
        [-cp, -st * sp, ct * sp],
        [0.0, -ct, -st],
    ])


def pan_tilt(rot: np.ndarray) -> tuple[float, float]:
    """Pan and tilt (radians) of a camera-to-world rotation made by :func:`rotation`: its inverse.

    The pan comes from the right column ``(sin p, -cos p, 0)``, defined at every
    tilt, nadir included; the tilt from the forward column's z, ``-sin t``.

    Parameters
    ----------
    rot : (3, 3) float
        Columns camera x (right), y (down), z (forward) in the world frame, no roll.

    Returns
    -------
    pan : float
        In ``(-pi, pi]``.
    tilt : float
        In ``[-pi/2, pi/2]``.
    """
    rot = np.asarray(rot, dtype=float)
    pan = math.atan2(rot[0, 0], -rot[1, 0])
    tilt = -math.asin(float(np.clip(rot[2, 2], -1.0, 1.0)))
    return pan, tilt


def pose_opengl(position: np.ndarray, pan: float, tilt: float) -> np.ndarray:
    """4x4 camera-to-world matrix in the OpenGL convention (x right, y up, looks along -z).

    This is the ``pose`` that ``pyrender.Scene.add(camera, pose=...)`` expects.
    """
    r = rotation(pan, tilt)
    pose = np.eye(4)
    pose[:3, 0] = r[:, 0]
    pose[:3, 1] = -r[:, 1]
    pose[:3, 2] = -r[:, 2]
    pose[:3, 3] = position
    return pose


def look_at(position: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """Pan and tilt (radians) that put ``target`` on the optical axis.

    Parameters
    ----------
    position : (3,) float
        Camera centre, world metres.
    target : (3,) float
        Aim point, world metres.

    Returns
    -------
    pan : float
        In ``[0, 2 pi)``; 0 when the target is straight below.
    tilt : float
        In ``[-pi/2, pi/2]``; positive when the target lies below the camera.
    """
    d = np.asarray(target, dtype=float) - np.asarray(position, dtype=float)
    horizontal = float(np.hypot(d[0], d[1]))
    pan = float(np.arctan2(d[1], d[0]) % (2.0 * np.pi)) if horizontal > 0 else 0.0
    tilt = float(np.arctan2(-d[2], horizontal))
    return pan, tilt


def aim_point(position: np.ndarray, pan: float, tilt: float, ground_z: float = 0.0) -> np.ndarray | None:
    """Where the optical axis meets the plane ``z = ground_z``; None if it never does."""
    forward = rotation(pan, tilt)[:, 2]
    height = position[2] - ground_z
    if forward[2] >= 0.0 or height <= 0.0:
        return None
    return np.asarray(position, dtype=float) + forward * (height / -forward[2])


# --------------------------------------------------------------------------
# projection
# --------------------------------------------------------------------------

class Projection(NamedTuple):
    """Result of :func:`project_points`.

    uv : (..., 2) float
        Pixel coordinates (u right, v down); meaningless where ``depth <= 0``.
    depth : (...,) float
        Distance along the optical axis, metres; ``<= 0`` behind the camera.
    """

    uv: np.ndarray
    depth: np.ndarray


def to_camera_frame(points: np.ndarray, position: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World points ``(..., 3)`` to camera-frame coordinates ``(..., 3)`` (x right, y down, z forward).

    Written out term by term, in the order of the batched coverage
    (:func:`ptz3d.coverage.covered_poses`), so that one camera and a batch
    of many give the same bits (a matrix product may round differently).
    """
    d = np.asarray(points, dtype=float) - position
    rot = np.asarray(rot, dtype=float)
    return d[..., 0, None] * rot[0] + d[..., 1, None] * rot[1] + d[..., 2, None] * rot[2]


def project_points(points: np.ndarray, camera: "PTZCamera") -> Projection:
    """Project world points to pixels with the pinhole model.

    ``u = W/2 + f_px * x/z``, ``v = H/2 + f_px * y/z`` for camera-frame ``(x, y, z)``.

    Parameters
    ----------
    points : (..., 3) float
        World metres.
    """
    pts = np.asarray(points, dtype=float)
    if pts.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {pts.shape}")
    p = to_camera_frame(pts, camera.center, camera.rotation)
    z = p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 0.5 * camera.resolution[0] + camera.focal_px * p[..., 0] / z
        v = 0.5 * camera.resolution[1] + camera.focal_px * p[..., 1] / z
    return Projection(np.stack([u, v], axis=-1), z)


def unproject_pixels(uv: np.ndarray, depth: np.ndarray, camera: "PTZCamera") -> np.ndarray:
    """Inverse of :func:`project_points`: pixels ``(..., 2)`` at ``depth`` (metres along the axis) to world ``(..., 3)``."""
    uv = np.asarray(uv, dtype=float)
    depth = np.asarray(depth, dtype=float)
    x = (uv[..., 0] - 0.5 * camera.resolution[0]) / camera.focal_px * depth
    y = (uv[..., 1] - 0.5 * camera.resolution[1]) / camera.focal_px * depth
    p = np.stack([x, y, depth], axis=-1)
    return p @ camera.rotation.T + camera.center


def in_view(points: np.ndarray, camera: "PTZCamera", rho_min: float = defaults.RHO_MIN) -> np.ndarray:
    """Frustum and resolution part of the coverage model, without line of sight.

    True where a point projects inside the image (borders included) and its
    pixel density ``f_px / d`` is at least ``rho_min`` (``d <= R(L)``).
    Testing ``|x| <= z tan(hfov/2)`` is the same as ``0 <= u <= W`` but needs
    no division.

    Parameters
    ----------
    points : (..., 3) float
        World metres.

    Returns
    -------
    (...,) bool
    """
    return in_view_in_frame(to_camera_frame(points, camera.center, camera.rotation), camera, rho_min)


def in_view_in_frame(p: np.ndarray, camera: "PTZCamera", rho_min: float = defaults.RHO_MIN) -> np.ndarray:
    """:func:`in_view` of points already in the camera frame ``(..., 3)`` (x right, y down, z forward)."""
    z = p[..., 2]
    slack = 1.0 + defaults.BORDER_RTOL
    tx = 0.5 * camera.resolution[0] / camera.focal_px * slack
    ty = 0.5 * camera.resolution[1] / camera.focal_px * slack
    r = camera.range(rho_min) * slack
    return (
        (z > 0.0)
        & (np.abs(p[..., 0]) <= z * tx)
        & (np.abs(p[..., 1]) <= z * ty)
        & (p[..., 0] * p[..., 0] + p[..., 1] * p[..., 1] + z * z <= r * r)
    )


def pixel_density(points: np.ndarray, camera: "PTZCamera") -> np.ndarray:
    """Pixels per metre at each point: ``f_px(L) / d``, d the Euclidean distance (metres)."""
    d = np.linalg.norm(np.asarray(points, dtype=float) - camera.center, axis=-1)
    with np.errstate(divide="ignore"):
        return camera.focal_px / d


# --------------------------------------------------------------------------
# ground footprint
# --------------------------------------------------------------------------

def corner_rays(camera: "PTZCamera") -> np.ndarray:
    """World directions ``(4, 3)`` through the image corners (u, v) = (0,0), (W,0), (W,H), (0,H)."""
    w, h = camera.resolution
    f = camera.focal_px
    cam = np.array([[-w / 2, -h / 2, f], [w / 2, -h / 2, f], [w / 2, h / 2, f], [-w / 2, h / 2, f]])
    return cam @ camera.rotation.T


def footprint_polygon(
    camera: "PTZCamera",
    rho_min: float = defaults.RHO_MIN,
    ground_z: float = 0.0,
    arc_segments: int = 512,
) -> shapely.Polygon:
    """The ground region ``z = ground_z`` that the camera covers, ignoring occlusion.

    It is the intersection of four half-planes (where the frustum's side planes
    cut the ground), the half-plane in front of the camera, and the disk where
    the sphere of radius ``R(L)`` cuts the ground (a regular polygon with
    ``arc_segments`` vertices inscribed in it). The result is convex; empty
    when the camera sees no ground in range.
    """
    c = camera.center
    height = c[2] - ground_z
    r = camera.range(rho_min)
    if height >= r or height <= 0.0:
        return shapely.Polygon()
    radius = float(np.sqrt(r * r - height * height))
    angles = np.linspace(0.0, 2.0 * np.pi, arc_segments, endpoint=False)
    poly = np.column_stack([c[0] + radius * np.cos(angles), c[1] + radius * np.sin(angles)])

    rays = corner_rays(camera)
    forward = camera.rotation[:, 2]
    # Inward normals of the side planes through the camera centre; a ground
    # point q is inside when n . (q - c) >= 0. Corners run clockwise in the
    # image (u right, v down), so cross(ray_k, ray_k+1) points inward.
    normals = [np.cross(rays[k], rays[(k + 1) % 4]) for k in range(4)]
    normals.append(forward)
    for n in normals:
        poly = _clip_half_plane(poly, n, c, ground_z)
        if len(poly) < 3:
            return shapely.Polygon()
    return shapely.Polygon(poly)


def _clip_half_plane(poly: np.ndarray, normal: np.ndarray, origin: np.ndarray, ground_z: float) -> np.ndarray:
    """Clip a convex ground polygon ``(k, 2)`` to ``normal . ((x, y, ground_z) - origin) >= 0``.

    One Sutherland-Hodgman step, vectorised over the edges.
    """
    s = normal[0] * (poly[:, 0] - origin[0]) + normal[1] * (poly[:, 1] - origin[1]) + normal[2] * (ground_z - origin[2])
    inside = s >= 0.0
    if inside.all():
        return poly
    if not inside.any():
        return poly[:0]
    nxt = np.roll(np.arange(len(poly)), -1)
    crossing = inside != inside[nxt]
    t = s[crossing] / (s[crossing] - s[nxt][crossing])
    cross_pts = poly[crossing] + t[:, None] * (poly[nxt][crossing] - poly[crossing])
    # Vertex i (if inside) comes before the crossing on edge (i, i+1).
    keys = np.concatenate([np.flatnonzero(inside) * 2.0, np.flatnonzero(crossing) * 2.0 + 1.0])
    pts = np.concatenate([poly[inside], cross_pts])
    return pts[np.argsort(keys, kind="stable")]


# --------------------------------------------------------------------------
# the camera record
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class OnvifMapping:
    """How a camera's ONVIF generic PTZ space relates to ptz3d's pan, tilt and zoom.

    The scene file's optional ``onvif`` table of a camera (degrees there,
    radians here); :mod:`ptz3d.export` does the mapping, and
    ``docs/conventions.md`` ("ONVIF presets") states it and its defaults.

    Attributes
    ----------
    pan_zero : float
        World pan (radians, counter-clockwise from east) of the mechanical pan
        zero; default north.
    pan_sense : int
        +1 when the mechanical pan grows counter-clockwise seen from above
        (like ptz3d's pan), -1 when it grows clockwise (default, like a compass).
    pan_range : (float, float)
        Mechanical pan (radians) mapped to generic x = -1 and +1; default a full turn.
    tilt_sense : int
        +1 when the mechanical tilt grows downward (like ptz3d's tilt), -1 when
        it grows upward (default: an elevation).
    tilt_range : (float, float) or None
        Mechanical tilt (radians) mapped to generic y = -1 and +1; None: the
        camera's own ``tilt_range`` times ``tilt_sense``.
    zoom_range : (float, float) or None
        Zoom factors mapped linearly to generic zoom 0 and 1; None: the camera's own.
    profile : str or None
        The media profile token of the request; None: the camera's name.
    """

    pan_zero: float = math.pi / 2.0
    pan_sense: int = -1
    pan_range: tuple[float, float] = (-math.pi, math.pi)
    tilt_sense: int = -1
    tilt_range: tuple[float, float] | None = None
    zoom_range: tuple[float, float] | None = None
    profile: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "pan_zero", float(self.pan_zero))
        for name in ("pan_range", "tilt_range", "zoom_range"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        for name in ("pan_sense", "tilt_sense"):
            if getattr(self, name) not in (-1, 1):
                raise ValueError(f"onvif {name} must be +1 or -1, got {getattr(self, name)!r}")
            object.__setattr__(self, name, int(getattr(self, name)))
        for name in ("pan_range", "tilt_range", "zoom_range"):
            rng = getattr(self, name)
            if rng is not None and not (len(rng) == 2 and rng[0] < rng[1]):
                raise ValueError(f"onvif {name} must be [min, max] with min < max, got {rng}")
        if self.pan_range[1] - self.pan_range[0] > 2.0 * math.pi + 1e-9:
            raise ValueError(f"onvif pan_range {self.pan_range} spans more than a full turn")


@dataclasses.dataclass(frozen=True)
class PTZCamera:
    """A fixed-position PTZ camera and its current pan, tilt and zoom.

    Angles are radians (the scene file and CLI speak degrees and convert).

    Attributes
    ----------
    name : str
    position : (3,) tuple of float
        Camera centre, world metres.
    pan, tilt : float
        Radians, see the module header.
    zoom : float
        Optical zoom factor, within ``zoom_range``.
    hfov : float
        Horizontal field of view at zoom 1, radians.
    resolution : (int, int)
        (width, height) pixels.
    zoom_range : (float, float)
    tilt_range : (float, float)
        Radians.
    panorama : str or None
        Absolute path of a panorama taken from this position (not read here).
    pano_yaw_offset : float
        Radians.
    onvif : OnvifMapping or None
        The scene file's ``onvif`` table; None when it has none (the defaults apply).
    model : str or None
        The name of the scene's camera model this camera is (``[[camera_models]]``),
        whose lens and ranges it has; None: its own.
    pan_speed, tilt_speed : float
        Radians per second of pan and tilt between presets (:func:`move_time`).
    zoom_time : float
        Seconds from one end of ``zoom_range`` to the other.
    fixed : bool
        A fixed camera (not PTZ): its pan, tilt and zoom are pinned, :meth:`with_ptz`
        returns it unchanged, so no controller moves it (:meth:`pinned` makes one).
    """

    name: str
    position: tuple[float, float, float]
    pan: float = math.radians(defaults.PAN_DEG)
    tilt: float = math.radians(defaults.TILT_DEG)
    zoom: float = defaults.ZOOM
    hfov: float = math.radians(defaults.HFOV_DEG)
    resolution: tuple[int, int] = defaults.RESOLUTION
    zoom_range: tuple[float, float] = defaults.ZOOM_RANGE
    tilt_range: tuple[float, float] = (math.radians(defaults.TILT_RANGE_DEG[0]), math.radians(defaults.TILT_RANGE_DEG[1]))
    panorama: str | None = None      # equirectangular image from this camera's position
    pano_yaw_offset: float = 0.0     # radians, pan of the panorama's centre column
    onvif: OnvifMapping | None = None  # how ONVIF generic PTZ values map to these angles (ptz3d.export)
    model: str | None = None           # the scene's camera model it is, by name
    pan_speed: float = math.radians(defaults.PAN_SPEED_DEG_S)
    tilt_speed: float = math.radians(defaults.TILT_SPEED_DEG_S)
    zoom_time: float = defaults.ZOOM_TIME_S
    fixed: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", tuple(float(v) for v in self.position))
        object.__setattr__(self, "resolution", tuple(int(v) for v in self.resolution))
        object.__setattr__(self, "pan", float(self.pan) % (2.0 * np.pi))
        for name in ("tilt", "zoom", "hfov", "pano_yaw_offset"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "zoom_range", tuple(float(v) for v in self.zoom_range))
        object.__setattr__(self, "tilt_range", tuple(float(v) for v in self.tilt_range))
        if len(self.position) != 3:
            raise ValueError(f"camera {self.name}: position must have 3 values")
        if self.onvif is not None and not isinstance(self.onvif, OnvifMapping):
            raise TypeError(f"camera {self.name}: onvif must be an OnvifMapping, got {type(self.onvif).__name__}")
        for name in ("pan_speed", "tilt_speed", "zoom_time"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"camera {self.name}: {name} must be a positive finite number, got {value}")
            object.__setattr__(self, name, value)
        if not 0.0 < self.hfov < np.pi:
            raise ValueError(f"camera {self.name}: hfov must lie in (0, 180) degrees")
        if not self.zoom_range[0] <= self.zoom <= self.zoom_range[1]:
            raise ValueError(f"camera {self.name}: zoom {self.zoom} outside zoom_range {self.zoom_range}")
        lo, hi = self.tilt_range
        if not lo - 1e-12 <= self.tilt <= hi + 1e-12:
            raise ValueError(
                f"camera {self.name}: tilt {np.rad2deg(self.tilt):g} deg outside tilt_range "
                f"[{np.rad2deg(lo):g}, {np.rad2deg(hi):g}]"
            )

    # derived quantities, computed once per record (it is immutable) -------
    @functools.cached_property
    def center(self) -> np.ndarray:
        """(3,) float, world metres (read-only)."""
        c = np.asarray(self.position, dtype=float)
        c.flags.writeable = False
        return c

    @functools.cached_property
    def rotation(self) -> np.ndarray:
        """(3, 3) camera-to-world rotation, see :func:`rotation` (read-only)."""
        r = rotation(self.pan, self.tilt)
        r.flags.writeable = False
        return r

    @functools.cached_property
    def focal_px(self) -> float:
        return float(focal_px(self.hfov, self.resolution[0], self.zoom))

    @property
    def fov(self) -> tuple[float, float]:
        """(hfov, vfov) at the current zoom, radians."""
        return fov(self.hfov, self.resolution, self.zoom)

    @property
    def pose(self) -> np.ndarray:
        """4x4 OpenGL camera-to-world matrix, see :func:`pose_opengl`."""
        return pose_opengl(self.center, self.pan, self.tilt)

    def range(self, rho_min: float = defaults.RHO_MIN, zoom: float | None = None) -> float:
        """``R(L) = f_px(L) / rho_min``, metres, at the current zoom unless ``zoom`` is given."""
        return max_range(self.hfov, self.resolution[0], self.zoom if zoom is None else zoom, rho_min)

    def aim_point(self, ground_z: float = 0.0) -> np.ndarray | None:
        return aim_point(self.center, self.pan, self.tilt, ground_z)

    def with_ptz(self, pan: float | None = None, tilt: float | None = None, zoom: float | None = None) -> "PTZCamera":
        """A copy with new pan/tilt/zoom (radians); ``None`` keeps the current value. A fixed camera stays as it is."""
        if self.fixed:
            return self
        return dataclasses.replace(
            self,
            pan=self.pan if pan is None else pan,
            tilt=self.tilt if tilt is None else tilt,
            zoom=self.zoom if zoom is None else zoom,
        )

    def pinned(self) -> "PTZCamera":
        """This camera fixed where it points: ``fixed``, and its tilt and zoom ranges the one pose's."""
        return dataclasses.replace(self, fixed=True, tilt_range=(self.tilt, self.tilt), zoom_range=(self.zoom, self.zoom))

    def aimed_at(self, target: np.ndarray, zoom: float | None = None) -> "PTZCamera":
        """A copy whose optical axis passes through ``target``, tilt clamped to ``tilt_range``."""
        pan, tilt = look_at(self.center, target)
        tilt = float(np.clip(tilt, *self.tilt_range))
        return self.with_ptz(pan=pan, tilt=tilt, zoom=zoom)


def move_time(cam: PTZCamera, start: tuple[float, float, float], end: tuple[float, float, float]) -> float:
    """Seconds ``cam`` takes from pose ``start`` to pose ``end`` (each ``(pan, tilt, zoom)``, radians).

    Each axis moves at once at its own speed and the move takes the slowest:
    pan the shorter way round at ``pan_speed``, tilt at ``tilt_speed``, zoom
    through its share of ``zoom_range`` in that share of ``zoom_time`` (0 for
    a fixed lens).
    """
    dpan = abs((end[0] - start[0] + math.pi) % (2.0 * math.pi) - math.pi)
    dtilt = abs(end[1] - start[1])
    lo, hi = cam.zoom_range
    dzoom = abs(end[2] - start[2]) / (hi - lo) if hi > lo else 0.0
    return max(dpan / cam.pan_speed, dtilt / cam.tilt_speed, dzoom * cam.zoom_time)

