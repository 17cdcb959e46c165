"""Perception quality maps and the scene potential map (DESIGN.md section 4).

Scene quality (2026 paper section 3.1.1) lives on the grid as ``(ny, nx)``
rasters, zero on building cells:

* :func:`layout_quality` Q_sb (eq. 6-10): distance to the "zero set" (building
  cells and the ROI's outer ring), normalised, smoothed by a normalised
  Gaussian, zero again on the zero set, scaled to [0, 1];
* :func:`target_quality` Q_st (eq. 11): a Gaussian mixture, one component per
  target with sigma = its radius, scaled to [0, 1];
* :func:`scene_quality` Q_s = a_sb Q_sb + a_st Q_st (eq. 12).

Camera quality (section 3.1.2) is per point: :func:`camera_quality` gives the
perspective term (eq. 15, angles measured in the camera frame), the resolution
term (eq. 16, working distance D where the density is ``rho_work``) and their
product Q_c (eq. 17). The resolution term is *not* divided by its per-camera
maximum (eq. 16's denominator): left absolute, Q_c stays comparable between
cameras, which the region partition (eq. 30) relies on.

The scene potential map is one function, :func:`potential_map`, with the two
papers as configurations: ICME 2022 eq. 2 (:func:`spm_potential`, minus the
distance to the zero set over the camera distance, low-pass filtered) and the
2026 paper's eq. 24 (:func:`pq_potential`, Q_s over the camera distance).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage

from ptz3d import defaults
from ptz3d.camera import PTZCamera, to_camera_frame
from ptz3d.grid import GroundGrid
from ptz3d.scene import Target


# --------------------------------------------------------------------------
# scene quality
# --------------------------------------------------------------------------

def zero_set(grid: GroundGrid) -> np.ndarray:
    """(ny, nx) bool: cells of zero layout quality, buildings and the ROI edge."""
    return grid.building | grid.edge


def distance_to_zero_set(grid: GroundGrid) -> np.ndarray:
    """(ny, nx) float: Euclidean distance (metres) from each cell centre to the nearest zero-set cell (eq. 6)."""
    return ndimage.distance_transform_edt(~zero_set(grid), sampling=grid.interval)


def _unit_max(a: np.ndarray) -> np.ndarray:
    peak = float(a.max()) if a.size else 0.0
    return a / peak if peak > 0 else np.zeros_like(a)


def layout_quality(grid: GroundGrid, sigma: float = defaults.QSB_SIGMA, truncate: float = defaults.QSB_TRUNCATE) -> np.ndarray:
    """Scene layout quality Q_sb (2026 eq. 6-10), ``(ny, nx)`` in [0, 1].

    Parameters
    ----------
    sigma : float
        Standard deviation of the smoothing Gaussian, metres.
    truncate : float
        The kernel's radius R in units of sigma (eq. 8's region A). scipy's
        separable kernel is square rather than a disk; the weight it adds in
        the corners beyond R is below 1e-4 at the default 3 sigma.
    """
    zero = zero_set(grid)
    dn = _unit_max(distance_to_zero_set(grid))
    q = ndimage.gaussian_filter(dn, sigma=sigma / grid.interval, truncate=truncate, mode="nearest")
    q[zero] = 0.0
    return _unit_max(q)


def target_quality(grid: GroundGrid, targets: tuple[Target, ...] | list[Target]) -> np.ndarray:
    """Important-target quality Q_st (2026 eq. 11), ``(ny, nx)`` in [0, 1]; zero without targets.

    ``(1/nt) sum_j exp(-|X - T_j|^2 / (2 sigma_j^2)) / (sqrt(2 pi) sigma_j)``
    with sigma_j = the target's radius, then scaled by its maximum.
    """
    q = np.zeros(grid.shape)
    if not targets:
        return q
    x, y = np.meshgrid(grid.xs, grid.ys)
    for t in targets:
        s = t.radius
        q += np.exp(-((x - t.position[0]) ** 2 + (y - t.position[1]) ** 2) / (2 * s * s)) / (np.sqrt(2 * np.pi) * s)
    q[grid.building] = 0.0
    return _unit_max(q / len(targets))


def scene_quality(
    grid: GroundGrid,
    targets: tuple[Target, ...] | list[Target] = (),
    alpha_sb: float = defaults.ALPHA_SB,
    alpha_st: float = defaults.ALPHA_ST,
    sigma: float = defaults.QSB_SIGMA,
) -> np.ndarray:
    """Scene perception quality Q_s = a_sb Q_sb + a_st Q_st (2026 eq. 12), ``(ny, nx)``."""
    return alpha_sb * layout_quality(grid, sigma) + alpha_st * target_quality(grid, targets)


# --------------------------------------------------------------------------
# camera quality
# --------------------------------------------------------------------------

class CameraQuality(NamedTuple):
    """Per-point camera quality, each ``(...,)`` float in [0, 1].

    perspective : eq. 15, 1 on the optical axis, 0 on and beyond the FoV border.
    resolution : eq. 16, 1 at the working distance D.
    total : Q_c = perspective * resolution (eq. 17).
    """

    perspective: np.ndarray
    resolution: np.ndarray
    total: np.ndarray


def working_distance(cam: PTZCamera, rho_work: float = defaults.RHO_WORK) -> float:
    """Distance D (metres) at which the camera images ``rho_work`` px/m at its current zoom."""
    return cam.focal_px / rho_work


def perspective_quality(points: np.ndarray, cam: PTZCamera) -> np.ndarray:
    """Perspective quality (ICME eq. 7, 2026 eq. 15) of world points ``(..., 3)``.

    gamma_p = atan2(x, z) and gamma_t = atan2(y, z) in the camera frame;
    gamma_p0, gamma_t0 are half the horizontal and vertical FoV::

        q = (cos gp - cos gp0)(cos gt - cos gt0) / ((1 - cos gp0)(1 - cos gt0))

    and 0 outside the FoV or behind the camera.
    """
    return _perspective(to_camera_frame(points, cam.center, cam.rotation), *_half_fov_cosines(cam))


def _half_fov_cosines(cam: PTZCamera) -> tuple[float, float]:
    hfov, vfov = cam.fov
    return float(np.cos(hfov / 2)), float(np.cos(vfov / 2))


def _perspective(p: np.ndarray, c_p0, c_t0) -> np.ndarray:
    """Eq. 15 on camera-frame points ``(..., 3)``, given cos(gamma_p0), cos(gamma_t0) (scalars or per point).

    cos(atan2(x, z)) = z / hypot(x, z) for z > 0, so no angle is computed.
    """
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        c_p = z / np.hypot(x, z)
        c_t = z / np.hypot(y, z)
    q = (c_p - c_p0) * (c_t - c_t0) / ((1 - c_p0) * (1 - c_t0))
    inside = (z > 0) & (c_p >= c_p0) & (c_t >= c_t0)
    return np.where(inside, np.clip(q, 0.0, 1.0), 0.0)


def _resolution(d: np.ndarray, big_d) -> np.ndarray:
    """Eq. 16 at distances d for working distance(s) D (scalar or per point)."""
    s = big_d / 3.0
    return np.exp(-((d - big_d) ** 2) / (2 * s * s))


def resolution_quality(points: np.ndarray, cam: PTZCamera, rho_work: float = defaults.RHO_WORK) -> np.ndarray:
    """Resolution quality (ICME eq. 8, 2026 eq. 16): ``exp(-(d - D)^2 / (2 sigma^2))``, sigma = D/3.

    d is the distance camera centre to point (metres), D the working distance.
    """
    d = np.linalg.norm(np.asarray(points, dtype=float) - cam.center, axis=-1)
    return _resolution(d, working_distance(cam, rho_work))


def camera_quality(points: np.ndarray, cam: PTZCamera, rho_work: float = defaults.RHO_WORK) -> CameraQuality:
    """Camera perception quality Q_c and its two factors (2026 eq. 15-17) at world points ``(..., 3)``."""
    return camera_quality_in_frame(to_camera_frame(points, cam.center, cam.rotation), cam, rho_work)


def camera_quality_in_frame(p: np.ndarray, cam: PTZCamera, rho_work: float = defaults.RHO_WORK) -> CameraQuality:
    """:func:`camera_quality` of points already in the camera frame ``(..., 3)`` (x right, y down, z forward).

    The distance d is the norm of p (the frame is a rotation about the camera centre).
    """
    persp = _perspective(p, *_half_fov_cosines(cam))
    res = _resolution(np.linalg.norm(p, axis=-1), working_distance(cam, rho_work))
    return CameraQuality(persp, res, persp * res)


def mean_camera_quality(frames: list[np.ndarray], cams: list[PTZCamera], rho_work: float = defaults.RHO_WORK) -> np.ndarray:
    """(n,) mean Q_c of each camera over its points (2026 eq. 26's charge), all cameras in one pass.

    frames : list of (k_i, 3) float, camera-frame points of camera i; an empty one gives 0.
    """
    sizes = np.array([len(f) for f in frames])
    out = np.zeros(len(cams))
    if sizes.sum() == 0:
        return out
    owner = np.repeat(np.arange(len(cams)), sizes)
    p = np.concatenate(frames)
    cos = np.array([_half_fov_cosines(c) for c in cams])
    big_d = np.array([working_distance(c, rho_work) for c in cams])
    q = _perspective(p, cos[owner, 0], cos[owner, 1]) * _resolution(np.linalg.norm(p, axis=1), big_d[owner])
    nonempty = sizes > 0
    out[nonempty] = np.bincount(owner, q, len(cams))[nonempty] / sizes[nonempty]
    return out


# --------------------------------------------------------------------------
# scene potential map
# --------------------------------------------------------------------------

def potential_map(
    grid: GroundGrid,
    importance: np.ndarray,
    camera_position: np.ndarray,
    domain: np.ndarray,
    sign: float = 1.0,
    smooth_sigma: float | None = None,
    window: tuple[slice, slice] | None = None,
) -> np.ndarray:
    """Scene potential map of one camera, ``(ny, nx)`` (or the window's ``(h, w)``).

    ``m(X) = sign * importance(X) / ||X - C||`` on the camera's domain D_i (the
    cells it can ever see), 0 elsewhere; optionally low-pass filtered by a
    Gaussian of ``smooth_sigma`` metres.

    Parameters
    ----------
    importance : (ny, nx) float
    camera_position : (3,) float, world metres
    domain : (ny, nx) bool, or (h, w) with ``window``
    window : (slice, slice), optional
        Rows and columns of the grid to compute. A filtered map equals the
        whole grid's at the cells at least :func:`smoothing_radius` cells from
        the window's inner edges (zeros lie beyond the grid in both).
    """
    rows, cols = window if window is not None else (slice(None), slice(None))
    x, y = np.meshgrid(grid.xs[cols], grid.ys[rows])
    m = np.where(domain, point_potential(x, y, grid.height[rows, cols], importance[rows, cols], camera_position, sign), 0.0)
    if smooth_sigma:
        m = ndimage.gaussian_filter(m, sigma=smooth_sigma / grid.interval, mode="constant")
    return m


def point_potential(x: np.ndarray, y: np.ndarray, z: np.ndarray, importance: np.ndarray,
                    camera_position: np.ndarray, sign: float = 1.0) -> np.ndarray:
    """``sign * importance / ||X - C||`` at points (x, y, z), elementwise; the unfiltered map's formula."""
    c = np.asarray(camera_position, dtype=float).reshape(-1, 3).T
    dist = np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2)
    return sign * importance / np.maximum(dist, 1e-9)


def smoothing_radius(grid: GroundGrid, smooth_sigma: float) -> int:
    """Cells that the potential's low-pass reaches (scipy's default truncation at 4 sigma)."""
    return int(4.0 * smooth_sigma / grid.interval + 0.5)


class CameraPotentials:
    """|m_i| of every camera's potential map, only where the engine asks for it.

    Without smoothing (2026 eq. 24) the potential of a sample is a pointwise
    formula: it is evaluated for the samples asked, nothing is stored. With
    smoothing (ICME eq. 2) each camera's map is filtered once on a window of
    ``radius[i]`` metres around it plus the filter's reach, over its domain
    D_i there (:meth:`Visibility.visible`); values equal the whole grid's.
    No (n_cameras, N) array is made.

    Parameters
    ----------
    grid : GroundGrid
    importance : (ny, nx) float
        Q_s (``pq``) or the distance to the zero set (``spm``).
    cameras : sequence of PTZCamera
    sign, smooth_sigma
        As in :func:`potential_map`.
    visibility : Visibility, optional
        Needed with ``smooth_sigma``: the domains D_i.
    radius : (n,) float, optional
        Needed with ``smooth_sigma``: how far from each camera (horizontal
        metres) the engine will ask.
    """

    def __init__(self, grid: GroundGrid, importance: np.ndarray, cameras, sign: float = 1.0,
                 smooth_sigma: float | None = None, visibility=None, radius: np.ndarray | None = None):
        self.grid = grid
        self.sign = sign
        self.centres = np.array([c.center for c in cameras], dtype=float).reshape(-1, 3)
        self.smooth_sigma = smooth_sigma
        self._importance = importance[grid.ground]
        self._windows: list[tuple[int, int, np.ndarray]] = []
        if smooth_sigma:
            pad = (smoothing_radius(grid, smooth_sigma) + 1) * grid.interval
            for cam, r in zip(cameras, radius):
                c = cam.center
                rows, cols = grid.window(c[0] - r - pad, c[0] + r + pad, c[1] - r - pad, c[1] + r + pad)
                need = np.ones((rows.stop - rows.start, cols.stop - cols.start), dtype=bool)
                domain = visibility.visible(cam, rows, cols, need)
                m = potential_map(grid, importance, c, domain, sign, smooth_sigma, window=(rows, cols))
                self._windows.append((rows.start, cols.start, np.abs(m)))
            self._row, self._col = np.nonzero(grid.ground)

    def at(self, owner: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """|m_owner(X_sample)| for each pair, ``(m,)`` float.

        owner : (m,) int, camera numbers; samples : (m,) int, sample numbers.
        """
        if not self.smooth_sigma:
            p = self.grid.points[samples]
            return np.abs(point_potential(p[:, 0], p[:, 1], p[:, 2], self._importance[samples], self.centres[owner],
                                          self.sign))
        out = np.zeros(len(samples))
        r, c = self._row[samples], self._col[samples]
        for i in np.unique(owner):
            r0, c0, m = self._windows[i]
            sel = np.flatnonzero(owner == i)
            rr, cc = r[sel] - r0, c[sel] - c0
            ok = (rr >= 0) & (rr < m.shape[0]) & (cc >= 0) & (cc < m.shape[1])
            out[sel[ok]] = m[rr[ok], cc[ok]]
        return out


def spm_potential(grid: GroundGrid, camera_position: np.ndarray, domain: np.ndarray, smooth_sigma: float = defaults.SPM_SIGMA) -> np.ndarray:
    """ICME 2022 eq. 2: ``-distance(P) / ||P - C||`` on D_i, Gaussian low-pass filtered (negative)."""
    return potential_map(grid, distance_to_zero_set(grid), camera_position, domain, sign=-1.0, smooth_sigma=smooth_sigma)


def pq_potential(grid: GroundGrid, qs: np.ndarray, camera_position: np.ndarray, domain: np.ndarray) -> np.ndarray:
    """2026 eq. 24: ``Q_s(X) / ||X - C||`` on D_i (Q_s is already smooth)."""
    return potential_map(grid, qs, camera_position, domain)
