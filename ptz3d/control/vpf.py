"""``spm-vpf`` (ICME 2022) and ``pq-vpf`` (2026): one virtual-potential-field engine.

Each camera's particle is its aim point a_i on the ground, where the optical axis
meets it (DESIGN.md section 4). At every iteration each particle feels:

* gravity F_g from the camera's scene potential map m_i: its direction is from
  a_i toward the |m|-weighted centroid of the gravity domain, and its magnitude
  is the domain's mean (2026 eq. 25) or sum (ICME eq. 3) of |m|;
* repulsion F_q from the neighbouring particles within ``r_c``:
  ``k_q * charge / d_ij^2`` along unit(a_i - a_j) (ICME eq. 4, 2026 eq. 27).

The particles then all move at once, ``a_i += step(alpha_g F_g + alpha_q F_q)``.
The step is ``gain * F`` bounded by ``max_step`` metres, and each aim point is kept
inside the ROI and within the camera's zoom-1 ground range. Pan and tilt are the
exact look-at angles to a_i on the terrain (the height of its grid cell, 0 on
flat scenes), with the tilt clamped to the camera's range. The loop
stops after ``iterations`` or when every step is shorter than ``eps`` metres.

A region partition then sets the zoom (ICME 3.3, 2026 3.2.2):

1. V_i is the set of samples on which camera i has the best camera quality Q_c
   (eq. 9 / eq. 30), at zoom 1.
2. Each camera takes the largest zoom, counting down from its maximum by
   ``zoom_step``, at which it still covers every sample of V_i.

Every covered sample belongs to some V_i, so zooming never loses coverage; it
only trades overlap for resolution.

The two configurations differ only where the papers differ:

============  ==========================================  ===============================
              ``spm`` (ICME 2022)                          ``pq`` (2026)
============  ==========================================  ===============================
potential     -distance to zero set / ||X - C||, low-pass  Q_s / ||X - C|| (eq. 24)
gravity over  Omega_i: samples within r_c of a_i, in D_i   X_ci, the covered samples
magnitude     sum of |m| (eq. 3)                           mean of m (eq. 25)
charge        constant, Q_i Q_j = 1 (eq. 4)                Q_cj, mean Q_c over X_cj (eq. 26)
============  ==========================================  ===============================

The gravity magnitudes of the two papers differ by orders of magnitude (a sum
over ~2,000 samples against a mean), so each configuration has its own gravity
gain; everything else is shared. The papers give no values for k_q, r_c or the
step, so the defaults were chosen by a grid search on protocol scenes with
seeds 100-104 (kind ``targets``), disjoint from the seeds 0-19 that the
experiments report, maximising coverage - overlap (docs/controllers.md).
"""

from __future__ import annotations

import dataclasses
from typing import Literal, NamedTuple

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera, focal_px, to_camera_frame
from ptz3d.control.base import CommonOptions, Controller, Follow, Problem, Run, history_entry
from ptz3d.control.groups import Groups, followers, greedy_cover, group_anchors
from ptz3d.coverage import Coverage, covered_in_frames
from ptz3d.pedestrians import zoom_for_box
from ptz3d.quality import CameraPotentials, camera_quality, distance_to_zero_set, mean_camera_quality, scene_quality

Potential = Literal["spm", "pq"]


@dataclasses.dataclass(frozen=True)
class VPFOptions(CommonOptions):
    """Options of the VPF engine; the defaults are the ``pq-vpf`` configuration.

    potential : "pq" or "spm"
        Which paper's potential map, gravity and charge (see the module table).
    alpha_g, alpha_q : float
        Weights of gravity and repulsion (2026 eq. F_i = alpha_g F_g + alpha_q F_q).
    k_q : float
        Repulsion constant, m^2 (times a charge in [0, 1] for ``pq``).
    r_c : float
        Neighbour radius of the repulsion, metres (and Omega_i's radius for ``spm``).
    gain_g : float
        Metres moved per unit of gravity; sets gravity's scale against the repulsion.
    gain_q : float
        Metres moved per unit of repulsion force.
    max_step : float
        Longest move of a particle in one iteration, metres.
    eps : float
        Stop when every particle moves less than this, metres.
    zoom_step : float
        Step of the zoom search from the camera's maximum zoom down to 1.
    alpha_sb, alpha_st : float
        Weights of the layout and target terms of Q_s (2026 eq. 12) in the ``pq`` potential.
    smooth_sigma : float
        Low-pass of the ``spm`` potential, metres (ICME: "processed by Gaussian low-pass filtering").
    init : "scene", "camera", "visible" or "current"
        Where the particles start. Both papers distribute them at random
        ("virtual particles are randomly distributed in the target scene"):
        "scene" draws them uniformly over the ROI (seeded), pulled within each
        camera's reach; "camera" draws them within ``init_radius`` of their
        camera; "visible" draws each at a ground sample within ``init_radius``
        that its camera has a line of sight to (so no particle starts behind a
        wall or outside the ROI); "current" starts from the cameras' current
        aim points. Default "visible": on the papers' target scenes it gives
        86.2 % coverage against the papers' start's 84.4 %
        (docs/results/scene_coverage_visible_init). The experiments that
        reproduce the papers' tables set the papers' start, "camera"
        (:data:`ptz3d.experiments.protocol.PAPERS_OPTIONS`).
    init_radius : (float, float)
        Inner and outer horizontal distance of the "camera" start, metres.
    repel : "aim" or "centroid"
        Between which points the repulsion's d_ij is measured: the aim points,
        or the centroids of the covered samples (the papers' X_cen).
    keep_best : bool
        Return the best configuration visited (by rho, eq. 5, which the history
        scores at every iteration anyway) rather than the last one; the
        particles oscillate around their equilibrium, and the last iterate is
        often not the best.
    pedestrian_iterations : int
        Turns on the pedestrian stage (2026 Algorithm 2, :func:`pedestrian_stage`)
        after the scene stage; 0 (the scene-coverage default) skips it, and so
        does a scene without pedestrians. The stage plans its moves in closed
        form, so this only bounds its rounds (plan, move, measure), at most 2.
    alpha_p, k_p, gain_p : float
        Algorithm 2's pedestrian attraction F_p = k_p Q_p / d^2 (eq. 31, k_p in
        m^2), its weight and its metres per unit. The group stage aims each
        following camera where F_p and eq. 32 settle (its group's centroid)
        instead of stepping toward it, so these do not change its result; they
        are kept so that existing option sets still run.
    eps_p : float
        Q_p threshold: a camera whose pedestrians all have Q_p > eps_p has
        nothing to gain and stays put; a pedestrian at or below it is worth a
        better view (eq. 32). The paper gives no value; 0.6 needs a centred
        pedestrian (Q_pv near 1) to fill at least a third of the image
        (Q_pr > 0.2).
    selection : tuple of (pedestrian, camera) names
        Cameras already following pedestrians (a tracker's previous step):
        each pedestrian keeps its camera while that camera sees it, and the
        camera may re-aim to keep it.
    follow_margin : float
        A following camera zooms no further than keeps its group's boxes
        within this fraction of the half image (room for the next step).
    group_radii : tuple of float
        The groups a camera may hold: the pedestrians within each radius
        (metres) of an anchor pedestrian; 0 is the anchor alone
        (:func:`ptz3d.control.groups.group_anchors`).
    group_cameras : int
        How many of each pedestrian's nearest cameras that can reach it propose
        groups around it (besides the cameras that see it now and its previous one).
    recover_restarts : int
        After the pedestrian stage, re-run the scene stage this many times
        from seeded random starts with the following cameras held, keeping the
        best (see :meth:`VPFEngine._recover`); 0 (the default) skips it.
    recover_iterations : int
        Scene-stage iterations of each of those restarts.
    hold : tuple of camera names
        Cameras the scene stage leaves where they are (pose and zoom), still
        counted in the coverage and the repulsion: a tracker holds the cameras
        that follow pedestrians while the others re-cover the scene.
    """

    potential: Potential = "pq"
    alpha_g: float = 1.0
    alpha_q: float = 1.0
    k_q: float = 3.0e5
    r_c: float = 25.0
    gain_g: float = 400.0
    gain_q: float = 1.0
    max_step: float = 3.0
    eps: float = 0.01
    zoom_step: float = 1.0
    alpha_sb: float = defaults.ALPHA_SB
    alpha_st: float = defaults.ALPHA_ST
    smooth_sigma: float = defaults.SPM_SIGMA
    init: Literal["scene", "camera", "visible", "current"] = "visible"
    init_radius: tuple[float, float] = (5.0, 25.0)
    keep_best: bool = True
    repel: Literal["aim", "centroid"] = "centroid"
    pedestrian_iterations: int = 0
    alpha_p: float = 1.0
    k_p: float = 5000.0
    gain_p: float = 1.0
    eps_p: float = defaults.EPS_P
    selection: tuple[tuple[str, str], ...] = ()
    hold: tuple[str, ...] = ()
    follow_margin: float = 0.85
    recover_restarts: int = 0
    recover_iterations: int = 50
    group_radii: tuple[float, ...] = (0.0, 3.0, 6.0)
    group_cameras: int = 3


# --------------------------------------------------------------------------
# the engine
# --------------------------------------------------------------------------

def camera_potentials(problem: Problem, options: VPFOptions, aims: np.ndarray, reach: np.ndarray) -> CameraPotentials:
    """|m_i| of every camera, evaluated only on the samples its gravity can use.

    Both maps come from :func:`ptz3d.quality.potential_map`; the engine uses
    the magnitude, as the direction of gravity is toward high |m| in both
    papers. ``pq`` asks at the covered samples; ``spm`` within ``r_c`` of an
    aim point, which stays within ``reach`` of its camera (or where it starts).
    """
    grid = problem.grid
    if options.potential == "pq":
        importance = scene_quality(grid, problem.scene.targets, options.alpha_sb, options.alpha_st)
        return CameraPotentials(grid, importance, problem.cameras)
    centres = np.array([c.position[:2] for c in problem.cameras], dtype=float).reshape(-1, 2)
    start = np.linalg.norm(aims - centres, axis=1) if len(aims) else np.zeros(0)
    radius = np.maximum(reach, start) + options.r_c
    return CameraPotentials(grid, distance_to_zero_set(grid), problem.cameras, sign=-1.0,
                            smooth_sigma=options.smooth_sigma, visibility=problem.visibility, radius=radius)


def _reach(cam: PTZCamera, rho_min: float) -> float:
    """Largest horizontal distance of a useful aim point: the zoom-1 ground range."""
    r = cam.range(rho_min, zoom=cam.zoom_range[0])
    return float(np.sqrt(max(r * r - cam.position[2] ** 2, 0.0)))


def _aimed(cam: PTZCamera, aim: np.ndarray, zoom: float, z: float) -> PTZCamera:
    """The camera looking at the aim point ``(x, y)`` on the terrain at height ``z``."""
    if np.hypot(aim[0] - cam.position[0], aim[1] - cam.position[1]) < 1e-9:
        return cam.with_ptz(tilt=float(np.clip(np.pi / 2, *cam.tilt_range)), zoom=zoom)
    return cam.aimed_at(np.array([aim[0], aim[1], z]), zoom=zoom)


def _aimed_all(problem: Problem, cams, aims: np.ndarray, zooms) -> list[PTZCamera]:
    """Every camera looking at its aim point on the terrain (:meth:`GroundGrid.ground_height`)."""
    z = problem.grid.ground_height(aims) if len(aims) else np.zeros(0)
    return [_aimed(c, a, zoom, h) for c, a, zoom, h in zip(cams, aims, zooms, z)]


def _clamp_aims(aims: np.ndarray, problem: Problem, reach: np.ndarray) -> np.ndarray:
    """Keep each aim point inside the ROI and within its camera's reach."""
    centres = np.array([c.position[:2] for c in problem.cameras])
    d = aims - centres
    dist = np.linalg.norm(d, axis=1)
    scale = np.where(dist > reach, reach / np.maximum(dist, 1e-12), 1.0)
    aims = centres + d * scale[:, None]
    return np.clip(aims, [0.0, 0.0], problem.scene.size)


def initial_aims(problem: Problem, options: VPFOptions) -> np.ndarray:
    """(n, 2) starting particles: random in the ROI or around each camera (seeded), or the current aim points.

    A camera looking above the horizon has no aim point; it starts below itself.
    """
    centres = np.array([c.position[:2] for c in problem.cameras], dtype=float).reshape(-1, 2)
    if options.init == "scene":
        rng = np.random.default_rng(options.seed)
        return rng.uniform([0.0, 0.0], problem.scene.size, size=(len(centres), 2))
    if options.init == "camera":
        rng = np.random.default_rng(options.seed)
        lo, hi = options.init_radius
        r = np.sqrt(rng.uniform(lo * lo, hi * hi, len(centres)))  # uniform over the annulus
        a = rng.uniform(0.0, 2.0 * np.pi, len(centres))
        return centres + r[:, None] * np.column_stack([np.cos(a), np.sin(a)])
    if options.init == "visible":
        # Like "camera", but only at samples in the camera's line of sight: a particle
        # behind a wall covers nothing and feels no gravity.
        rng = np.random.default_rng(options.seed)
        lo, hi = options.init_radius
        pts = problem.grid.points[:, :2]
        aims = []
        for cam, c in zip(problem.cameras, centres):
            idx = problem.visibility.domain(cam, radius=hi).indices(problem.grid)
            d = np.hypot(*(pts[idx] - c).T) if len(idx) else np.zeros(0)
            ring = idx[(d >= lo) & (d <= hi)]
            # No visible sample in the ring: any visible one (the whole domain, cast only now).
            pool = ring if len(ring) else problem.visibility.domain(cam).indices(problem.grid)
            aims.append(pts[rng.choice(pool)] if len(pool) else c)
        return np.array(aims, dtype=float).reshape(-1, 2)
    aims = []
    for cam in problem.cameras:
        p = problem.grid.aim_point(cam)
        aims.append(p[:2] if p is not None else np.asarray(cam.position[:2]))
    return np.array(aims, dtype=float).reshape(-1, 2)


def vpf_forces(problem: Problem, options: VPFOptions, aims: np.ndarray, covered: tuple[np.ndarray, ...],
               potentials: CameraPotentials, charges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gravity and repulsion on every particle, ``(n, 2)`` each, in the engine's force units.

    Parameters
    ----------
    aims : (n, 2) float
        Current aim points, world metres.
    covered : tuple of (k_i,) int
        X_ci of each camera at zoom 1.
    potentials : CameraPotentials
        |m_i| of each camera (see :func:`camera_potentials`).
    charges : (n,) float
        Particle charges Q_ci (1 for ``spm``).
    """
    pts = problem.grid.points[:, :2]
    n = len(aims)
    if options.potential == "pq":
        domains = covered
    else:
        domains = [problem.grid.samples_in_disk(tuple(a), options.r_c) for a in aims]
    # All cameras at once: per-camera sums by bincount over the concatenated domains.
    gravity = np.zeros((n, 2))
    sizes = np.array([len(d) for d in domains])
    if sizes.sum():
        owner = np.repeat(np.arange(n), sizes)
        idx = np.concatenate(domains)
        w = potentials.at(owner, idx)
        total = np.bincount(owner, w, n)
        centroid = np.column_stack([np.bincount(owner, w * pts[idx, 0], n), np.bincount(owner, w * pts[idx, 1], n)])
        with np.errstate(invalid="ignore", divide="ignore"):
            toward = centroid / total[:, None] - aims
            norm = np.linalg.norm(toward, axis=1)
            magnitude = total / sizes if options.potential == "pq" else total
            gravity = np.where(((total > 0) & (norm > 1e-12))[:, None], (magnitude / norm)[:, None] * toward, 0.0)

    if options.repel == "centroid":
        # The papers' d_ij: between the coverage-area centroids X_cen of the cameras.
        where = aims.copy()
        counts = np.array([len(c) for c in covered])
        if counts.sum():
            owner = np.repeat(np.arange(n), counts)
            idx = np.concatenate(covered)
            mean = np.column_stack([np.bincount(owner, pts[idx, 0], n), np.bincount(owner, pts[idx, 1], n)])
            where[counts > 0] = mean[counts > 0] / counts[counts > 0, None]
    else:
        where = aims
    return gravity, repulsion_forces(where, charges, options)


def repulsion_forces(where: np.ndarray, charges: np.ndarray, options: VPFOptions) -> np.ndarray:
    """(n, 2) sum over the neighbours j within ``r_c`` of ``k_q * charge / d_ij^2`` along unit(p_i - p_j).

    The neighbour pairs come from a k-d tree, so the cost grows with the pairs
    within ``r_c``, not with n^2; each sum runs over j in increasing order, as
    a dense (n, n) sum would.
    """
    from scipy.spatial import cKDTree

    n = len(where)
    out = np.zeros((n, 2))
    if n < 2:
        return out
    r2 = options.r_c**2
    pairs = cKDTree(where).query_pairs(options.r_c * (1.0 + 1e-9), output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    diff = where[i] - where[j]                            # p_i - p_j
    d2 = diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1]
    near = d2 <= r2                                       # the tree's radius is a hair wider
    i, j, diff, d2 = i[near], j[near], diff[near], d2[near]
    # Coincident particles (d = 0) exert no force: their direction is undefined.
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = np.where(d2[:, None] > 1e-12, diff / np.sqrt(d2)[:, None], 0.0)
    if options.potential == "pq":
        mag = options.k_q * charges[j] / np.maximum(d2, 1e-6)
    else:
        mag = options.k_q * charges[i] * charges[j] / np.maximum(d2, 1e-6)
    np.add.at(out, i, mag[:, None] * unit)
    return out


def region_partition_zoom(problem: Problem, cams: list[PTZCamera], covered: tuple[np.ndarray, ...],
                          zoom_step: float) -> list[PTZCamera]:
    """Zoom each camera as far as its region V_i (eq. 9 / 30) allows.

    V_i: the covered samples on which camera i has the highest Q_c at zoom 1.
    The papers count the zoom down from its maximum by ``zoom_step`` and keep
    the first at which the camera still sees all of V_i. For a fixed pose only
    the image test depends on the zoom (line of sight does not, and the range
    R(L) only grows), and a point stays in the image up to
    ``L* = min(tan(hfov1/2) z/|x|, tan(vfov1/2) z/|y|)`` in camera-frame
    coordinates, so the search has a closed form: the largest step at or below
    the smallest L* over V_i. A camera with an empty region keeps its widest zoom.
    """
    grid = problem.grid
    best = np.full(grid.n_samples, -1.0)
    q = [camera_quality(grid.points[idx], cam).total for cam, idx in zip(cams, covered)]
    for idx, qi in zip(covered, q):
        np.maximum.at(best, idx, qi)
    out = []
    for i, cam in enumerate(cams):
        region = covered[i][q[i] >= best[covered[i]]]  # ties belong to every best camera
        lo, hi = cam.zoom_range
        chosen = lo
        if len(region):
            p = to_camera_frame(grid.points[region], cam.center, cam.rotation)
            f1 = focal_px(cam.hfov, cam.resolution[0], 1.0)
            tx, ty = 0.5 * cam.resolution[0] / f1, 0.5 * cam.resolution[1] / f1
            with np.errstate(divide="ignore"):
                limit = min(np.min(tx * p[:, 2] / np.abs(p[:, 0])), np.min(ty * p[:, 2] / np.abs(p[:, 1])))
            limit *= 1.0 + defaults.BORDER_RTOL
            # The zooms tried are hi, hi - step, ...: take the first at or below the limit.
            k = 0 if limit >= hi else int(np.ceil((hi - limit) / zoom_step - 1e-9))
            chosen = float(max(lo, hi - k * zoom_step))
        out.append(cam.with_ptz(zoom=chosen))
    return out


class VPFEngine(Controller):
    """The engine both configurations run; subclasses only fix the defaults."""

    name = "vpf-engine"
    Options = VPFOptions

    def run(self, problem: Problem, options: VPFOptions) -> Run:
        cams0 = list(problem.cameras)
        n = len(cams0)
        reach = np.array([_reach(c, problem.rho_min) for c in cams0])
        aims = _clamp_aims(initial_aims(problem, options), problem, reach) if n else np.zeros((0, 2))
        held = np.array([c.name in options.hold for c in cams0], dtype=bool)
        if held.any():
            aims[held] = initial_aims(problem, dataclasses.replace(options, init="current"))[held]
        potentials = camera_potentials(problem, options, aims, reach)
        # The forces see every camera at zoom 1, except held ones, which keep theirs.
        force_zoom = [c.zoom if h else c.zoom_range[0] for c, h in zip(cams0, held)]
        history = []
        best = None  # (objective, aims, iteration) of the best configuration visited
        t = 0
        for t in range(1, options.iterations + 1):
            cams = _aimed_all(problem, cams0, aims, force_zoom)
            views = covered_in_frames(cams, problem.grid, problem.visibility, problem.rho_min)
            covered = tuple(v.indices for v in views)
            if options.potential == "pq":
                charges = mean_camera_quality([v.frame for v in views], cams)
            else:
                charges = np.ones(n)
            gravity, repulsion = vpf_forces(problem, options, aims, covered, potentials, charges)
            move = options.alpha_g * options.gain_g * gravity + options.alpha_q * options.gain_q * repulsion
            length = np.linalg.norm(move, axis=1)
            move *= np.minimum(1.0, options.max_step / np.maximum(length, 1e-12))[:, None]
            move[held] = 0.0
            length[held] = 0.0
            force = np.linalg.norm(options.alpha_g * gravity + options.alpha_q * repulsion, axis=1)
            cov = Coverage.from_indices(covered, problem.grid.n_samples)
            history.append(history_entry(problem, t - 1, cams, float(force.max(initial=0.0)), cov,
                                         max_step=float(np.minimum(length, options.max_step).max(initial=0.0))))
            if best is None or history[-1]["objective"] > best[0]:
                best = (history[-1]["objective"], aims.copy(), t - 1)
            if n == 0 or np.all(np.minimum(length, options.max_step) < options.eps):
                break
            aims = _clamp_aims(aims + move, problem, reach)
        else:
            # The last move has not been scored yet.
            cams = _aimed_all(problem, cams0, aims, force_zoom)
            history.append(history_entry(problem, t, cams, float("nan")))
            if best is None or history[-1]["objective"] > best[0]:
                best = (history[-1]["objective"], aims.copy(), t)
        if options.keep_best and best is not None:
            aims = best[1]
        # Held cameras keep their pose exactly (re-aiming at their aim point would round it).
        cams = [c0 if h else c for c0, c, h in zip(cams0, _aimed_all(problem, cams0, aims, force_zoom), held)]
        covered = tuple(v.indices for v in covered_in_frames(cams, problem.grid, problem.visibility, problem.rho_min))
        cov = Coverage.from_indices(covered, problem.grid.n_samples)
        history.append(history_entry(problem, t, cams, float("nan"), cov,
                                     stage="forces", best_iteration=best[2] if best else 0))
        if options.zoom_step > 0:
            zoomed = region_partition_zoom(problem, cams, covered, options.zoom_step)
            cams = [c if h else z for c, z, h in zip(cams, zoomed, held)]
            cov = problem.coverage(cams)
            history.append(history_entry(problem, t, cams, float("nan"), cov, stage="zoom"))
        following: tuple[Follow, ...] = ()
        if options.pedestrian_iterations > 0 and problem.scene.pedestrians and n:
            cams, aims, following = pedestrian_stage(problem, options, cams, aims, history)
            cov = None
            if options.recover_restarts > 0:
                cams = self._recover(problem, options, cams, following, history)
        return Run(cams, history, t, cov, following, aims=aims.tolist())

    def _recover(self, problem: Problem, options: VPFOptions, cams: list[PTZCamera], following: tuple[Follow, ...],
                 history: list[dict]) -> list[PTZCamera]:
        """Let the cameras that follow nobody cover the scene again, from fresh starts.

        The pedestrian stage turns its following cameras away from the scene and
        leaves the others where they were. This runs the scene stage again with
        the following cameras held, from ``recover_restarts`` seeded random
        starts (alternating ``init`` "scene" and "camera"), and keeps the best
        by rho, the configuration it started from included: it can only gain.
        (ptz3d's addition; the paper's Algorithm 2 has no restarts.)
        """
        hold = tuple(sorted({f.camera for f in following if f.camera is not None}))
        if not hold:
            return cams
        here = problem.with_cameras(cams)
        best, score = cams, here.evaluate(cams).rho
        for k in range(options.recover_restarts):
            again = dataclasses.replace(options, init=("scene", "camera")[k % 2], seed=options.seed + 1 + k, hold=hold,
                                        iterations=options.recover_iterations, pedestrian_iterations=0,
                                        recover_restarts=0)
            r = self.solve(here, again)
            if r.evaluation.rho > score:
                best, score = list(r.cameras), r.evaluation.rho
        history.append(history_entry(problem, options.iterations, best, float("nan"), stage="recover"))
        return best


# --------------------------------------------------------------------------
# the pedestrian stage (2026 Algorithm 2)
# --------------------------------------------------------------------------

def follow_zoom(cam: PTZCamera, boxes: np.ndarray, margin: float = 1.0) -> float:
    """The zoom of a camera following pedestrians with these boxes (rows of (u, v, w, h)).

    Eq. 32 per pedestrian, the smallest over them, and no more than keeps
    every box within ``margin`` of the half image from the centre (zooming
    scales offsets from the image centre, and eq. 32 assumes a centred
    pedestrian; a margin below 1 leaves room for the pedestrian's next step).
    """
    W, H = cam.resolution
    lo, hi = cam.zoom_range
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    zoom = float(np.min(zoom_for_box(b, (W, H), cam.zoom, cam.zoom_range), initial=hi))
    b = b[~np.isnan(b[:, 0]) & (b[:, 2] > 0) & (b[:, 3] > 0)]
    if len(b):
        # Furthest box edge from the centre, as a fraction of the half image.
        edge = np.maximum(np.maximum(np.abs(b[:, 0] - W / 2), np.abs(b[:, 0] + b[:, 2] - W / 2)) / (W / 2),
                          np.maximum(np.abs(b[:, 1] - H / 2), np.abs(b[:, 1] + b[:, 3] - H / 2)) / (H / 2))
        edge = edge[edge > 0]
        if len(edge):
            zoom = min(zoom, margin * cam.zoom / float(edge.max()))
    return float(np.clip(np.floor(zoom * 1e6) / 1e6, lo, hi))


class GroupViews(NamedTuple):
    """The views of :func:`group_views`, one per candidate group that its camera can show.

    cameras : list of PTZCamera
    rows : (k,) int
        The candidate group (row of :class:`~ptz3d.control.groups.Groups`) of each view.
    aims : (k, 2) float
        Each view's particle: where its optical axis meets the ground, world metres.
    members : (k, n_ped) bool
        The group's members the view holds.
    seen, quality : (k, n_ped) bool, float
        What each view would see, and Q_p there (analytic boxes, :meth:`Problem.pedestrian_views`).
    """

    cameras: list[PTZCamera]
    rows: np.ndarray
    aims: np.ndarray
    members: np.ndarray
    seen: np.ndarray
    quality: np.ndarray


def group_views(problem: Problem, cams: list[PTZCamera], groups: Groups, reachable: np.ndarray,
                uncovered: np.ndarray, margin: float) -> GroupViews:
    """Up to two views of each candidate group: its camera aimed at the group's centroid at mid-body
    height at its widest zoom, kept where it shows an ``uncovered`` pedestrian (it covers most of the
    scene), and that view zoomed in by eq. 32 no further than keeps the members it shows in the image
    (:func:`follow_zoom` with ``margin``; left out when it cannot zoom in). Groups none of whose
    members the wide view shows are dropped. ``reachable`` is (n_cam, n_ped)
    (:meth:`Problem.pedestrian_reachable`), ``uncovered`` (n_ped,) bool.

    Aiming at the centroid and zooming so is where F_p (eq. 31) and eq. 32 settle for a
    group: the stage takes that pose directly instead of stepping toward it.
    """
    peds = problem.pedestrians
    # Aim at the members' mid-body height, so that eq. 32 can fill the image with a lone pedestrian.
    size = groups.members.sum(axis=1)
    middle = np.array([p.height for p in peds]) / 2.0 + problem.pedestrian_ground
    mid = (groups.members.astype(float) @ middle) / np.maximum(size, 1)
    # The particle: where the ray through that point meets the ground (the group's centroid when
    # the camera stands no higher), so that aiming at the particle gives this view again.
    owner = groups.owner
    ground = (groups.members.astype(float) @ problem.pedestrian_ground) / np.maximum(size, 1)
    centre = np.array([cams[i].position for i in owner], dtype=float).reshape(-1, 3)
    drop = centre[:, 2] - mid
    scale = np.where(drop > 1e-6, (centre[:, 2] - ground) / np.maximum(drop, 1e-6), 1.0)
    aims = centre[:, :2] + (groups.aims - centre[:, :2]) * scale[:, None]
    wide = _aimed_all(problem, [cams[i] for i in owner], aims, [cams[i].zoom_range[0] for i in owner])
    first = problem.pedestrian_views(wide, reachable[owner])
    inside = groups.members & first.seen
    rows = np.flatnonzero(inside.any(axis=1))
    zooms = np.array([follow_zoom(wide[k], first.boxes[k, inside[k]], margin) for k in rows])
    tight = rows[zooms > np.array([wide[k].zoom for k in rows])]
    views = [wide[k].with_ptz(zoom=z) for k, z in zip(rows, zooms) if z > wide[k].zoom]
    final = problem.pedestrian_views(views, reachable[owner[tight]])
    # Both the wide view (more of the scene) and the zoomed one (better Q_p): the cover chooses.
    far = rows[(first.seen[rows] & uncovered).any(axis=1)]
    return GroupViews([wide[k] for k in far] + views, np.concatenate([far, tight]), aims[np.concatenate([far, tight])],
                      np.concatenate([inside[far], inside[tight] & final.seen]),
                      np.concatenate([first.seen[far], final.seen]), np.concatenate([first.quality[far], final.quality]))


def _holds(samples: list[np.ndarray], cells: np.ndarray, n_samples: int) -> np.ndarray:
    """(len(samples), len(cells)) bool: each pedestrian's sample (-1 off the ground: never) is among each view's samples."""
    out = np.zeros((len(samples), len(cells)), dtype=bool)
    on = cells >= 0
    mark = np.zeros(n_samples, dtype=bool)
    for k, idx in enumerate(samples):
        mark[idx] = True
        out[k, on] = mark[cells[on]]
        mark[idx] = False
    return out


def pedestrian_stage(problem: Problem, options: VPFOptions, cams: list[PTZCamera], aims: np.ndarray,
                     history: list[dict]):
    """Algorithm 2's pedestrian stage as a cover of the pedestrians by groups, after the scene stage.

    One camera may hold several pedestrians in one view. The stage proposes,
    for every pedestrian and each of its ``group_cameras`` nearest cameras
    that can reach it, views of the pedestrians within each of
    ``group_radii`` of it (:func:`ptz3d.control.groups.group_anchors`,
    :func:`group_views`), and gives each camera at most one such view by a
    greedy maximum coverage (:func:`ptz3d.control.groups.greedy_cover`):
    pedestrians seen first, then pedestrians at Q_p > eps_p. A camera whose
    pedestrians all have Q_p > eps_p has nothing to gain and stays put, as in
    Algorithm 2; so does every camera the cover does not need, in the scene
    stage's pose. The decisions read :meth:`Problem.measured_views` (the box
    source's boxes): the current views once, and the views after the moves
    once; when those differ from what the analytic boxes predicted, a second
    round plans from them (at most three reads). Each pedestrian keeps its
    camera while that camera sees it (:func:`ptz3d.control.groups.followers`).
    The interpretation against Algorithm 2: docs/controllers.md
    ("Pedestrians").
    """
    peds = problem.pedestrians
    n_ped = len(peds)
    ped_xy = np.array([p.position for p in peds], dtype=float).reshape(-1, 2)
    cam_xy = np.array([c.position[:2] for c in cams], dtype=float).reshape(-1, 2)
    names = {c.name: i for i, c in enumerate(cams)}
    index = {p.name: j for j, p in enumerate(peds)}
    previous = np.full(n_ped, -1)
    for ped, cam in options.selection:
        if ped in index and cam in names:
            previous[index[ped]] = names[cam]
    cams, aims = list(cams), np.array(aims, dtype=float)
    reachable = problem.pedestrian_reachable(cams)
    ped_cells = problem.pedestrian_samples
    members = np.zeros((len(cams), n_ped), dtype=bool)
    now = problem.measured_views(cams)
    for t in range(min(options.pedestrian_iterations, 2)):
        groups = group_anchors(ped_xy, cam_xy, reachable, now.seen, previous, options.group_radii, options.group_cameras)
        views = group_views(problem, cams, groups, reachable, ~now.seen.any(axis=0), options.follow_margin)
        owner = groups.owner[views.rows]
        # Covered, as eq. 4 counts it: seen, and the sample of the pedestrian's cell covered.
        stay_samples = [v.indices for v in covered_in_frames(cams, problem.grid, problem.visibility, problem.rho_min)]
        samples = [v.indices for v in covered_in_frames(views.cameras, problem.grid, problem.visibility, problem.rho_min)]
        n_samples = problem.grid.n_samples
        choice = greedy_cover(now.seen & _holds(stay_samples, ped_cells, n_samples), now.quality, owner,
                              views.seen & _holds(samples, ped_cells, n_samples), views.quality, views.members, previous,
                              options.eps_p, stay_samples, samples, n_samples)
        moved = np.flatnonzero(choice >= 0)
        for i in moved:
            cams[i], aims[i], members[i] = views.cameras[choice[i]], views.aims[choice[i]], views.members[choice[i]]
        if len(moved):
            now = problem.measured_views(cams)
        history.append(history_entry(problem, t, cams, float("nan"), stage="pedestrians", moved=int(len(moved)),
                                     seen=int(now.seen.any(axis=0).sum()),
                                     well_seen=int((now.quality > options.eps_p).any(axis=0).sum())))
        predicted = views.seen[choice[moved]], views.quality[choice[moved]] > options.eps_p
        if (now.seen[moved] == predicted[0]).all() and ((now.quality[moved] > options.eps_p) == predicted[1]).all():
            break
    sel = followers(now.seen, now.quality, previous, members)
    q = now.quality
    history.append(history_entry(problem, options.pedestrian_iterations, cams, float("nan"), stage="pedestrians-done"))
    following = tuple(Follow(p.name, cams[sel[j]].name if sel[j] >= 0 else None,
                             float(q[sel[j], j]) if sel[j] >= 0 else 0.0, float(q[:, j].max(initial=0.0)))
                      for j, p in enumerate(peds))
    return cams, aims, following


class PQVPF(VPFEngine):
    """``pq-vpf``: the 2026 paper's perceptive-quality VPF (Algorithm 1 and section 3.2.2)."""

    name = "pq-vpf"
    Options = VPFOptions


@dataclasses.dataclass(frozen=True)
class SPMOptions(VPFOptions):
    """``spm-vpf`` defaults: the ICME 2022 potential with its gravity gain (see :class:`VPFOptions`)."""

    potential: Potential = "spm"
    gain_g: float = 0.02


class SPMVPF(VPFEngine):
    """``spm-vpf``: ICME 2022's scene-potential-map VPF with region-partition zoom."""

    name = "spm-vpf"
    Options = SPMOptions
