"""Equirectangular panoramas: perspective views out of them, and stitched back in.

A panorama taken from a camera's position shows everything the PTZ camera can
see from there. :func:`extract_view` cuts out the image the camera would take
at a given pan, tilt and zoom; :func:`stitch` goes the other way and blends
perspective images at known poses (a rendered cube map, say) into a panorama.
The projection is :mod:`ptz3d.camera`'s, the one source of truth:
:func:`ptz3d.camera.rotation` and :func:`ptz3d.camera.focal_px`.

Frames and units
----------------
* World: x east, y north, z up. Pan = azimuth counter-clockwise from +x,
  tilt = depression below the horizon (``pi/2`` straight down, negative looks
  up); radians throughout.
* Camera frame: x right, y down, z forward; ``rotation(pan, tilt)`` is the
  camera-to-world rotation whose columns are right, down, forward.
* Perspective image ``w x h``: continuous pixel coordinates, the image spans
  ``[0, w] x [0, h]``, pixel (column i, row j) has its centre at
  ``(i + 0.5, j + 0.5)``, principal point ``(w/2, h/2)``, square pixels,
  ``f_px = (w/2) / tan(hfov/2)``. A camera-frame ray through ``(u, v)`` is
  ``((u - w/2)/f_px, (v - h/2)/f_px, 1)``.
* Equirectangular panorama ``W x H`` (array ``(H, W)`` or ``(H, W, C)``),
  360 x 180 degrees, ``W == 2 H`` (one pixel of slack). Continuous
  coordinates ``x in [0, W)``, ``y in [0, H)``; pixel (c, r) has its centre at
  ``(c + 0.5, r + 0.5)``. ``yaw_offset`` is the world pan that the centre
  column ``x = W/2`` looks at; moving right in the image turns clockwise seen
  from above::

      pan(x)       = yaw_offset - 2 pi (x - W/2) / W
      elevation(y) = pi/2 - pi y / H          (top row up; tilt = -elevation)
      direction    = (cos e cos p, cos e sin p, sin e)
                   = rotation(pan, -elevation)[:, 2]

Relation to py360convert
------------------------
``py360convert.e2p(e_img, fov_deg=(hf, vf), u_deg, v_deg, out_hw=(h, w))``
(version 1.0.4) looks at::

    pan  = yaw_offset - radians(u_deg)      (u_deg + to the right of the centre)
    tilt = -radians(v_deg)                  (v_deg + up)

Verified by experiment (``tests/test_panorama.py``): on a panorama whose
values are their own coordinates, e2p's bilinear output equals
:func:`perspective_map` within 1e-4 px (tested at 1e-2 px) at several pans,
tilts, zooms and yaw offsets; with ``u_deg`` negated it is off by 100 to 650
pixels.

Its panorama pixel centres are ours: it samples pixel index
``(u / 2 pi + 0.5) W - 0.5``, i.e. continuous ``x = (u / 2 pi + 0.5) W``, no
offset. Its perspective grid is not: ``linspace(-tan(hf/2), tan(hf/2), w)``
puts the *centres* of the edge pixels on the field-of-view edge, where ptz3d
puts the image *edges* there (edge centres half a pixel inside). Its focal
length is therefore ``((w - 1)/2) / tan(hf/2)`` instead of ``(w/2) / tan(hf/2)``:
half a pixel at the image border, 0.08 % in scale at w = 1280, and enough to
drop the PSNR between the two to 28 dB (a 480 x 360 view of a 4096 x 2048 photograph).
To get exactly ptz3d's rays pass ``hf = 2 atan((w - 1) / (2 f_px))`` and
``vf = 2 atan((h - 1) / (2 f_px))``; :func:`e2p_kwargs` does (PSNR then
78-100 dB, the rest is rounding). The two also differ in the outermost half
row of the panorama: py360convert pads across the pole (the row rolled by
W/2), ptz3d clamps to the edge row.

Performance
-----------
No per-pixel Python. A map is separable in the view's pixel grid: the world
ray through ``(u, v)`` is ``R @ (a_u, b_v, 1)`` with ``a, b`` the 1-D pixel
offsets over ``f_px`` (cached per ``(w, h, f_px)``), so each ray component is
one multiply-add of a broadcast row and column, float32; the full ray grid is
never built. Complete maps are cached, bounded (:data:`MAP_CACHE_SIZE`),
keyed on (panorama size, rotation bytes, focal length, image size, yaw).
Sampling gathers whole pixels (all channels as one ``void`` item) from the
panorama itself with flat int32 ``np.take`` indices, wrapping columns and
clamping rows in the index arithmetic instead of in a padded copy (a copy of a
4096 x 2048 RGB panorama costs about as much as sampling a 1280 x 960 view),
and blends in float32. Work goes in chunks of :data:`CHUNK_PX` pixels whose
temporaries are reused (fresh large arrays cost page faults comparable to the
arithmetic), over :data:`THREADS` threads (numpy releases the GIL in these
loops): within the view for :func:`extract_view`, over views for
:func:`extract_views`, over blocks of panorama rows for :func:`stitch`.
"""

from __future__ import annotations

import functools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera, focal_px, pan_tilt, rotation

# Worker threads. On a 2-core machine 2 threads made a batch of 20 views 1.6x
# faster than 1, and a single view about 1.1x (its map is built serially).
THREADS = max(1, min(4, os.cpu_count() or 1))
# Pixels per work chunk: small enough that a chunk's temporaries stay in cache
# and are reused (fresh large arrays cost page faults: 16k-64k measured best).
CHUNK_PX = 32768
# Complete (map_x, map_y) pairs kept: 8 MB each at 1280 x 960.
MAP_CACHE_SIZE = 16
# A panorama may be one pixel off 2:1 (odd heights, rounding in exporters).
ASPECT_SLACK_PX = 1
# Feather weight (pixels) of a pano pixel exactly on an image border, so that
# a pixel seen only on the border of one view still gets that view's colour.
FEATHER_FLOOR_PX = 1e-3


class Pinhole(NamedTuple):
    """A perspective view: orientation and intrinsics, no position.

    rotation : (3, 3) float
        Camera-to-world; columns right, down, forward (world frame).
    focal_px : float
        Focal length, pixels.
    size : (int, int)
        (width, height), pixels.
    """

    rotation: np.ndarray
    focal_px: float
    size: tuple[int, int]


# --------------------------------------------------------------------------
# views and validation
# --------------------------------------------------------------------------

def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def pinhole(pan: float, tilt: float, zoom: float = 1.0, hfov: float = math.radians(defaults.HFOV_DEG),
            size: tuple[int, int] = defaults.RESOLUTION) -> Pinhole:
    """The view of a camera at ``(pan, tilt, zoom)``.

    Parameters
    ----------
    pan, tilt : float
        Radians, see the module header.
    zoom : float
        Optical zoom factor, > 0; ``f_px = (w/2) zoom / tan(hfov/2)``.
    hfov : float
        Horizontal field of view at zoom 1, radians, in (0, pi).
    size : (int, int)
        (width, height), pixels.
    """
    pan, tilt, zoom, hfov = (_finite(n, v) for n, v in (("pan", pan), ("tilt", tilt), ("zoom", zoom), ("hfov", hfov)))
    if zoom <= 0.0:
        raise ValueError(f"zoom must be > 0, got {zoom}")
    if not 0.0 < hfov < math.pi:
        raise ValueError(f"hfov must lie in (0, pi) radians, got {hfov}")
    w, h = _check_size("size", size)
    return Pinhole(rotation(pan, tilt), float(focal_px(hfov, w, zoom)), (w, h))


def pinhole_of(camera: PTZCamera) -> Pinhole:
    """The view of a :class:`~ptz3d.camera.PTZCamera` at its current pan, tilt and zoom."""
    return Pinhole(np.array(camera.rotation), float(camera.focal_px), tuple(int(v) for v in camera.resolution))


def e2p_kwargs(view: Pinhole, yaw_offset: float = 0.0) -> dict[str, Any]:
    """Arguments of ``py360convert.e2p`` that sample exactly ``view``'s rays (no roll).

    ``fov_deg`` is corrected for py360convert's edge-centred pixel grid (see the
    module header); ``u_deg`` is wrapped to [-180, 180).

    Returns
    -------
    dict
        ``fov_deg``, ``u_deg``, ``v_deg``, ``out_hw``: pass as ``e2p(img, **kw)``.
    """
    w, h, f, rot = _check_view(view)
    pan, tilt = pan_tilt(rot)
    u_deg = (math.degrees(_finite("yaw_offset", yaw_offset) - pan) + 180.0) % 360.0 - 180.0
    return {
        "fov_deg": (math.degrees(2.0 * math.atan((w - 1) / (2.0 * f))), math.degrees(2.0 * math.atan((h - 1) / (2.0 * f)))),
        "u_deg": u_deg,
        "v_deg": -math.degrees(tilt),
        "out_hw": (h, w),
    }


def _check_size(name: str, size) -> tuple[int, int]:
    if len(size) != 2:
        raise ValueError(f"{name} must be (width, height), got {size!r}")
    w, h = (int(v) for v in size)
    if w <= 0 or h <= 0 or (w, h) != tuple(size):
        raise ValueError(f"{name} must be two positive integers (width, height), got {size!r}")
    return w, h


def _check_pano_size(pano_size) -> tuple[int, int]:
    """``(W, H)`` of a 360 x 180 degree panorama, or ValueError."""
    W, H = _check_size("pano_size", pano_size)
    if abs(W - 2 * H) > ASPECT_SLACK_PX:
        raise ValueError(f"an equirectangular panorama must be 2:1 (width == 2 * height), got width x height = {W} x {H}")
    return W, H


def _check_pano(pano: np.ndarray) -> tuple[int, int]:
    if pano.ndim not in (2, 3):
        raise ValueError(f"pano must have shape (H, W) or (H, W, C), got {pano.shape}")
    if pano.dtype.kind not in "uif":
        raise ValueError(f"pano must hold numbers, got dtype {pano.dtype}")
    H, W = pano.shape[:2]
    if abs(W - 2 * H) > ASPECT_SLACK_PX:
        raise ValueError(f"an equirectangular panorama must be 2:1 (W == 2 H), got shape {pano.shape}")
    return W, H


def _check_view(view: Pinhole) -> tuple[int, int, float, np.ndarray]:
    rot = np.asarray(view.rotation, dtype=float)
    if rot.shape != (3, 3) or not np.isfinite(rot).all():
        raise ValueError(f"view.rotation must be a finite (3, 3) matrix, got {rot.shape}")
    f = float(view.focal_px)
    if not (math.isfinite(f) and f > 0.0):
        raise ValueError(f"view.focal_px must be finite and > 0, got {f}")
    w, h = _check_size("view.size", view.size)
    return w, h, f, rot


# --------------------------------------------------------------------------
# panorama coordinates
# --------------------------------------------------------------------------

def equirect_coords(directions: np.ndarray, pano_size: tuple[int, int],
                    yaw_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Continuous panorama coordinates of world directions.

    ``x = W/2 - (pan - yaw_offset) W / (2 pi)`` wrapped to ``[0, W)``,
    ``y = (pi/2 - elevation) H / pi``.

    Parameters
    ----------
    directions : (..., 3) float
        World directions (x east, y north, z up), any non-zero length.
    pano_size : (int, int)
        (W, H) of the panorama, W == 2 H.
    yaw_offset : float
        World pan of the centre column, radians.

    Returns
    -------
    x, y : (...,) float
        float32 for float32 input, else float64.
    """
    W, H = _check_pano_size(pano_size)
    yaw = _finite("yaw_offset", yaw_offset)
    d = np.asarray(directions)
    if d.shape[-1:] != (3,):
        raise ValueError(f"directions must have shape (..., 3), got {d.shape}")
    d = d.astype(np.result_type(d.dtype, np.float32), copy=False)
    # Turn by -yaw first so atan2's cut at +-pi falls on the panorama's edge x = 0.
    c, s = math.cos(yaw), math.sin(yaw)
    rel = np.arctan2(d[..., 1] * c - d[..., 0] * s, d[..., 0] * c + d[..., 1] * s)
    x = _wrap(np.asarray(W / 2 - rel * (W / (2 * np.pi))), W)
    y = (np.pi / 2 - np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1]))) * (H / np.pi)
    return x, np.asarray(y, dtype=x.dtype)


def _wrap(x: np.ndarray, W: int) -> np.ndarray:
    """``x`` in ``[-W, 2W)`` folded into ``[0, W)`` in place (cheaper than np.mod)."""
    x[x >= W] -= W
    x[x < 0] += W
    # A tiny negative float can round to W when W is added.
    x[x >= W] = 0
    return x


def equirect_directions(pano_size: tuple[int, int], yaw_offset: float = 0.0) -> np.ndarray:
    """Unit world directions of the panorama's pixel centres.

    Parameters
    ----------
    pano_size : (int, int)
        (W, H), W == 2 H.
    yaw_offset : float
        World pan of the centre column, radians.

    Returns
    -------
    (H, W, 3) float64
        Row r, column c looks along elevation ``pi/2 - pi (r + 0.5)/H`` and pan
        ``yaw_offset - 2 pi (c + 0.5 - W/2)/W``.
    """
    W, H = _check_pano_size(pano_size)
    cp, sp, ce, se = _pano_trig(W, H, _finite("yaw_offset", yaw_offset), np.float64)
    out = np.empty((H, W, 3))
    out[..., 0] = ce[:, None] * cp
    out[..., 1] = ce[:, None] * sp
    out[..., 2] = se[:, None]
    return out


def _pano_trig(W: int, H: int, yaw: float, dtype) -> tuple[np.ndarray, ...]:
    """cos/sin of the column pans (W,) and row elevations (H,) at pixel centres."""
    pan = yaw - 2.0 * np.pi * (np.arange(W) + 0.5 - W / 2) / W
    elev = np.pi / 2 - np.pi * (np.arange(H) + 0.5) / H
    return tuple(a.astype(dtype) for a in (np.cos(pan), np.sin(pan), np.cos(elev), np.sin(elev)))


# --------------------------------------------------------------------------
# perspective maps
# --------------------------------------------------------------------------

@functools.lru_cache(maxsize=64)
def _pixel_offsets(w: int, h: int, focal: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame ray offsets of the pixel centres, ``((i + 0.5 - w/2)/f, (j + 0.5 - h/2)/f)``.

    The ray grid is their outer combination ``(a_i, b_j, 1)``; it is never
    materialised (see :func:`_compute_map`). Read-only (cached).
    """
    a = ((np.arange(w) + 0.5 - w / 2) / focal).astype(np.float32)
    b = ((np.arange(h) + 0.5 - h / 2) / focal).astype(np.float32)
    a.flags.writeable = b.flags.writeable = False
    return a, b


def perspective_map(pano_size: tuple[int, int], view: Pinhole,
                    yaw_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Where each pixel centre of ``view`` lands in the panorama.

    Parameters
    ----------
    pano_size : (int, int)
        (W, H), W == 2 H.
    view : Pinhole
    yaw_offset : float
        World pan of the panorama's centre column, radians.

    Returns
    -------
    map_x, map_y : (h, w) float32
        Continuous panorama coordinates, ``map_x in [0, W)``, ``map_y in [0, H]``;
        read-only (cached, bounded by :data:`MAP_CACHE_SIZE`).
    """
    W, H = _check_pano_size(pano_size)
    w, h, f, rot = _check_view(view)
    return _cached_map(W, H, rot.tobytes(), f, w, h, _finite("yaw_offset", yaw_offset))


@functools.lru_cache(maxsize=MAP_CACHE_SIZE)
def _cached_map(W: int, H: int, rot_bytes: bytes, focal: float, w: int, h: int,
                yaw: float) -> tuple[np.ndarray, np.ndarray]:
    map_x, map_y = _compute_map(W, H, np.frombuffer(rot_bytes).reshape(3, 3), focal, w, h, yaw)
    map_x.flags.writeable = map_y.flags.writeable = False
    return map_x, map_y


def _compute_map(W: int, H: int, rot: np.ndarray, focal: float, w: int, h: int,
                 yaw: float) -> tuple[np.ndarray, np.ndarray]:
    a, b = _pixel_offsets(w, h, focal)
    c, s = math.cos(yaw), math.sin(yaw)
    # Turning the world by -yaw puts atan2's cut at +-pi on the panorama edge.
    r = (np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ rot).astype(np.float32)
    map_x = np.empty((h, w), np.float32)
    map_y = np.empty((h, w), np.float32)
    rows = max(1, CHUNK_PX // w)
    for j in range(0, h, rows):
        bj = b[j:j + rows, None]
        # World ray R @ (a, b, 1): per component a column term plus a row term.
        X, Y, Z = (a * r[k, 0] + (bj * r[k, 1] + r[k, 2]) for k in range(3))
        mx, my = map_x[j:j + rows], map_y[j:j + rows]
        np.arctan2(Y, X, out=mx)
        mx *= np.float32(-W / (2 * np.pi))
        mx += np.float32(W / 2)
        np.arctan2(Z, np.hypot(X, Y), out=my)
        my *= np.float32(-H / np.pi)
        my += np.float32(H / 2)
    _wrap(map_x, W)
    return map_x, map_y


# --------------------------------------------------------------------------
# sampling
# --------------------------------------------------------------------------

def _pixels(image: np.ndarray) -> tuple[np.ndarray, int]:
    """``image`` (H, W[, C]) as a flat (H*W,) array of whole pixels, and C.

    Each pixel is one ``void`` item holding all its channels, so a single
    ``np.take`` gathers a colour pixel.
    """
    image = np.ascontiguousarray(image)
    channels = image.shape[2] if image.ndim == 3 else 1
    flat = image.reshape(image.shape[0] * image.shape[1], channels)
    return flat.view(np.dtype((np.void, channels * image.dtype.itemsize))).reshape(-1), channels


def _work_dtype(dtype: np.dtype) -> type:
    return np.float64 if dtype == np.float64 else np.float32


class _Scratch:
    """Work arrays reused from one chunk (and view) to the next.

    A fresh large array costs page faults about as much as the arithmetic done
    on it, so each thread keeps one scratch and works in chunks of
    :data:`CHUNK_PX`; a buffer grows when a larger one is asked for.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def __call__(self, name: str, shape: tuple[int, ...], dtype) -> np.ndarray:
        """An uninitialised array of ``shape`` and ``dtype``, valid until ``name`` is asked for again."""
        size = math.prod(shape)
        a = self._arrays.get(name)
        if a is None or a.dtype != dtype or a.size < size:
            a = self._arrays[name] = np.empty(size, dtype)
        return a[:size].reshape(shape)


def _bilinear(pixels: np.ndarray, dtype: np.dtype, channels: int, width: int, height: int,
              x: np.ndarray, y: np.ndarray, wrap: bool, scratch: _Scratch | None = None) -> np.ndarray:
    """Bilinear samples at continuous coordinates (pixel centres at +0.5).

    Parameters
    ----------
    pixels : (height * width,) void
        From :func:`_pixels`.
    dtype : numpy dtype
        The image's.
    x, y : (n,) float
        ``x in [0, width]``; ``y`` anything (rows clamp to the edge).
    wrap : bool
        Columns wrap around (panorama) or clamp to the edge (image).
    scratch : _Scratch, optional
        Where the work arrays live; the result is one of them, valid until the
        scratch's next use.

    Returns
    -------
    (n, channels) float32 (float64 for float64 input)
    """
    s = _Scratch() if scratch is None else scratch
    n = x.size
    work = _work_dtype(dtype)
    # int32 indices gather faster than int64; only huge images need int64.
    index = np.int32 if width * height < 2**31 else np.intp
    fx, fy, xi, yi = (s(k, (n,), work) for k in ("fx", "fy", "xi", "yi"))
    x0, x1, y0, y1, flat = (s(k, (n,), index) for k in ("x0", "x1", "y0", "y1", "flat"))
    # With c = coordinate + 0.5 >= 0, the integer part is floor(c): the right
    # (lower) neighbour's index; one less is the left (upper) one.
    np.add(x, 0.5, out=fx)
    np.modf(fx, out=(fx, xi))
    np.clip(y, 0.0, height, out=fy)
    fy += 0.5
    np.modf(fy, out=(fy, yi))
    np.copyto(x1, xi, casting="unsafe")
    np.copyto(y1, yi, casting="unsafe")
    np.subtract(x1, 1, out=x0)
    np.subtract(y1, 1, out=y0)
    if wrap:
        x0[x0 < 0] += width
        x1[x1 >= width] -= width
    else:
        np.maximum(x0, 0, out=x0)
        np.minimum(x1, width - 1, out=x1)
    np.maximum(y0, 0, out=y0)
    np.minimum(y1, height - 1, out=y1)
    y0 *= width
    y1 *= width
    got = s("got", (n,), pixels.dtype)

    def corner(row: np.ndarray, col: np.ndarray, name: str) -> np.ndarray:
        np.add(row, col, out=flat)
        np.take(pixels, flat, out=got)
        out = s(name, (n, channels), work)
        np.copyto(out, got.view(dtype).reshape(n, channels))
        return out

    wx, wy = fx[:, None], fy[:, None]
    # Lerp along x on the top and the bottom row, then along y.
    top, right = corner(y0, x0, "top"), corner(y0, x1, "right")
    right -= top
    right *= wx
    top += right
    bottom, right = corner(y1, x0, "bottom"), corner(y1, x1, "right")
    right -= bottom
    right *= wx
    bottom += right
    bottom -= top
    bottom *= wy
    top += bottom
    return top


def _to_dtype(values: np.ndarray, dtype: np.dtype, out: np.ndarray) -> None:
    """Write blended ``values`` (overwritten) into ``out`` of ``dtype``, rounding integers half up."""
    if dtype.kind in "ui":
        info = np.iinfo(dtype)
        values += 0.5
        np.floor(values, out=values)
        np.clip(values, info.min, info.max, out=values)
    np.copyto(out, values, casting="unsafe")


def _sample_into(out: np.ndarray, pixels: np.ndarray, dtype: np.dtype, channels: int, W: int, H: int,
                 map_x: np.ndarray, map_y: np.ndarray, threads: int, scratch: _Scratch | None = None) -> None:
    """Sample the panorama at flat maps into ``out`` (n, channels).

    Chunks of :data:`CHUNK_PX` go round-robin to ``threads`` workers, each with
    its own scratch (``scratch`` itself when ``threads == 1``).
    """
    starts = range(0, map_x.size, CHUNK_PX)
    threads = max(1, min(threads, len(starts)))

    def worker(k: int, scratch: _Scratch | None = None) -> None:
        scratch = _Scratch() if scratch is None else scratch
        for start in starts[k::threads]:
            s = slice(start, start + CHUNK_PX)
            values = _bilinear(pixels, dtype, channels, W, H, map_x[s], map_y[s], True, scratch)
            _to_dtype(values, dtype, out[s])

    if threads == 1:
        worker(0, scratch)
    else:
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(worker, range(threads)))


def sample_equirect(pano: np.ndarray, map_x: np.ndarray, map_y: np.ndarray) -> np.ndarray:
    """Bilinear samples of a panorama at continuous coordinates.

    Columns wrap around (no seam at x = 0 / W); rows clamp to the top and
    bottom rows.

    Parameters
    ----------
    pano : (H, W) or (H, W, C) array, W == 2 H
        Any numeric dtype.
    map_x, map_y : (...) float
        Continuous panorama coordinates (pixel centres at +0.5), same shape,
        finite; ``map_x`` is taken modulo W.

    Returns
    -------
    (...) or (..., C) array of ``pano.dtype``
        Integers rounded to nearest.
    """
    W, H = _check_pano(pano)
    map_x, map_y = np.asarray(map_x), np.asarray(map_y)
    if map_x.shape != map_y.shape:
        raise ValueError(f"map_x and map_y must have the same shape, got {map_x.shape} and {map_y.shape}")
    work = _work_dtype(pano.dtype)
    mx = map_x.astype(work).reshape(-1)
    my = map_y.astype(work).reshape(-1)
    if not (np.isfinite(mx).all() and np.isfinite(my).all()):
        raise ValueError("map_x and map_y must be finite")
    if mx.size and (mx.min() < 0 or mx.max() >= W):
        mx = np.mod(mx, W)
        mx[mx >= W] = 0
    pixels, channels = _pixels(pano)
    out = np.empty((mx.size, channels), pano.dtype)
    _sample_into(out, pixels, pano.dtype, channels, W, H, mx, my, THREADS)
    return out.reshape(map_x.shape + pano.shape[2:])


def extract_view(pano: np.ndarray, view: Pinhole, yaw_offset: float = 0.0) -> np.ndarray:
    """The image ``view`` takes of the panorama.

    Parameters
    ----------
    pano : (H, W) or (H, W, C) array, W == 2 H
    view : Pinhole
    yaw_offset : float
        World pan of the panorama's centre column, radians.

    Returns
    -------
    (h, w) or (h, w, C) array of ``pano.dtype``
    """
    return extract_views(pano, [view], yaw_offset)[0]


def extract_views(pano: np.ndarray, views: Sequence[Pinhole], yaw_offset: float = 0.0) -> list[np.ndarray]:
    """:func:`extract_view` for many views of one panorama.

    The panorama is validated and laid out for gathering once; views are
    spread over :data:`THREADS` threads, each reusing its work arrays across
    its views (a single view is split into chunks over the threads instead).
    Results equal :func:`extract_view`'s exactly.

    Returns
    -------
    list of (h, w) or (h, w, C) arrays of ``pano.dtype``, one per view
    """
    W, H = _check_pano(pano)
    pixels, channels = _pixels(pano)
    views = list(views)
    for v in views:
        _check_view(v)

    def one(view: Pinhole, threads: int, scratch: _Scratch | None = None) -> np.ndarray:
        map_x, map_y = perspective_map((W, H), view, yaw_offset)
        w, h = view.size
        out = np.empty((w * h, channels), pano.dtype)
        _sample_into(out, pixels, pano.dtype, channels, W, H, map_x.reshape(-1), map_y.reshape(-1), threads, scratch)
        return out.reshape((h, w) + pano.shape[2:])

    if len(views) <= 1 or THREADS <= 1:
        return [one(v, THREADS) for v in views]
    results: list[np.ndarray] = [None] * len(views)  # type: ignore[list-item]

    def worker(k: int) -> None:
        # Every THREADS-th view, with this thread's own scratch reused across them.
        scratch = _Scratch()
        for i in range(k, len(views), THREADS):
            results[i] = one(views[i], 1, scratch)

    with ThreadPoolExecutor(THREADS) as pool:
        list(pool.map(worker, range(THREADS)))
    return results


def clear_caches() -> None:
    """Forget cached pixel offsets and maps (for cold-start timings)."""
    _pixel_offsets.cache_clear()
    _cached_map.cache_clear()


# --------------------------------------------------------------------------
# stitching
# --------------------------------------------------------------------------

def _row_band(rot: np.ndarray, focal: float, w: int, h: int, H: int) -> tuple[int, int]:
    """Panorama rows ``[r0, r1)`` that a view's frustum can reach.

    The elevation extremes of a frustum lie on its border (sampled densely
    here) unless it contains the zenith or the nadir.
    """
    n = 256
    t = np.linspace(0.0, 1.0, n)
    u = np.concatenate([t * w, np.full(n, w), (1 - t) * w, np.zeros(n)])
    v = np.concatenate([np.zeros(n), t * h, np.full(n, h), (1 - t) * h])
    rays = np.column_stack([(u - w / 2) / focal, (v - h / 2) / focal, np.ones_like(u)]) @ rot.T
    elev = np.arctan2(rays[:, 2], np.hypot(rays[:, 0], rays[:, 1]))
    lo, hi = float(elev.min()), float(elev.max())
    tx, ty = w / (2 * focal), h / (2 * focal)
    for sign in (1.0, -1.0):
        x, y, z = sign * rot[2]  # the zenith (nadir) in the camera frame
        if z > 0 and abs(x) <= z * tx and abs(y) <= z * ty:
            lo, hi = (lo, np.pi / 2) if sign > 0 else (-np.pi / 2, hi)
    # Two rows of margin for the border sampling.
    r0 = int(np.floor((np.pi / 2 - hi) * H / np.pi)) - 2
    r1 = int(np.ceil((np.pi / 2 - lo) * H / np.pi)) + 2
    return max(r0, 0), min(r1, H)


class _Source(NamedTuple):
    """One image of a stitch, ready to sample."""

    pixels: np.ndarray      # (h * w,) void, see _pixels
    dtype: np.dtype
    w: int
    h: int
    focal: float
    rot: np.ndarray         # (3, 3) float32, camera-to-world
    rows: tuple[int, int]   # panorama rows [r0, r1) it can reach


def stitch(images: Sequence[np.ndarray], views: Sequence[Pinhole], pano_size: tuple[int, int],
           yaw_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Blend perspective images taken at known views into a panorama.

    A panorama pixel is covered where its direction (pixel centre) projects
    inside some image, ``0 <= u <= w`` and ``0 <= v <= h``, in front of that
    camera (``z > 0``). Its colour is the bilinear sample of every image that
    covers it, weighted by the feather ``min(u, w - u, v, h - v)`` (pixels to
    the nearest image border), so that seams between overlapping images do not
    show. Uncovered pixels are 0: nothing is invented.

    The panorama is filled in blocks of rows, spread over :data:`THREADS`
    threads; a view only visits the rows its frustum can reach.

    Parameters
    ----------
    images : sequence of (h, w) or (h, w, C) arrays
        One per view, all with the same channels; values in [0, 255].
    views : sequence of Pinhole
        ``views[k].size == (w, h)`` of ``images[k]``.
    pano_size : (int, int)
        (W, H) of the panorama, W == 2 H.
    yaw_offset : float
        World pan of the panorama's centre column, radians.

    Returns
    -------
    pano : (H, W) or (H, W, C) uint8
        Same trailing shape as the images.
    covered : (H, W) bool
    """
    W, H = _check_pano_size(pano_size)
    yaw = _finite("yaw_offset", yaw_offset)
    images, views = list(images), list(views)
    if not images or len(images) != len(views):
        raise ValueError(f"stitch needs one image per view and at least one, got {len(images)} images and {len(views)} views")
    trailing = np.shape(images[0])[2:]
    sources = []
    for k, (img, view) in enumerate(zip(images, views)):
        img = np.asarray(img)
        w, h, f, rot = _check_view(view)
        if img.ndim not in (2, 3) or img.shape[:2] != (h, w):
            raise ValueError(f"images[{k}] has shape {img.shape}, but views[{k}].size is (width, height) = {(w, h)}")
        if img.shape[2:] != trailing:
            raise ValueError(f"images[{k}] has shape {img.shape}, unlike images[0]: the channels must agree")
        if img.dtype.kind not in "uif":
            raise ValueError(f"images[{k}] must hold numbers, got dtype {img.dtype}")
        sources.append(_Source(_pixels(img)[0], img.dtype, w, h, f, rot.astype(np.float32), _row_band(rot, f, w, h, H)))
    channels = trailing[0] if trailing else 1
    cp, sp, ce, se = _pano_trig(W, H, yaw, np.float32)
    out = np.zeros((H, W, channels), np.uint8)
    covered = np.zeros((H, W), bool)
    rows = max(1, CHUNK_PX // W)
    blocks = range(0, H, rows)

    def fill(r0: int, s: _Scratch) -> None:
        r1 = min(r0 + rows, H)
        acc = s("acc", ((r1 - r0) * W, channels), np.float32)
        weight = s("weight", ((r1 - r0) * W,), np.float32)
        acc.fill(0.0)
        weight.fill(0.0)
        for src in sources:
            if src.rows[1] <= r0 or src.rows[0] >= r1:
                continue
            w, h, f, R = src.w, src.h, np.float32(src.focal), src.rot
            # Camera frame of the block's directions, d @ R, separable in rows and columns.
            X, Y, Z = ((ce[r0:r1, None] * (R[0, k] * cp + R[1, k] * sp)[None, :]
                        + (se[r0:r1] * R[2, k])[:, None]).reshape(-1) for k in range(3))
            inside = (Z > 0) & (np.abs(X) <= Z * np.float32(w / (2 * src.focal))) \
                & (np.abs(Y) <= Z * np.float32(h / (2 * src.focal)))
            idx = np.flatnonzero(inside)
            if not idx.size:
                continue
            z = Z[idx]
            u = np.clip(np.float32(w / 2) + f * X[idx] / z, 0, w)
            v = np.clip(np.float32(h / 2) + f * Y[idx] / z, 0, h)
            feather = np.minimum(np.minimum(u, w - u), np.minimum(v, h - v))
            np.maximum(feather, FEATHER_FLOOR_PX, out=feather)
            colour = _bilinear(src.pixels, src.dtype, channels, w, h, u, v, False, s)
            colour *= feather[:, None]
            acc[idx] += colour
            weight[idx] += feather
        hit = weight > 0
        covered[r0:r1] = hit.reshape(r1 - r0, W)
        blended = acc[hit] / weight[hit][:, None]
        blended += 0.5
        np.clip(blended, 0, 255, out=blended)
        out[r0:r1].reshape(-1, channels)[hit] = blended

    def worker(k: int) -> None:
        s = _Scratch()
        for r0 in blocks[k::THREADS]:
            fill(r0, s)

    if THREADS <= 1:
        worker(0)
    else:
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(worker, range(THREADS)))
    return out.reshape((H, W) + trailing), covered
