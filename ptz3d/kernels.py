"""Compiled inner loops of the coverage model (numba), each with the numpy code it replaces.

Three loops run millions of times in a solve and cost more in numpy's
per-operation overhead and temporaries than in arithmetic:

* :func:`windows`: each pose's footprint window (:func:`ptz3d.coverage.footprint_windows`);
* :func:`window_cells`: the image and range tests of every cell of every
  pose's footprint window (the first two tests of :mod:`ptz3d.coverage`);
* :func:`row_sums`: each candidate's sum of its samples' values (the gains of
  a camera's candidate grid, :mod:`ptz3d.control.candidate_store`).

Each has a numpy version that gives the same bits: the same operations in
the same order (no fused multiply-add, sums in sample order), and the tests
compare the two. numba compiles on first use and caches the machine code
beside this file; without numba (or with ``PTZ3D_KERNELS=numpy`` in the
environment) the numpy versions run.
"""

from __future__ import annotations

import functools
import os

import numpy as np

ENV_VAR = "PTZ3D_KERNELS"


@functools.cache
def _numba():
    """The numba module, or None when it is not installed or ``PTZ3D_KERNELS=numpy`` asks for numpy."""
    if os.environ.get(ENV_VAR, "").strip().lower() == "numpy":
        return None
    try:
        import numba
    except ImportError:
        return None
    return numba


def compiled() -> bool:
    """Whether the compiled kernels run (else the numpy versions)."""
    return _numba() is not None


# --------------------------------------------------------------------------
# the image and range tests of window cells
# --------------------------------------------------------------------------

def window_cells_numpy(win, center, rot, focal, size, rho, slack, ground, xs, ys, height):
    """The window cells that pass the image and range tests: ``(pose, cell, px, py, pz)``.

    Parameters
    ----------
    win : (m, 4) int64
        Each pose's window ``(row0, row1, col0, col1)``.
    center, rot, focal, size : arrays of :class:`ptz3d.coverage.PoseArrays`
    rho : float
        Density of the range test, px/m.
    slack : float
        ``1 + BORDER_RTOL``: every test inclusive by a hair.
    ground : (ny * nx,) bool
    xs, ys : (nx,), (ny,) float
        Cell centres.
    height : (ny * nx,) float

    Returns
    -------
    pose, cell : (k,) int64
        Pose number and flat cell number ``row * nx + col``; by pose, then row-major.
    px, py, pz : (k,) float
        The cell in the pose's camera frame, metres.
    """
    nx = len(xs)
    size_w = win[:, 3] - win[:, 2]
    sizes = (win[:, 1] - win[:, 0]) * size_w
    m = len(sizes)
    pose = np.repeat(np.arange(m), sizes)
    local = np.arange(len(pose)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    row = np.repeat(win[:, 0], sizes) + local // np.repeat(size_w, sizes)
    col = np.repeat(win[:, 2], sizes) + local % np.repeat(size_w, sizes)
    cell = row * nx + col
    on = ground[cell]
    pose, cell, row, col = pose[on], cell[on], row[on], col[on]
    counts = np.bincount(pose, minlength=m)
    # Term by term, as ptz3d.camera.to_camera_frame has them.
    dx = xs[col] - np.repeat(center[:, 0], counts)
    dy = ys[row] - np.repeat(center[:, 1], counts)
    dz = height[cell] - np.repeat(center[:, 2], counts)
    px, py, pz = (dx * np.repeat(rot[:, 0, j], counts) + dy * np.repeat(rot[:, 1, j], counts)
                  + dz * np.repeat(rot[:, 2, j], counts) for j in range(3))
    # The tests of ptz3d.camera.in_view_in_frame, with each pose's own bounds.
    tx = np.repeat(0.5 * size[:, 0] / focal * slack, counts)
    ty = np.repeat(0.5 * size[:, 1] / focal * slack, counts)
    r = np.repeat(focal / rho * slack, counts)
    keep = (pz > 0.0) & (np.abs(px) <= pz * tx) & (np.abs(py) <= pz * ty) & (px * px + py * py + pz * pz <= r * r)
    return pose[keep], cell[keep], px[keep], py[keep], pz[keep]


def _window_cells_loops(win, center, rot, focal, size, rho, slack, ground, xs, ys, height):
    """:func:`window_cells_numpy` as loops, for numba to compile (the same operations in the same order)."""
    nx = len(xs)
    total = 0
    for k in range(len(win)):
        total += (win[k, 1] - win[k, 0]) * (win[k, 3] - win[k, 2])
    pose = np.empty(total, np.int64)
    cell = np.empty(total, np.int64)
    px = np.empty(total)
    py = np.empty(total)
    pz = np.empty(total)
    n = 0
    for k in range(len(win)):
        cx, cy, cz = center[k, 0], center[k, 1], center[k, 2]
        r00, r01, r02 = rot[k, 0, 0], rot[k, 0, 1], rot[k, 0, 2]
        r10, r11, r12 = rot[k, 1, 0], rot[k, 1, 1], rot[k, 1, 2]
        r20, r21, r22 = rot[k, 2, 0], rot[k, 2, 1], rot[k, 2, 2]
        tx = 0.5 * size[k, 0] / focal[k] * slack
        ty = 0.5 * size[k, 1] / focal[k] * slack
        r = focal[k] / rho * slack
        rr = r * r
        for row in range(win[k, 0], win[k, 1]):
            dy = ys[row] - cy
            for col in range(win[k, 2], win[k, 3]):
                c = row * nx + col
                if not ground[c]:
                    continue
                dx = xs[col] - cx
                dz = height[c] - cz
                z = dx * r02 + dy * r12 + dz * r22
                if not z > 0.0:
                    continue
                x = dx * r00 + dy * r10 + dz * r20
                if not abs(x) <= z * tx:
                    continue
                y = dx * r01 + dy * r11 + dz * r21
                if not (abs(y) <= z * ty and x * x + y * y + z * z <= rr):
                    continue
                pose[n], cell[n], px[n], py[n], pz[n] = k, c, x, y, z
                n += 1
    return pose[:n], cell[:n], px[:n], py[:n], pz[:n]


@functools.cache
def _window_cells_compiled():
    return _numba().njit(cache=True, nogil=True)(_window_cells_loops)


def window_cells(win, center, rot, focal, size, rho, slack, ground, xs, ys, height):
    """:func:`window_cells_numpy`, compiled when numba is there."""
    if not compiled() or not len(win):
        return window_cells_numpy(win, center, rot, focal, size, rho, slack, ground, xs, ys, height)
    f = _window_cells_compiled()
    return f(np.ascontiguousarray(win, dtype=np.int64), np.ascontiguousarray(center, dtype=float),
             np.ascontiguousarray(rot, dtype=float), np.ascontiguousarray(focal, dtype=float),
             np.ascontiguousarray(size, dtype=float), float(rho), float(slack), ground, xs, ys, height)


# --------------------------------------------------------------------------
# sums per row of a compressed incidence
# --------------------------------------------------------------------------

def row_sums_numpy(indptr: np.ndarray, local: np.ndarray, value: np.ndarray) -> np.ndarray:
    """(k,) ``sum(value[local[indptr[r]:indptr[r + 1]]])`` for each row r, in element order (a ``bincount``)."""
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    return np.bincount(rows, weights=value[local], minlength=len(indptr) - 1)


def _row_sums_loops(indptr, local, value):
    out = np.zeros(len(indptr) - 1)
    for r in range(len(indptr) - 1):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += value[local[k]]
        out[r] = s
    return out


@functools.cache
def _row_sums_compiled():
    return _numba().njit(cache=True, nogil=True)(_row_sums_loops)


def row_sums(indptr: np.ndarray, local: np.ndarray, value: np.ndarray) -> np.ndarray:
    """:func:`row_sums_numpy`, compiled when numba is there."""
    if not compiled():
        return row_sums_numpy(indptr, local, value)
    return _row_sums_compiled()(indptr, local, np.ascontiguousarray(value, dtype=float))


# --------------------------------------------------------------------------
# footprint windows
# --------------------------------------------------------------------------

def _windows_loops(center, rot, focal, size, rho, grow, lo, hi, interval, nx, ny):
    """:func:`ptz3d.coverage.footprint_windows` as loops over the poses (see its docstring for the geometry)."""
    n = len(focal)
    out = np.zeros((n, 4), np.int64)
    sx = np.array([-1.0, 1.0, 1.0, -1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0])
    ea = np.array([0, 0, 0, 0, 1, 2, 3, 4])
    eb = np.array([1, 2, 3, 4, 2, 3, 4, 1])
    corners = np.empty((5, 3))
    for k in range(n):
        r = focal[k] / rho
        tx = grow * 0.5 * size[k, 0] / focal[k]
        ty = grow * 0.5 * size[k, 1] / focal[k]
        depth = grow * r
        for a in range(3):
            corners[0, a] = center[k, a]
        for q in range(4):
            x, y = tx * sx[q], ty * sy[q]
            for a in range(3):
                corners[q + 1, a] = center[k, a] + depth * (rot[k, a, 0] * x + rot[k, a, 1] * y + rot[k, a, 2])
        xmin, xmax, ymin, ymax = np.inf, -np.inf, np.inf, -np.inf
        for q in range(5):
            if lo <= corners[q, 2] <= hi:
                xmin, xmax = min(xmin, corners[q, 0]), max(xmax, corners[q, 0])
                ymin, ymax = min(ymin, corners[q, 1]), max(ymax, corners[q, 1])
        for e in range(8):
            az, bz = corners[ea[e], 2], corners[eb[e], 2]
            if az == bz:
                continue
            for plane in (lo, hi):
                t = (plane - az) / (bz - az)
                if 0.0 <= t <= 1.0:
                    x = corners[ea[e], 0] + t * (corners[eb[e], 0] - corners[ea[e], 0])
                    y = corners[ea[e], 1] + t * (corners[eb[e], 1] - corners[ea[e], 1])
                    xmin, xmax, ymin, ymax = min(xmin, x), max(xmax, x), min(ymin, y), max(ymax, y)
        if xmin > xmax:
            continue                                   # no corner in the slab: sees no ground
        pad = 1e-9 * max(1.0, r)
        xmin, xmax = max(center[k, 0] - r, xmin) - pad, min(center[k, 0] + r, xmax) + pad
        ymin, ymax = max(center[k, 1] - r, ymin) - pad, min(center[k, 1] + r, ymax) + pad
        c0 = max(np.ceil(xmin / interval - 0.5), 0.0)
        c1 = min(np.floor(xmax / interval - 0.5) + 1.0, nx)
        r0 = max(np.ceil(ymin / interval - 0.5), 0.0)
        r1 = min(np.floor(ymax / interval - 0.5) + 1.0, ny)
        out[k, 0], out[k, 1] = int(r0), int(max(r0, r1))
        out[k, 2], out[k, 3] = int(c0), int(max(c0, c1))
    return out


def windows_numpy(center, rot, focal, size, rho, grow, lo, hi, interval, nx, ny) -> np.ndarray:
    """:func:`_windows_loops` in array operations over every pose at once: (n, 4) int ``(row0, row1, col0, col1)``."""
    n = len(focal)
    r = focal / rho
    tx, ty = grow * 0.5 * size[:, 0] / focal, grow * 0.5 * size[:, 1] / focal
    rays = np.empty((n, 4, 3))                       # camera frame, through the image corners, depth 1
    rays[:, :, 0] = tx[:, None] * _CORNER_SIGNS[:, 0]
    rays[:, :, 1] = ty[:, None] * _CORNER_SIGNS[:, 1]
    rays[:, :, 2] = 1.0
    corners = np.empty((n, 5, 3))                    # the apex, then the base at depth R
    corners[:, 0] = center
    corners[:, 1:] = center[:, None] + (grow * r)[:, None, None] * np.matmul(rays, rot.transpose(0, 2, 1))
    z = corners[:, :, 2]
    a, b = corners[:, _EDGES[:, 0]], corners[:, _EDGES[:, 1]]           # (n, 8, 3)
    dz = (b[..., 2] - a[..., 2])[..., None]
    planes = np.array([lo, hi])
    with np.errstate(divide="ignore", invalid="ignore"):   # edges parallel to the planes cross nowhere
        t = (planes - a[..., 2, None]) / dz                              # (n, 8, 2)
        cross = (dz != 0.0) & (t >= 0.0) & (t <= 1.0)
        xs = np.concatenate([corners[:, :, 0], (a[..., 0, None] + t * (b[..., 0] - a[..., 0])[..., None]).reshape(n, -1)], 1)
        ys = np.concatenate([corners[:, :, 1], (a[..., 1, None] + t * (b[..., 1] - a[..., 1])[..., None]).reshape(n, -1)], 1)
    ok = np.concatenate([(lo <= z) & (z <= hi), cross.reshape(n, -1)], axis=1)
    pad = 1e-9 * np.maximum(1.0, r)
    xmin = np.maximum(center[:, 0] - r, np.where(ok, xs, np.inf).min(axis=1)) - pad
    xmax = np.minimum(center[:, 0] + r, np.where(ok, xs, -np.inf).max(axis=1)) + pad
    ymin = np.maximum(center[:, 1] - r, np.where(ok, ys, np.inf).min(axis=1)) - pad
    ymax = np.minimum(center[:, 1] + r, np.where(ok, ys, -np.inf).max(axis=1)) + pad
    with np.errstate(invalid="ignore"):
        c0 = np.maximum(np.ceil(xmin / interval - 0.5), 0.0)
        c1 = np.minimum(np.floor(xmax / interval - 0.5) + 1.0, nx)
        r0 = np.maximum(np.ceil(ymin / interval - 0.5), 0.0)
        r1 = np.minimum(np.floor(ymax / interval - 0.5) + 1.0, ny)
    out = np.column_stack([r0, np.maximum(r0, r1), c0, np.maximum(c0, c1)])
    out[~ok.any(axis=1)] = 0                         # no corner in the slab: sees no ground
    return out.astype(np.int64)


# The image corners (u, v) = (0, 0), (W, 0), (W, H), (0, H) as signs of x and y in the camera frame,
# and the pyramid's edges: apex to each base corner, then around the base.
_CORNER_SIGNS = np.array([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
_EDGES = np.array([(0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1)])


@functools.cache
def _windows_compiled():
    return _numba().njit(cache=True, nogil=True)(_windows_loops)


def windows(center, rot, focal, size, rho, grow, lo, hi, interval, nx, ny) -> np.ndarray:
    """The footprint windows of :func:`ptz3d.coverage.footprint_windows`, compiled when numba is there."""
    if not compiled() or not len(focal):
        return windows_numpy(np.asarray(center, dtype=float), np.asarray(rot, dtype=float),
                             np.asarray(focal, dtype=float), np.asarray(size, dtype=float), float(rho), float(grow),
                             float(lo), float(hi), float(interval), int(nx), int(ny))
    return _windows_compiled()(np.ascontiguousarray(center, dtype=float), np.ascontiguousarray(rot, dtype=float),
                               np.ascontiguousarray(focal, dtype=float), np.ascontiguousarray(size, dtype=float),
                               float(rho), float(grow), float(lo), float(hi), float(interval), int(nx), int(ny))
