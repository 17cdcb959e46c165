"""``dccs``: gradient ascent of an anisotropic coverage functional (An & Shen 2021).

The baseline the VPF papers call DCCS ("distributed coverage control scheme"):
every camera climbs the gradient of one smooth coverage functional with
respect to its own pan, tilt and zoom.

The functional
--------------
.. math::

    H = \\sum_j w_j \\, \\operatorname{smax}_i q_i(X_j)

* ``q_i = Q_c`` of camera i (:func:`ptz3d.quality.camera_quality`,
  perspective x resolution, 2026 eq. 15-17) on the samples X_ci that the one
  coverage function (:func:`ptz3d.coverage.covered_by_camera`) says camera i
  covers, and 0 elsewhere. Q_c is 0 on the FoV border and ``exp(-10)`` at the
  range limit R(L_min), so ``q_i`` is continuous in (pan, tilt, zoom) even
  though the coverage test is a hard mask.
* ``w_j = Problem.sample_weights()``: ``a1 / N`` per sample plus ``a2 / |targets|``
  on target samples, so H is a weighted fraction of the ROI (at most a1 + a2).
* ``smax`` combines the cameras at a sample (option ``combine``):

  - ``"max"`` (default): the exact max. Each sample belongs to the camera that
    sees it best, a generalised Voronoi partition by perception quality; the
    gradient of camera i is then the change of its own cell's quality
    (the boundary terms cancel), which is what makes the scheme distributed.
    H is piecewise smooth; central finite differences handle the kinks.
  - ``"union"``: the probabilistic union ``1 - prod_i (1 - q_i)``, smooth, and
    it rewards a second view of a sample a little.
  - ``"softmax"``: ``T log(1 + sum_i (exp(q_i / T) - 1))``, a log-sum-exp
    measured from the uncovered baseline, smooth with temperature ``T``:
    exact where at most one camera covers a sample, between ``max`` and
    ``max + T log n`` elsewhere.

  All three have 0 as a neutral element: a camera that does not cover a
  sample changes nothing there.

The gradient
------------
Central finite differences with respect to each camera's (pan, tilt, log zoom),
in radians and natural-log units. Every camera's per-sample quality is cached
(:class:`CoverageFunctional`, per camera and as one sparse sample-by-camera
matrix), so a perturbation of camera i costs that one camera's coverage and
quality on its footprint window, and the change of H is summed over the
samples that the perturbed footprints touch.

A probe may step one FD step past a tilt or zoom bound: the model is defined
there (a tilt past nadir is the same view as pan + 180 deg, tilt 180 deg minus
it, with the image turned by 180 deg, which no coverage or quality term sees;
a zoom below L_min only shrinks the range). Only past L_max, where the line
of sight was never cast, the difference is one-sided. The gradient is then
projected: a component that pushes out of the box at an active bound is
zeroed, and that projected gradient is the one that steps, stops and is
recorded.

At nadir the view is symmetric, so ``H(tilt = 90 + s) = H(90 - s)`` and the
tilt derivative of a camera with no neighbour and no ROI edge in sight is 0
by symmetry; the pan derivative is 0 too (pan only turns the footprint about
the camera). That is the papers' "DCCS barely moves from the nadir start":
nothing here adds a kick to escape it. At nadir the (pan, tilt) chart can
only tilt along the current pan direction, so a camera stays put also when
the asymmetry (a ROI edge, a building, a neighbour) lies across that
direction. A camera that is asymmetric along it gets a non-zero gradient,
and since nadir is a minimum of its quality in tilt, it then keeps going:
how soon it leaves within ``iterations`` depends on ``gain`` (see
:class:`DCCSOptions`).

The step
--------
All cameras step at once from the same configuration: ``d = gain * g`` in
(rad, rad, log zoom), scaled down as one vector so that neither pan nor tilt
changes by more than ``max_step_deg`` and the zoom factor by no more than
``max_zoom_step``; tilt and zoom are then clamped to the camera's ranges
(a tilt range that ends at nadir is a bound of the chart, not of the view:
with ``through_nadir`` a step across it comes out on the other side).
When the joint step lowers H, it is halved (at most ``halvings`` times;
``halvings = 0`` is plain gradient ascent). If no halving raises H the
iteration ends the run ("no_ascent"). So with ``halvings > 0`` H never
decreases; rho = coverage - overlap + target coverage is not H and may.

Stops at ``iterations`` or when the largest projected gradient norm is below
``eps``. History: one entry per iteration, after its step, with ``max_force``
= the largest projected gradient norm of that iteration and ``H``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal, NamedTuple

import numpy as np
import scipy.sparse as sp

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.control.base import CommonOptions, Controller, Problem, Run, history_entry
from ptz3d.coverage import Coverage, covered_by_camera
from ptz3d.quality import camera_quality

Combine = Literal["max", "union", "softmax"]
COMBINES: tuple[Combine, ...] = ("max", "union", "softmax")

# Tilt range a finite-difference probe may use: one FD step past a bound is
# still a well-defined view (see the module docstring).
_PROBE_TILT_RANGE = (-0.5 * math.pi, math.pi)
# A parameter within this of a bound (radians or log zoom) counts as on it.
_BOUND_ATOL = 1e-12


@dataclasses.dataclass(frozen=True)
class DCCSOptions(CommonOptions):
    """Options of :class:`DCCS` (the module docstring defines each term).

    gain : float
        Step per unit gradient: ``d = gain * dH/dp``, radians (pan, tilt) or
        log zoom per unit of H (a weighted ROI fraction) per radian. The
        default 20 moves a nadir camera that a ROI edge cuts in half
        (``|dH/dtilt|`` about 3e-3 per radian on the protocol scenes) by about
        3 deg in its first iteration; once cameras tilt, most steps are cut to
        ``max_step_deg``. Escape from the nadir start depends on it: on
        ``protocol_scene("empty", 0)`` with 50 iterations, gain 1, 2, 3, 5,
        10, 20 end at 18, 20, 34, 71, 68, 76 % coverage (start 17 %).
    max_step_deg : float
        Largest pan or tilt change of one camera in one iteration, degrees.
    max_zoom_step : float
        Largest change of the zoom factor L in one iteration.
    fd_step_deg : float
        Central-difference step of pan and tilt, degrees.
    fd_step_log_zoom : float
        Central-difference step of log zoom (0.01 is about 1 % of L).
    eps : float
        Stop when every camera's projected gradient norm is below this
        (units of H per radian).
    combine : "max", "union" or "softmax"
        How the cameras' qualities at a sample combine (the smooth max).
    temperature : float
        T of ``combine="softmax"``, in units of Q_c; ignored otherwise.
    halvings : int
        Step halvings tried when a joint step lowers H; 0 accepts every step.
    through_nadir : bool
        Where the tilt range ends at nadir (90 deg), let a step that crosses it
        come out on the other side (pan + 180 deg, tilt 180 deg minus it, the
        same view) instead of stopping there; the tilt still ends in range.
        False clamps at 90 deg and projects the push out of the gradient.
    rho_work : float
        Pixel density of the working distance in Q_c's resolution term, px/m.
    """

    gain: float = 20.0
    max_step_deg: float = 5.0
    max_zoom_step: float = 0.5
    fd_step_deg: float = 0.5
    fd_step_log_zoom: float = 0.01
    eps: float = 1e-6
    combine: Combine = "max"
    temperature: float = 0.05
    halvings: int = 5
    through_nadir: bool = True
    rho_work: float = defaults.RHO_WORK

    def __post_init__(self) -> None:
        for name in ("gain", "max_step_deg", "max_zoom_step", "fd_step_deg", "fd_step_log_zoom", "temperature", "rho_work"):
            if not getattr(self, name) > 0:
                raise ValueError(f"dccs option {name} must be positive, got {getattr(self, name)!r}")
        if self.eps < 0:
            raise ValueError(f"dccs option eps must be >= 0, got {self.eps!r}")
        if self.halvings < 0:
            raise ValueError(f"dccs option halvings must be >= 0, got {self.halvings!r}")
        if self.combine not in COMBINES:
            raise ValueError(f"dccs option combine must be one of {', '.join(COMBINES)}, got {self.combine!r}")


# --------------------------------------------------------------------------
# the smooth max: reduce the other cameras, then merge one camera in
# --------------------------------------------------------------------------

def reduce_qualities(q: np.ndarray, combine: Combine = "max", temperature: float = 0.05) -> np.ndarray:
    """Aggregate of several cameras' qualities at each sample, ``(n, k) -> (k,)``.

    The aggregate's form depends on ``combine``: the max itself, ``prod(1 - q)``
    for ``"union"``, ``sum(exp(q/T) - 1)`` for ``"softmax"``. A row of zeros
    (a camera that does not cover the samples) leaves it unchanged.
    """
    if combine == "max":
        return q.max(axis=0, initial=0.0)
    if combine == "union":
        return np.prod(1.0 - q, axis=0)
    return np.expm1(q / temperature).sum(axis=0)


def merge_quality(aggregate: np.ndarray, q: np.ndarray, combine: Combine = "max", temperature: float = 0.05) -> np.ndarray:
    """smax at each sample of the cameras in ``aggregate`` (:func:`reduce_qualities`) and one more, ``q`` ``(k,)``."""
    if combine == "max":
        return np.maximum(aggregate, q)
    if combine == "union":
        return 1.0 - aggregate * (1.0 - q)
    return temperature * np.log1p(aggregate + np.expm1(q / temperature))


def coverage_functional(qualities: np.ndarray, weights: np.ndarray, combine: Combine = "max", temperature: float = 0.05) -> float:
    """H = sum_j w_j smax_i q_i(X_j).

    Parameters
    ----------
    qualities : (n_cameras, N) float
        Q_c of each camera at each sample, 0 where it does not cover it.
    weights : (N,) float
        Importance of each sample (``Problem.sample_weights()``).
    """
    agg = reduce_qualities(qualities, combine, temperature)
    return float(weights @ merge_quality(agg, np.zeros_like(agg), combine, temperature))


# --------------------------------------------------------------------------
# one camera's quality on the samples it covers
# --------------------------------------------------------------------------

class CameraSamples(NamedTuple):
    """What one camera contributes.

    indices : (k,) int64
        Sorted sample numbers X_ci (the coverage function).
    quality : (k,) float
        Q_c at those samples, in [0, 1].
    """

    indices: np.ndarray
    quality: np.ndarray


def camera_samples(problem: Problem, cam: PTZCamera, rho_work: float = defaults.RHO_WORK) -> CameraSamples:
    """X_ci and Q_c on it, for one camera (one camera's coverage, range-culled)."""
    idx = covered_by_camera(cam, problem.grid, problem.visibility, problem.rho_min)
    return CameraSamples(idx, camera_quality(problem.grid.points[idx], cam, rho_work).total)


def probe_camera(cam: PTZCamera, pan: float, tilt: float, log_zoom: float) -> PTZCamera:
    """A copy of ``cam`` at (pan, tilt, exp(log_zoom)) that may lie one FD step past a tilt or L_min bound.

    Only the ranges are widened, and the zoom range only downwards, so the
    camera keeps its line-of-sight cache entry (keyed by R(L_max)).
    """
    zoom = math.exp(log_zoom)
    return dataclasses.replace(
        cam, pan=pan, tilt=tilt, zoom=zoom, tilt_range=_PROBE_TILT_RANGE,
        zoom_range=(min(cam.zoom_range[0], zoom), cam.zoom_range[1]),
    )


# --------------------------------------------------------------------------
# the functional with every camera's quality cached
# --------------------------------------------------------------------------

def reduce_rows(by_sample: sp.csr_matrix, combine: Combine = "max", temperature: float = 0.05) -> np.ndarray:
    """:func:`reduce_qualities` of a sparse ``(k, n_cameras)`` quality matrix, one value per row, ``(k,)``.

    The dense reduction over axis 0 folds the cameras in one at a time, in
    camera order, and its terms for cameras that do not cover a sample are
    exact no-ops. This folds in the cameras present, in the same order, so
    the two agree to the last bit (a segmented sum such as ``np.add.reduceat``
    would not: it groups the terms its own way).
    """
    rows = by_sample.shape[0]
    out = np.full(rows, 1.0 if combine == "union" else 0.0)
    if not by_sample.nnz:
        return out
    row = np.repeat(np.arange(rows), np.diff(by_sample.indptr))
    camera, q = by_sample.indices, by_sample.data
    if combine == "max":
        np.maximum.at(out, row, q)  # order-free and exact
        return out
    order = np.argsort(camera, kind="stable")
    row, camera, q = row[order], camera[order], q[order]
    bounds = np.flatnonzero(np.diff(camera)) + 1
    for r, v in zip(np.split(row, bounds), np.split(q, bounds)):
        # One camera covers a sample once: r holds no repeats.
        if combine == "union":
            out[r] *= 1.0 - v
        else:
            out[r] += np.expm1(v / temperature)
    return out


def sample_major(samples: list[CameraSamples], n_samples: int) -> sp.csr_matrix:
    """``(N, n_cameras)`` CSR of Q_c: row = sample, column = camera (sorted), only covered pairs stored."""
    sizes = [len(s.indices) for s in samples]
    if not sum(sizes):
        return sp.csr_matrix((n_samples, len(samples)))
    owner = np.repeat(np.arange(len(samples)), sizes)
    idx = np.concatenate([s.indices for s in samples])
    q = np.concatenate([s.quality for s in samples])
    # Explicit zeros stay stored: a zero quality on the FoV border is still a covered sample.
    out = sp.csr_matrix((q, (idx, owner)), shape=(n_samples, len(samples)))
    out.sort_indices()
    return out


class CoverageFunctional:
    """H of a camera network, with each camera's per-sample quality cached.

    The qualities are kept per camera (its covered samples only) and, for the
    sums over samples, as one sparse sample-by-camera matrix: no dense
    ``(n_cameras, N)`` array is made.

    Parameters
    ----------
    problem : Problem
    cameras : sequence of PTZCamera
    combine, temperature : see :class:`DCCSOptions`
    rho_work : float
        px/m of Q_c's working distance.

    Attributes
    ----------
    cameras : list of PTZCamera
    samples : list of CameraSamples
        X_ci and Q_c of each camera.
    weights : (N,) float
    """

    def __init__(self, problem: Problem, cameras, combine: Combine = "max", temperature: float = 0.05,
                 rho_work: float = defaults.RHO_WORK):
        self.problem = problem
        self.combine = combine
        self.temperature = temperature
        self.rho_work = rho_work
        self.weights = problem.sample_weights()
        self.cameras = list(cameras)
        self.samples = [camera_samples(problem, c, rho_work) for c in self.cameras]
        self._by_sample = sample_major(self.samples, problem.grid.n_samples)

    # -- values --------------------------------------------------------------
    def value(self, samples: list[CameraSamples] | None = None) -> float:
        """H of the cached cameras (or of other per-camera samples)."""
        by_sample = self._by_sample if samples is None else sample_major(samples, self.problem.grid.n_samples)
        agg = reduce_rows(by_sample, self.combine, self.temperature)
        return float(self.weights @ merge_quality(agg, np.zeros_like(agg), self.combine, self.temperature))

    def coverage(self) -> Coverage:
        """The network's :class:`~ptz3d.coverage.Coverage`, from the cache (no recomputation)."""
        return Coverage.from_indices([s.indices for s in self.samples], self.problem.grid.n_samples)

    def contributions(self, i: int, variants: list[CameraSamples]) -> np.ndarray:
        """H with camera i replaced by each variant, up to one constant, ``(len(variants),)``.

        Summed only over the samples some variant covers; everywhere else a
        variant's q is 0 and every term is the same, so differences between
        the entries are exact differences of H.
        """
        touched = np.unique(np.concatenate([v.indices for v in variants]))
        others = self._by_sample[touched]            # a copy
        others.data[others.indices == i] = 0.0       # 0 is neutral in every combine
        agg = reduce_rows(others, self.combine, self.temperature)
        w = self.weights[touched]
        out = np.empty(len(variants))
        for k, v in enumerate(variants):
            q = np.zeros(len(touched))
            q[np.searchsorted(touched, v.indices)] = v.quality
            out[k] = w @ merge_quality(agg, q, self.combine, self.temperature)
        return out

    # -- gradient ------------------------------------------------------------
    def gradient(self, i: int, fd_step: float, fd_step_log_zoom: float) -> np.ndarray:
        """Central-difference dH/d(pan, tilt, log zoom) of camera i, ``(3,)``, per radian / per log unit.

        ``fd_step`` in radians. Past L_max the zoom difference is one-sided.
        """
        cam = self.cameras[i]
        p0 = np.array([cam.pan, cam.tilt, math.log(cam.zoom)])
        log_zmax = math.log(cam.zoom_range[1])
        steps = (fd_step, fd_step, fd_step_log_zoom)
        probes, spans = [], []
        for k in range(3):
            lo, hi = p0.copy(), p0.copy()
            lo[k] -= steps[k]
            hi[k] += steps[k]
            if k == 2:
                hi[k] = min(hi[k], log_zmax)
            probes += [probe_camera(cam, *lo), probe_camera(cam, *hi)]
            spans.append(hi[k] - lo[k])
        c = self.contributions(i, [camera_samples(self.problem, p, self.rho_work) for p in probes])
        return (c[1::2] - c[0::2]) / np.array(spans)

    # -- updates -------------------------------------------------------------
    def trial(self, moves: dict[int, PTZCamera]) -> tuple[float, dict[int, CameraSamples], list[CameraSamples]]:
        """H if the cameras in ``moves`` took their new values; the cache is left as it is."""
        samples = {i: camera_samples(self.problem, c, self.rho_work) for i, c in moves.items()}
        trial = [samples.get(i, s) for i, s in enumerate(self.samples)]
        return self.value(trial), samples, trial

    def accept(self, moves: dict[int, PTZCamera], samples: dict[int, CameraSamples], trial: list[CameraSamples]) -> None:
        """Take the values of a :meth:`trial`."""
        for i, c in moves.items():
            self.cameras[i] = c
        self.samples = trial
        self._by_sample = sample_major(trial, self.problem.grid.n_samples)


# --------------------------------------------------------------------------
# the controller
# --------------------------------------------------------------------------

def _nadir_bound(cam: PTZCamera) -> bool:
    """True when the camera's tilt range ends at nadir, a bound of the chart and not of the view."""
    return abs(cam.tilt_range[1] - 0.5 * math.pi) <= _BOUND_ATOL


def project_gradient(cam: PTZCamera, g: np.ndarray, through_nadir: bool = True) -> np.ndarray:
    """Zero the components of ``g`` (pan, tilt, log zoom) that push out of the tilt or zoom range at an active bound.

    With ``through_nadir`` a push past a nadir bound is kept: :func:`stepped`
    carries it over to the other side.
    """
    g = g.copy()
    t_lo, t_hi = cam.tilt_range
    upper_is_open = through_nadir and _nadir_bound(cam)
    if (cam.tilt <= t_lo + _BOUND_ATOL and g[1] < 0) or (cam.tilt >= t_hi - _BOUND_ATOL and g[1] > 0 and not upper_is_open):
        g[1] = 0.0
    z_lo, z_hi = (math.log(z) for z in cam.zoom_range)
    log_z = math.log(cam.zoom)
    if (log_z <= z_lo + _BOUND_ATOL and g[2] < 0) or (log_z >= z_hi - _BOUND_ATOL and g[2] > 0):
        g[2] = 0.0
    return g


def bounded_step(cam: PTZCamera, g: np.ndarray, options: DCCSOptions) -> np.ndarray:
    """``gain * g`` scaled down as one vector so pan and tilt move at most ``max_step_deg`` and L at most ``max_zoom_step``."""
    d = options.gain * g
    limits = np.array([math.radians(options.max_step_deg), math.radians(options.max_step_deg),
                       math.log1p(options.max_zoom_step / cam.zoom)])
    over = np.abs(d) / limits
    return d / max(1.0, float(over.max()))


def stepped(cam: PTZCamera, d: np.ndarray, through_nadir: bool = True) -> PTZCamera:
    """The camera after step ``d`` (pan, tilt, log zoom), tilt and zoom clamped to their ranges.

    With ``through_nadir`` and a tilt range that ends at nadir, a tilt past
    90 deg becomes the same view from the other side: pan + 180 deg, tilt
    180 deg minus it.
    """
    pan, tilt = cam.pan + d[0], cam.tilt + d[1]
    if through_nadir and _nadir_bound(cam) and tilt > 0.5 * math.pi:
        pan, tilt = pan + math.pi, math.pi - tilt
    tilt = float(np.clip(tilt, *cam.tilt_range))
    zoom = float(np.clip(cam.zoom * math.exp(d[2]), *cam.zoom_range))
    return cam.with_ptz(pan=pan, tilt=tilt, zoom=zoom)


def movement(start, end) -> dict[str, float]:
    """Mean |delta pan| and |delta tilt| (degrees, pan wrapped to [-180, 180)) and |delta zoom| between two configurations."""
    dp = [abs((math.degrees(b.pan - a.pan) + 180.0) % 360.0 - 180.0) for a, b in zip(start, end)]
    dt = [abs(math.degrees(b.tilt - a.tilt)) for a, b in zip(start, end)]
    dz = [abs(b.zoom - a.zoom) for a, b in zip(start, end)]
    return {"mean_abs_delta_pan_deg": float(np.mean(dp)) if dp else 0.0,
            "mean_abs_delta_tilt_deg": float(np.mean(dt)) if dt else 0.0,
            "mean_abs_delta_zoom": float(np.mean(dz)) if dz else 0.0}


class DCCS(Controller):
    """Gradient ascent of the anisotropic coverage functional over every camera's (pan, tilt, zoom)."""

    name = "dccs"
    Options = DCCSOptions

    def run(self, problem: Problem, options: DCCSOptions) -> Run:
        field = CoverageFunctional(problem, problem.cameras, options.combine, options.temperature, options.rho_work)
        h = field.value()
        h_initial = h
        history: list[dict] = []
        stop = "iterations"
        fd = math.radians(options.fd_step_deg)
        for it in range(1, options.iterations + 1):
            grads = [project_gradient(c, field.gradient(i, fd, options.fd_step_log_zoom), options.through_nadir)
                     for i, c in enumerate(field.cameras)]
            force = max((float(np.linalg.norm(g)) for g in grads), default=0.0)
            if force < options.eps:
                history.append(history_entry(problem, it, field.cameras, force, field.coverage(), H=h, step_scale=0.0))
                stop = "eps"
                break
            steps = {i: bounded_step(c, g, options) for i, (c, g) in enumerate(zip(field.cameras, grads)) if np.any(g)}
            scale, accepted = 1.0, False
            for _ in range(options.halvings + 1):
                moves = {i: stepped(field.cameras[i], scale * d, options.through_nadir) for i, d in steps.items()}
                h_new, samples, q = field.trial(moves)
                if options.halvings == 0 or h_new >= h:
                    field.accept(moves, samples, q)
                    h, accepted = h_new, True
                    break
                scale *= 0.5
            history.append(history_entry(problem, it, field.cameras, force, field.coverage(), H=h,
                                         step_scale=scale if accepted else 0.0))
            if not accepted:
                stop = "no_ascent"
                break
        return Run(field.cameras, history, len(history),
                   H_initial=h_initial, H_final=h, stop=stop, **movement(problem.cameras, field.cameras))
