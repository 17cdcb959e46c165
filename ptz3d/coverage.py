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

from ptz3d import defaults, kernels
from ptz3d.camera import PTZCamera, focal_px, in_view
from ptz3d.grid import GroundGrid
from ptz3d.visibility import Visibility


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


class PoseArrays(NamedTuple):
    """Camera poses as arrays, for the batched coverage (one row per pose).

    center : (n, 3) float
        World metres.
    rotation : (n, 3, 3) float
        Camera-to-world (:func:`ptz3d.camera.rotation`).
    focal : (n,) float
        f_px at the pose's zoom.
    size : (n, 2) float
        Image width and height, pixels.
    """

    center: np.ndarray
    rotation: np.ndarray
    focal: np.ndarray
    size: np.ndarray

    @classmethod
    def of_cameras(cls, cameras: Sequence[PTZCamera]) -> "PoseArrays":
        """The poses of the cameras as they stand."""
        n = len(cameras)
        center = np.array([c.position for c in cameras], dtype=float).reshape(n, 3)
        rot = np.array([c.rotation for c in cameras], dtype=float).reshape(n, 3, 3)
        focal = np.array([c.focal_px for c in cameras], dtype=float)
        size = np.array([c.resolution for c in cameras], dtype=float).reshape(n, 2)
        return cls(center, rot, focal, size)

    @classmethod
    def of_poses(cls, cam: PTZCamera, poses: np.ndarray) -> "PoseArrays":
        """One camera at each ``(pan, tilt, zoom)`` of ``poses`` ((m, 3), radians), as
        ``cam.with_ptz(*pose)`` would stand, without building m records."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        m = len(poses)
        pan, tilt = np.mod(poses[:, 0], 2.0 * np.pi), poses[:, 1]
        cp, sp, ct, st = np.cos(pan), np.sin(pan), np.cos(tilt), np.sin(tilt)
        rot = np.empty((m, 3, 3))
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 0, 2] = sp, -st * cp, ct * cp
        rot[:, 1, 0], rot[:, 1, 1], rot[:, 1, 2] = -cp, -st * sp, ct * sp
        rot[:, 2, 0], rot[:, 2, 1], rot[:, 2, 2] = 0.0, -ct, -st
        focal = focal_px(cam.hfov, cam.resolution[0], poses[:, 2])
        center = np.broadcast_to(cam.center, (m, 3))
        return cls(center, rot, np.asarray(focal, dtype=float).reshape(m), np.broadcast_to(
            np.asarray(cam.resolution, dtype=float), (m, 2)))


def footprint_windows(poses: PoseArrays, grid: GroundGrid, rho_min: float = defaults.RHO_MIN) -> np.ndarray:
    """(n, 4) int ``(row0, row1, col0, col1)``: the grid window that holds every sample each pose can cover now.

    A covered sample lies in the image's pyramid no deeper than ``R(L)`` (its
    distance is at most ``R(L)``, and depth never exceeds distance), and its
    height lies between the grid's lowest and highest ground. The window is
    the bounding box of that truncated pyramid within that slab of heights (a
    convex set: the box of its vertices and of its edges' crossings of the two
    planes), narrowed to the box of the range sphere. It also holds a camera
    that looks above the horizon to what it sees before the range ends.
    Every pose at once, in arrays.
    """
    lo, hi = grid.height_range
    # A hair wider and deeper than exact, like the inclusive tests of the model (the
    # window only bounds the cells tested, so its own rounding never changes a result).
    grow = 1.0 + 10.0 * defaults.BORDER_RTOL
    return kernels.windows(poses.center, poses.rotation, poses.focal, poses.size, rho_min, grow, lo, hi,
                           grid.interval, grid.shape[1], grid.shape[0])


def footprint_window(cam: PTZCamera, grid: GroundGrid, rho_min: float = defaults.RHO_MIN) -> tuple[slice, slice]:
    """:func:`footprint_windows` of one camera, as row and column slices."""
    r0, r1, c0, c1 = footprint_windows(PoseArrays.of_cameras([cam]), grid, rho_min)[0].tolist()
    return slice(r0, r1), slice(c0, c1)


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

def covered_poses(poses: PoseArrays, positions: Sequence[PTZCamera], which: np.ndarray, grid: GroundGrid,
                  visibility: Visibility, rho_min: float | None = None, frames: bool = False) -> list:
    """The samples each pose covers (the three tests above), every pose in one array pass.

    Parameters
    ----------
    poses : PoseArrays
    positions : sequence of PTZCamera
        The cameras whose positions (and full-zoom range) the poses stand at.
    which : (n,) int
        ``positions[which[k]]`` stands where pose k does.
    frames : bool
        Return :class:`CameraCoverage` (indices and camera-frame points) instead of the indices alone.

    The image and range tests run on each pose's footprint window, for the
    cells of every window at once; line of sight is then asked for the cells
    that pass, in one batch (:meth:`Visibility.ensure_cells`). Poses go in
    passes of at most ``defaults.COVERAGE_BATCH_CELLS`` window cells, so the
    arrays stay bounded whatever the number of poses.
    """
    rho = _check_rho(visibility, rho_min)
    n = len(poses.focal)
    which = np.asarray(which, dtype=np.int64)
    win = footprint_windows(poses, grid, rho)
    sizes = (win[:, 1] - win[:, 0]) * (win[:, 3] - win[:, 2])
    ends = np.cumsum(sizes)
    out: list = []
    start = 0
    while start < n:
        before = ends[start - 1] if start else 0
        stop = max(start + 1, int(np.searchsorted(ends, before + defaults.COVERAGE_BATCH_CELLS, side="right")))
        out.extend(_covered_pass(poses, positions, which, win, start, min(stop, n), grid, visibility, rho, frames))
        start = stop
    return out


def _covered_pass(poses, positions, which, win, start, stop, grid, visibility, rho, frames):
    """:func:`covered_poses` of poses ``start..stop-1``."""
    sl = slice(start, stop)
    m = stop - start
    pose, cell, px, py, pz = kernels.window_cells(
        win[sl], poses.center[sl], poses.rotation[sl], poses.focal[sl], poses.size[sl], rho,
        1.0 + defaults.BORDER_RTOL, grid.ground_flat, grid.xs, grid.ys, grid.height_flat)
    nx = grid.shape[1]
    visible = visibility.ensure_cells(positions, which[sl][pose], cell // nx, cell % nx)
    keep = np.flatnonzero(visible)
    pose, cell = pose[keep], cell[keep]
    # Row-major order of each window is increasing sample number: already sorted.
    samples = grid.index_flat[cell]
    ends = np.cumsum(np.bincount(pose, minlength=m)).tolist()
    cuts = list(zip([0] + ends[:-1], ends))
    parts = [samples[a:b] for a, b in cuts]
    if not frames:
        return parts
    frame = np.column_stack([px[keep], py[keep], pz[keep]])
    return [CameraCoverage(i, frame[a:b]) for i, (a, b) in zip(parts, cuts)]


def covered_in_frames(
    cameras: Sequence[PTZCamera],
    grid: GroundGrid,
    visibility: Visibility,
    rho_min: float | None = None,
) -> list[CameraCoverage]:
    """The samples each camera covers (the three tests above), with their camera-frame coordinates.

    Every camera in one array pass (:func:`covered_poses`).
    """
    cameras = list(cameras)
    if not cameras:
        return []
    return covered_poses(PoseArrays.of_cameras(cameras), cameras, np.arange(len(cameras)), grid, visibility,
                         rho_min, frames=True)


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
