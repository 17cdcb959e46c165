"""``pba``: parametric voxel-based analysis, the 2026 paper's PBA baseline (Tran et al. 2024).

Tran et al. ("Leveraging BIM for enhanced camera allocation planning at
construction job sites: a voxel-based site coverage and overlapping analysis",
*Buildings* 14 (2024) 1880) turn the site into voxels, the ground *and* the
building facades, and search every camera's parameters with NSGA-II for the
trade-off between two objectives: maximise the share of voxels seen, minimise
the share seen twice. The 2026 paper uses it as a baseline and blames its
attention to facades, which are not scene coverage, for its lower scores.

The voxels here (DESIGN.md section 3 model for both kinds):

* ground voxels: the ground samples X of ``problem.grid``; which cameras cover
  them is decided by ``problem.coverage`` (the one coverage function);
* facade voxels: points on the four vertical walls of every box building, see
  :func:`facade_points`. A camera covers one when :func:`ptz3d.camera.in_view`
  holds (inside the image, density ``>= rho_min``) and the segment from the
  camera centre to it is clear of the scene mesh. That line of sight depends
  only on the camera's position, so :class:`FacadeVisibility` casts it once per
  position and point, for the points a camera could cover when first asked.

The search (:class:`PBA`): one decision vector holds ``(pan, tilt, zoom)`` of
every camera, ``x = [pan_1, tilt_1, zoom_1, pan_2, ...]`` (radians, zoom
factor), with pan in ``[0, 2 pi]`` (wrapped by the camera), tilt in the
camera's ``tilt_range`` and zoom in ``[zoom_range[0], min(max_zoom,
zoom_range[1])]``. pymoo's NSGA-II (SBX crossover, polynomial mutation, its
defaults) minimises ``F = (-voxel coverage, voxel overlap)``, where

    voxel coverage = |voxels seen by >= 1 camera| / (N_ground + N_facade),
    voxel overlap  = |voxels seen by >= 2 cameras| / (N_ground + N_facade).

The first individual of the initial population is the scene's configuration
(zoom clipped into the search box), the others are uniform in the box, drawn
from ``numpy.random.default_rng(seed)``; pymoo runs with the same ``seed``, so
a run is deterministic per seed.

The answer is the *knee* of the final Pareto front (:func:`knee_index`): each
objective is min-max normalised to ``[0, 1]`` over the front, and the knee is
the front point nearest (Euclidean) to the utopia point ``(0, 0)``, the best
of both objectives. Every generation's history entry is the knee of that
generation's front, scored on the ground with :func:`history_entry`.
"""

from __future__ import annotations

import collections
import dataclasses
from typing import Any, NamedTuple, Sequence

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.callback import Callback
from pymoo.core.problem import Problem as MooProblem
from pymoo.optimize import minimize

from ptz3d import defaults
from ptz3d.camera import PTZCamera, in_view
from ptz3d.control.base import CommonOptions, Controller, Problem, Run, history_entry
from ptz3d.coverage import Coverage
from ptz3d.scene import Building
from ptz3d.raycast import line_of_sight

# Distance (metres) a facade voxel sits in front of its wall, so that the ray
# to it does not end on the wall itself. It must exceed the line-of-sight
# tolerance (defaults.LOS_EPS): a point closer than that would count as clear
# from behind the wall.
FACADE_OFFSET = 0.05
# Largest zoom the search considers (the cameras go to 20): above this the
# footprints shrink so much that random search rarely finds anything.
MAX_ZOOM = 4.0
POP_SIZE = 40


# --------------------------------------------------------------------------
# facade voxels
# --------------------------------------------------------------------------

class FacadePoints(NamedTuple):
    """Voxel samples on the building walls.

    points : (F, 3) float
        World metres, ``offset`` in front of the wall.
    normals : (F, 3) float
        Outward unit normal of the wall each point belongs to (+-x or +-y).
    building : (F,) int64
        Index of the building in the scene's ``buildings``.
    """

    points: np.ndarray
    normals: np.ndarray
    building: np.ndarray


def facade_points(
    buildings: Sequence[Building],
    roi_size: tuple[float, float],
    spacing: float,
    offset: float = FACADE_OFFSET,
) -> FacadePoints:
    """Voxel samples on the four vertical walls of every box building.

    A wall of length ``L`` (along x or y) and height ``h`` is split into
    ``n_L x n_h`` equal cells, ``n_L = max(1, round(L / spacing))`` and
    ``n_h = max(1, round(h / spacing))`` (halves round up), and gets one point at each cell
    centre, moved ``offset`` metres outwards along the wall's normal. So a
    building ``lx x ly x h`` on the lattice has ``2 (lx + ly) h / spacing**2``
    points, none on its vertical edges. Points outside the ROI
    ``[0, size_x] x [0, size_y]`` (borders included) and points inside another
    building's box (touching buildings) are dropped.

    Parameters
    ----------
    buildings : sequence of Building
    roi_size : (float, float)
        ROI extent along x and y, metres.
    spacing : float
        Target distance between neighbouring points, metres (the grid interval
        by default in :class:`PBA`).
    offset : float
        Distance in front of the wall, metres.
    """
    if spacing <= 0.0:
        raise ValueError(f"facade spacing must be positive, got {spacing}")
    pts, nrm, owner = [], [], []
    for k, b in enumerate(buildings):
        x0, y0 = b.corner
        lx, ly, h = b.size
        nz = _cells(h, spacing)
        z = (np.arange(nz) + 0.5) * (h / nz)
        # (fixed coordinate, along-axis start, length, axis along, outward normal)
        walls = (
            (y0 - offset, x0, lx, 0, (0.0, -1.0, 0.0)),          # south
            (y0 + ly + offset, x0, lx, 0, (0.0, 1.0, 0.0)),      # north
            (x0 - offset, y0, ly, 1, (-1.0, 0.0, 0.0)),          # west
            (x0 + lx + offset, y0, ly, 1, (1.0, 0.0, 0.0)),      # east
        )
        for fixed, start, length, axis, normal in walls:
            n = _cells(length, spacing)
            u = start + (np.arange(n) + 0.5) * (length / n)
            uu, zz = np.meshgrid(u, z)
            p = np.empty((uu.size, 3))
            p[:, axis] = uu.ravel()
            p[:, 1 - axis] = fixed
            p[:, 2] = zz.ravel()
            pts.append(p)
            nrm.append(np.broadcast_to(np.asarray(normal), p.shape))
            owner.append(np.full(len(p), k, dtype=np.int64))
    if not pts:
        return FacadePoints(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64))
    points, normals, building = np.concatenate(pts), np.concatenate(nrm), np.concatenate(owner)
    keep = (points[:, 0] >= 0.0) & (points[:, 0] <= roi_size[0]) & (points[:, 1] >= 0.0) & (points[:, 1] <= roi_size[1])
    for b in buildings:
        keep &= ~(b.contains_xy(points[:, 0], points[:, 1]) & (points[:, 2] <= b.size[2]))
    return FacadePoints(points[keep], np.ascontiguousarray(normals[keep]), building[keep])


def _cells(length: float, spacing: float) -> int:
    """Number of equal cells of about ``spacing`` along ``length``: round half up, at least 1."""
    return max(1, int(np.floor(length / spacing + 0.5 + 1e-9)))


class CameraFacadeView(NamedTuple):
    """Facade voxels one camera position can ever see.

    indices : (k,) int64
        Facade point numbers in line of sight and within ``R(L_max)``, sorted by distance.
    distance : (k,) float
        Their distances from the camera centre, metres, increasing.
    """

    indices: np.ndarray
    distance: np.ndarray


class FacadeVisibility:
    """Line of sight from camera positions to facade points, cast when first needed and cached.

    Like the ground's :class:`~ptz3d.visibility.Visibility`: only the points a
    camera could cover now (within its current range, found with a k-d tree,
    and inside its image) are tested, each once per camera position; every
    position keeps a byte per facade point (untested, hidden or clear) and its
    nearest points in order of distance. The positions together stay under
    ``cache_bytes`` (least recently used dropped first).

    Parameters
    ----------
    points : (F, 3) float
        Facade voxels, world metres.
    raycaster : open3d.t.geometry.RaycastingScene or None
        The site's occluders; None when nothing blocks.
    rho_min : float
        Density that bounds the range, px/m.
    """

    def __init__(self, points: np.ndarray, raycaster, rho_min: float = defaults.RHO_MIN,
                 cache_bytes: int = defaults.VISIBILITY_CACHE_BYTES):
        from scipy.spatial import cKDTree

        self.points = np.asarray(points, dtype=float).reshape(-1, 3)
        self.raycaster = raycaster
        self.rho_min = rho_min
        self.cache_bytes = cache_bytes
        self._tree = cKDTree(self.points) if len(self.points) else None
        self._cache: collections.OrderedDict[tuple, list] = collections.OrderedDict()
        self._bytes = 0

    def _entry(self, cam: PTZCamera) -> list:
        """The position's cache entry ``[state, radius, indices, distances]``, most recently used."""
        key = tuple(cam.position)
        entry = self._cache.pop(key, None)
        if entry is None:
            # state: 0 untested, 1 hidden, 2 clear; then the points nearest first, out to `radius`.
            entry = [np.zeros(len(self.points), dtype=np.uint8), -1.0, np.zeros(0, dtype=np.int64), np.zeros(0)]
            self._bytes += entry[0].nbytes
        self._cache[key] = entry
        return entry

    def _evict(self) -> None:
        while self._bytes > self.cache_bytes and len(self._cache) > 1:
            _, (state, _, idx, d) = self._cache.popitem(last=False)
            self._bytes -= state.nbytes + idx.nbytes + d.nbytes

    def near(self, cam: PTZCamera, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Facade points within ``radius`` of the camera (and within ``R(L_max)``), by distance then number.

        Returns ``(indices (k,) int64, distance (k,) float)``. Each position
        keeps its points sorted out to the largest radius asked so far.
        """
        r_max = cam.range(self.rho_min, zoom=cam.zoom_range[1])
        radius = min(radius, r_max)
        if self._tree is None or radius <= 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        entry = self._entry(cam)
        if entry[1] < radius:
            grown = min(r_max, max(radius, 1.5 * entry[1]))
            idx = np.array(self._tree.query_ball_point(cam.center, grown * (1.0 + 1e-6)), dtype=np.int64)
            d = np.linalg.norm(self.points[idx] - cam.center, axis=1)
            keep = d <= grown
            idx, d = idx[keep], d[keep]
            order = np.lexsort((idx, d))
            self._bytes += idx.nbytes + d.nbytes - entry[2].nbytes - entry[3].nbytes
            entry[1:] = [grown, idx[order], d[order]]
            self._evict()
        k = int(np.searchsorted(entry[3], radius, side="right"))
        return entry[2][:k], entry[3][:k]

    def clear(self, cam: PTZCamera, idx: np.ndarray) -> np.ndarray:
        """(k,) bool: line of sight from the camera to facade points ``idx``, cast where not known."""
        state = self._entry(cam)[0]
        todo = idx[state[idx] == 0]
        if len(todo):
            ok = np.ones(len(todo), dtype=bool) if self.raycaster is None else \
                line_of_sight(self.raycaster, cam.center, self.points[todo])
            state[todo] = np.where(ok, 2, 1)
        self._evict()
        return state[idx] == 2

    def view(self, cam: PTZCamera, radius: float | None = None) -> CameraFacadeView:
        """Facade points in line of sight within ``radius`` (default ``R(L_max)``), sorted by distance."""
        idx, d = self.near(cam, np.inf if radius is None else radius)
        ok = self.clear(cam, idx)
        return CameraFacadeView(idx[ok], d[ok])


def covered_facade(cam: PTZCamera, visibility: FacadeVisibility, rho_min: float = defaults.RHO_MIN) -> np.ndarray:
    """Facade point numbers (sorted by distance) that one camera covers now.

    Inside the image, with density ``>= rho_min`` and in line of sight: the
    ground's coverage model applied to facade points. Only the points nearer
    than ``R(L)`` are projected, and only those in view are cast.
    """
    r = cam.range(rho_min) * (1.0 + defaults.BORDER_RTOL)
    near, _ = visibility.near(cam, r)
    near = near[in_view(visibility.points[near], cam, rho_min)]
    return near[visibility.clear(cam, near)]


# --------------------------------------------------------------------------
# the voxel objectives
# --------------------------------------------------------------------------

class VoxelScore(NamedTuple):
    """PBA's objectives for one configuration.

    coverage, overlap : float
        Share of all voxels (ground + facade) seen by >= 1, >= 2 cameras.
    facade_coverage, facade_overlap : float
        The same over the facade voxels alone (0 without facades).
    ground : Coverage
        The ground coverage, from ``problem.coverage``.
    facade_counts : (F,) int64
        How many cameras cover each facade voxel.
    """

    coverage: float
    overlap: float
    facade_coverage: float
    facade_overlap: float
    ground: Coverage
    facade_counts: np.ndarray


class VoxelModel:
    """Ground and facade voxels of a problem and their coverage by a camera network.

    Parameters
    ----------
    problem : Problem
    facade : FacadePoints
        Usually ``facade_points(problem.scene.buildings, problem.scene.size, interval)``.
    """

    def __init__(self, problem: Problem, facade: FacadePoints):
        self.problem = problem
        self.facade = facade
        self.visibility = FacadeVisibility(facade.points, problem.site.raycaster, problem.rho_min)

    @property
    def n_ground(self) -> int:
        return self.problem.grid.n_samples

    @property
    def n_facade(self) -> int:
        return len(self.facade.points)

    def facade_coverage(self, cameras: Sequence[PTZCamera]) -> tuple[np.ndarray, ...]:
        """For every camera, the facade point numbers it covers."""
        return tuple(covered_facade(c, self.visibility, self.problem.rho_min) for c in cameras)

    def score(self, cameras: Sequence[PTZCamera]) -> VoxelScore:
        """Voxel coverage and overlap of a configuration."""
        ground = self.problem.coverage(cameras)
        facade = self.facade_coverage(cameras)
        if facade and self.n_facade:
            fc = np.bincount(np.concatenate(facade), minlength=self.n_facade)
        else:
            fc = np.zeros(self.n_facade, dtype=np.int64)
        g1, g2 = int(np.count_nonzero(ground.counts)), int(np.count_nonzero(ground.counts > 1))
        f1, f2 = int(np.count_nonzero(fc)), int(np.count_nonzero(fc > 1))
        total = max(self.n_ground + self.n_facade, 1)
        nf = max(self.n_facade, 1)
        return VoxelScore((g1 + f1) / total, (g2 + f2) / total, f1 / nf, f2 / nf, ground, fc)


# --------------------------------------------------------------------------
# decision vectors and the knee
# --------------------------------------------------------------------------

def search_bounds(cameras: Sequence[PTZCamera], max_zoom: float = MAX_ZOOM) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds ``(3n,)`` of ``x = [pan_1, tilt_1, zoom_1, ...]`` (radians, zoom factor)."""
    xl, xu = [], []
    for c in cameras:
        z_hi = max(c.zoom_range[0], min(max_zoom, c.zoom_range[1]))
        xl += [0.0, c.tilt_range[0], c.zoom_range[0]]
        xu += [2.0 * np.pi, c.tilt_range[1], z_hi]
    return np.array(xl, dtype=float), np.array(xu, dtype=float)


def encode(cameras: Sequence[PTZCamera]) -> np.ndarray:
    """The decision vector ``(3n,)`` of a configuration."""
    return np.array([v for c in cameras for v in (c.pan, c.tilt, c.zoom)], dtype=float)


def decode(cameras: Sequence[PTZCamera], x: np.ndarray) -> tuple[PTZCamera, ...]:
    """The cameras with the pan, tilt, zoom of decision vector ``x`` ``(3n,)``."""
    x = np.asarray(x, dtype=float).reshape(len(cameras), 3)
    return tuple(c.with_ptz(pan=float(p), tilt=float(t), zoom=float(z)) for c, (p, t, z) in zip(cameras, x))


def knee_index(front: np.ndarray) -> int:
    """The knee of a two-objective front (both minimised): nearest to utopia after normalisation.

    Each column of ``front`` ``(k, 2)`` is scaled to ``[0, 1]`` by its minimum
    and maximum over the front (a constant column becomes 0); the knee is the
    row nearest (Euclidean) to ``(0, 0)``; ties go to the first such row.
    """
    f = np.asarray(front, dtype=float)
    if f.ndim != 2 or len(f) == 0:
        raise ValueError(f"front must have shape (k, m) with k >= 1, got {f.shape}")
    lo, span = f.min(axis=0), np.ptp(f, axis=0)
    norm = np.where(span > 0.0, (f - lo) / np.where(span > 0.0, span, 1.0), 0.0)
    return int(np.argmin(np.einsum("ij,ij->i", norm, norm)))


class _VoxelProblem(MooProblem):
    """pymoo's view of the search: ``F = (-voxel coverage, voxel overlap)`` per individual."""

    def __init__(self, model: VoxelModel, cameras: Sequence[PTZCamera], xl: np.ndarray, xu: np.ndarray):
        super().__init__(n_var=len(xl), n_obj=2, xl=xl, xu=xu)
        self.model = model
        self.cameras = tuple(cameras)

    def _evaluate(self, x, out, *args, **kwargs):
        f = np.empty((len(x), 2))
        for k, row in enumerate(x):
            s = self.model.score(decode(self.cameras, row))
            f[k] = (-s.coverage, s.overlap)
        out["F"] = f


class _KneeHistory(Callback):
    """After every generation: the knee of the population's front, scored on the ground."""

    def __init__(self, problem: Problem, model: VoxelModel, cameras: Sequence[PTZCamera]):
        super().__init__()
        self.problem, self.model, self.cameras = problem, model, tuple(cameras)
        self.rows: list[dict[str, Any]] = []

    def notify(self, algorithm) -> None:
        x, f = algorithm.opt.get("X", "F")
        k = knee_index(f)
        cams = decode(self.cameras, x[k])
        s = self.model.score(cams)
        self.rows.append(history_entry(
            self.problem, int(algorithm.n_iter), cams, cov=s.ground,
            voxel_coverage=s.coverage, voxel_overlap=s.overlap, front_size=int(len(f)),
        ))


# --------------------------------------------------------------------------
# the controller
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class PBAOptions(CommonOptions):
    """Options of :class:`PBA`.

    iterations : int
        NSGA-II generations, the evaluated initial population being the first
        (default 50).
    seed : int
        Seed of the initial population and of pymoo (default 0).
    pop_size : int
        Population size (default 40).
    max_zoom : float
        Largest zoom the search tries, capped by each camera's ``zoom_range``
        (default 4.0).
    facade_spacing : float or None
        Distance between facade voxels, metres; None (default) uses the grid interval.
    facade_offset : float
        Distance of the facade voxels in front of their wall, metres (default
        0.05); keep it above ``defaults.LOS_EPS``.
    """

    pop_size: int = POP_SIZE
    max_zoom: float = MAX_ZOOM
    facade_spacing: float | None = None
    facade_offset: float = FACADE_OFFSET

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise ValueError(f"pba: iterations must be at least 1, got {self.iterations}")
        if self.pop_size < 2:
            raise ValueError(f"pba: pop_size must be at least 2, got {self.pop_size}")
        if not self.max_zoom >= 1.0:
            raise ValueError(f"pba: max_zoom must be at least 1, got {self.max_zoom}")
        if self.facade_spacing is not None and not self.facade_spacing > 0.0:
            raise ValueError(f"pba: facade_spacing must be positive (or None for the grid interval), got {self.facade_spacing}")
        if not self.facade_offset > defaults.LOS_EPS:
            raise ValueError(f"pba: facade_offset must exceed the line-of-sight tolerance {defaults.LOS_EPS} m, got {self.facade_offset}")


class PBA(Controller):
    """NSGA-II over every camera's (pan, tilt, zoom) on ground and facade voxels; returns the front's knee."""

    name = "pba"
    Options = PBAOptions

    def run(self, problem: Problem, options: PBAOptions) -> Run:
        base = problem.cameras
        spacing = problem.grid.interval if options.facade_spacing is None else options.facade_spacing
        facade = facade_points(problem.scene.buildings, problem.scene.size, spacing, options.facade_offset)
        model = VoxelModel(problem, facade)
        if not base:
            s = model.score(base)
            return Run(base, [history_entry(problem, 0, base, cov=s.ground)], 0, front=[], front_size=0,
                       voxels_ground=model.n_ground, voxels_facade=model.n_facade)

        xl, xu = search_bounds(base, options.max_zoom)
        rng = np.random.default_rng(options.seed)
        x0 = rng.uniform(xl, xu, size=(options.pop_size, len(xl)))
        x0[0] = np.clip(encode(base), xl, xu)
        callback = _KneeHistory(problem, model, base)
        res = minimize(_VoxelProblem(model, base, xl, xu), NSGA2(pop_size=options.pop_size, sampling=x0),
                       ("n_gen", options.iterations), seed=options.seed, callback=callback, verbose=False)

        x, f = np.atleast_2d(res.X), np.atleast_2d(res.F)
        k = knee_index(f)
        cams = decode(base, x[k])
        order = np.argsort(f[:, 0], kind="stable")
        return Run(
            cams, callback.rows, len(callback.rows),
            front=[[float(-f[i, 0]), float(f[i, 1])] for i in order],
            front_size=int(len(f)),
            knee_voxel_coverage=float(-f[k, 0]),
            knee_voxel_overlap=float(f[k, 1]),
            voxels_ground=model.n_ground,
            voxels_facade=model.n_facade,
            facade_spacing=float(spacing),
            evaluations=int(res.algorithm.evaluator.n_eval),
            knee_rule="nearest to utopia after min-max normalisation",
        )
