"""The coverage model: which ground samples each camera covers.

A ground sample X_j is covered by camera i (X_j in X_ci) when all three hold,
each inclusive at its border (DESIGN.md section 3):

1. X_j projects inside the image (``0 <= u <= W``, ``0 <= v <= H``, in front);
2. the line of sight from the camera centre to X_j is not blocked by the mesh;
3. the pixel density ``f_px(L) / d`` at X_j is at least ``rho_min``, i.e.
   ``d <= R(L) = f_px(L) / rho_min``.

:func:`covered_samples` is the one function every metric, controller and plot
calls. It is range-culled: per camera it only looks at the grid cells inside
the bounding box of its ground footprint (the frustum's ground section clipped
by the range sphere), so its cost grows with the samples in view, not with the
size of the scene.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera, in_view, in_view_in_frame, to_camera_frame
from ptz3d.grid import GroundGrid
from ptz3d.visibility import Request, Visibility


class Coverage(NamedTuple):
    """Which samples each camera covers.

    indices : tuple of (k_i,) int64
        For camera i, the sorted sample numbers of X_ci.
    counts : (N,) int64
        For each sample, how many cameras cover it.
    """

    indices: tuple[np.ndarray, ...]
    counts: np.ndarray

    @property
    def covered(self) -> np.ndarray:
        """(N,) bool, samples covered by at least one camera."""
        return self.counts > 0

    @property
    def overlapped(self) -> np.ndarray:
        """(N,) bool, samples covered by two or more cameras."""
        return self.counts > 1

    @classmethod
    def from_indices(cls, indices: tuple[np.ndarray, ...] | list[np.ndarray], n_samples: int) -> "Coverage":
        """Build the counts from per-camera covered sets X_ci (sorted sample numbers)."""
        indices = tuple(indices)
        if indices:
            counts = np.bincount(np.concatenate(indices), minlength=n_samples).astype(np.int64, copy=False)
        else:
            counts = np.zeros(n_samples, dtype=np.int64)
        return cls(indices, counts)


def footprint_window(cam: PTZCamera, grid: GroundGrid, rho_min: float = defaults.RHO_MIN) -> tuple[slice, slice]:
    """Grid window that holds every sample the camera can cover now.

    A covered sample lies in the image's pyramid no deeper than ``R(L)`` (its
    distance is at most ``R(L)``, and depth never exceeds distance), and its
    height lies between the grid's lowest and highest ground. The window is
    the bounding box of that truncated pyramid within that slab of heights (a
    convex set: the box of its vertices and of its edges' crossings of the two
    planes), narrowed to the box of the range sphere. It also holds a camera
    that looks above the horizon to what it sees before the range ends.
    """
    c = cam.center
    r = cam.range(rho_min)
    lo, hi = grid.height_range
    w, h = cam.resolution
    # A hair wider and deeper than exact, like the inclusive tests of the model.
    grow = 1.0 + 10.0 * defaults.BORDER_RTOL
    tx, ty, depth = grow * 0.5 * w / cam.focal_px, grow * 0.5 * h / cam.focal_px, grow * r
    # Eight numbers per corner are cheaper in plain floats than in small numpy arrays.
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = cam.rotation.tolist()
    cx, cy, cz = float(c[0]), float(c[1]), float(c[2])
    corners = [(cx, cy, cz)]                                         # the apex, then the base at depth R
    for sx, sy in ((-tx, -ty), (tx, -ty), (tx, ty), (-tx, ty)):
        corners.append((cx + depth * (r00 * sx + r01 * sy + r02), cy + depth * (r10 * sx + r11 * sy + r12),
                        cz + depth * (r20 * sx + r21 * sy + r22)))
    points = [(x, y) for x, y, z in corners if lo <= z <= hi]
    for a, b in ((0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1)):
        (ax, ay, az), (bx, by, bz) = corners[a], corners[b]
        if az == bz:
            continue
        for plane in (lo, hi):
            t = (plane - az) / (bz - az)
            if 0.0 <= t <= 1.0:
                points.append((ax + t * (bx - ax), ay + t * (by - ay)))
    if not points:
        return slice(0, 0), slice(0, 0)
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    xmin, xmax = max(cx - r, min(xs)), min(cx + r, max(xs))
    ymin, ymax = max(cy - r, min(ys)), min(cy + r, max(ys))
    # Widen by a hair so that a sample exactly on a border is not lost to rounding.
    pad = 1e-9 * max(1.0, r)
    return grid.window(xmin - pad, xmax + pad, ymin - pad, ymax + pad)


class CameraCoverage(NamedTuple):
    """X_ci of one camera and where its samples lie in the camera's frame.

    indices : (k,) int64
        Sorted sample numbers.
    frame : (k, 3) float
        The same samples in the camera frame (x right, y down, z forward), metres;
        for quality terms that would otherwise transform them again.
    """

    indices: np.ndarray
    frame: np.ndarray


def covered_in_frames(
    cameras: Sequence[PTZCamera],
    grid: GroundGrid,
    visibility: Visibility,
    rho_min: float | None = None,
) -> list[CameraCoverage]:
    """The samples each camera covers (the three tests above), with their camera-frame coordinates.

    The image and range tests run first, on the camera's footprint window;
    line of sight is then asked only for the cells that pass them, for every
    camera in one batch of rays (:meth:`Visibility.ensure`).
    """
    rho = _check_rho(visibility, rho_min)
    requests, frames = [], []
    for cam in cameras:
        rows, cols = footprint_window(cam, grid, rho)
        p = to_camera_frame(grid.window_points(rows, cols), cam.center, cam.rotation)
        need = grid.ground[rows, cols] & in_view_in_frame(p, cam, rho)
        requests.append(Request(cam, rows, cols, need))
        frames.append(p)
    out = []
    for q, p, visible in zip(requests, frames, visibility.ensure(requests)):
        # Row-major order of the window is increasing sample number: already sorted.
        out.append(CameraCoverage(grid.index[q.rows, q.cols][visible], p[visible]))
    return out


def covered_in_frame(cam: PTZCamera, grid: GroundGrid, visibility: Visibility, rho_min: float | None = None) -> CameraCoverage:
    """:func:`covered_in_frames` of one camera."""
    return covered_in_frames([cam], grid, visibility, rho_min)[0]


def covered_by_camera(
    cam: PTZCamera,
    grid: GroundGrid,
    visibility: Visibility,
    rho_min: float | None = None,
    cull: bool = True,
) -> np.ndarray:
    """Sorted sample numbers X_ci that one camera covers (the three tests above).

    ``cull=False`` tests every sample of the grid instead of the footprint
    window; the result is identical (the benchmark and the tests use it as the
    reference).
    """
    if not cull:
        rho = _check_rho(visibility, rho_min)
        rows, cols = slice(0, grid.shape[0]), slice(0, grid.shape[1])
        need = grid.ground & in_view(grid.cells.reshape(-1, 3), cam, rho).reshape(grid.shape)
        return grid.index[visibility.visible(cam, rows, cols, need)]
    return covered_in_frame(cam, grid, visibility, rho_min).indices


def _check_rho(visibility: Visibility, rho_min: float | None) -> float:
    rho = visibility.rho_min if rho_min is None else rho_min
    if rho < visibility.rho_min:
        raise ValueError(f"rho_min {rho} is below the visibility's {visibility.rho_min}: its range culling would miss samples")
    return rho


def covered_samples(
    cameras: Sequence[PTZCamera],
    grid: GroundGrid,
    visibility: Visibility,
    rho_min: float | None = None,
    cull: bool = True,
) -> Coverage:
    """The coverage model for a whole network: X_ci for every camera, and the counts.

    Parameters
    ----------
    cameras : sequence of PTZCamera
    grid : GroundGrid
    visibility : Visibility
        Cached line of sight for the grid (cast here where not known yet).
    rho_min : float, optional
        Minimum pixel density, px/m; defaults to the visibility's.
    cull : bool
        Restrict each camera's work to its footprint window (default).
    """
    if cull:
        indices = [v.indices for v in covered_in_frames(cameras, grid, visibility, rho_min)]
    else:
        indices = [covered_by_camera(c, grid, visibility, rho_min, cull=False) for c in cameras]
    return Coverage.from_indices(indices, grid.n_samples)
