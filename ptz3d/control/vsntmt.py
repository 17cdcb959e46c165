"""``vsntmt``: utility-based PTZ control for pedestrians (Giordano et al. 2022), a 2026 baseline.

The source
----------
The 2026 paper compares its pedestrian controller against "the tracking of
multiple targets in the visual sensor network (VSNTMT) [25]" (J. Giordano,
M. Lazzaretto, G. Michieletto, A. Cenedese, "Visual Sensor Networks for Indoor
Real-Time Surveillance and Tracking of Multiple Targets", Sensors 22(7) 2661,
2022) and describes it in two sentences only. Section 4, *Baselines*: "The
VSNTMT method defines a utility function that takes into account several
factors, including the distance between pedestrian bounding boxes and the
center of the image, the view quality of the camera, the number of targets
covered by the camera, and the minimal steps of camera parameter
adjustments." Section 2: "multiple utility functions to evaluate the
perception quality of pedestrians, including the distance from the center,
the view quality, the number of cameras per target, and the minimum parameter
adjustments." Section 4.2 reports that with VSNTMT "the camera for P_4 was
updated to a better position. However, the perception quality for P_4
declined": its utility is not the paper's Q_p.

The interpretation implemented here
-----------------------------------
Each camera i climbs its own utility over a small discrete neighbourhood of
PTZ moves: stay; pan +-``pan_step_deg``; tilt +-``tilt_step_deg``; zoom
+-``zoom_step`` (tilt and zoom clamped to their ranges). With S_i the
pedestrians camera i sees (below), a move m scores

    U_i(m) = w_centre * sum_{j in S_i} (1 - d_j / d_I)       box centre to image centre (eq. 20-21)
           + w_view   * mean_{j in S_i} Q_c(C_i, P_j)          camera view quality (eq. 15-17)
           + w_count  * |S_i|                                  targets covered
           - w_step   * (|dpan|/pan_step + |dtilt|/tilt_step + |dzoom|/zoom_step)

* d_j / d_I is :func:`ptz3d.pedestrians.centre_distance` of the pedestrian's
  analytic box (eq. 20-21), so the first term is the "distance between
  pedestrian bounding boxes and the center of the image".
* "The view quality of the camera" is the camera perception quality Q_c
  (perspective x resolution, 2026 eq. 15-17, :func:`ptz3d.quality.camera_quality`)
  at the pedestrian's body centre: a camera-side quality, not the pedestrian
  box quality Q_p that the 2026 paper scores with (which is why the two can
  disagree, as its section 4.2 observes). Its resolution factor is what makes
  a zoom move worth its step.
* "The number of targets covered by the camera" is |S_i|.
* "The minimal steps of camera parameter adjustments" is a cost per step, so a
  camera only moves when the gain pays for the move; the stay move costs
  nothing and wins ties.

A pedestrian j is in S_i when it is in X_ci (the sample of the cell it stands
on is covered by camera i: image, line of sight and pixel density, the
coverage model of :mod:`ptz3d.coverage`) and its analytic box exists. Each
camera's utility depends only on its own view, so the cameras are updated all
at once (taking them one after another would make the same moves). Every
accepted move raises its camera's utility by more than its step cost, so the
climb cannot cycle; it stops when no camera moves or after ``iterations``.
A camera that sees no pedestrian and cannot gain one in one step keeps its pose.

The weights and steps are not in the 2026 paper (nor its Giordano citation's
numbers); the defaults make the three rewards comparable (each in [0, 1] per
pedestrian) and the step cost small against one pan step's centring gain
(about 0.05 of d_I for 2 degrees at zoom 1 and 60 degrees of hfov).

Shared with ``csdvsn``
----------------------
The pedestrian bookkeeping both baselines need lives here: the pedestrians
at time 0 with the ground under them (:func:`pedestrian_context`), the X_ci
rule for pedestrians (:func:`pedestrians_in_view`) and the per-pedestrian
report put in ``Result.extra`` (:func:`pedestrian_report`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, NamedTuple

import numpy as np

from ptz3d.camera import PTZCamera, in_view
from ptz3d.control.base import CommonOptions, Problem, Result, finish, history_entry
from ptz3d.coverage import Coverage
from ptz3d.pedestrians import (
    analytic_boxes, best_cameras, body_centres, camera_pedestrian_quality, centre_distance, pedestrians_at,
)
from ptz3d.quality import camera_quality
from ptz3d.scene import Pedestrian


# --------------------------------------------------------------------------
# pedestrians on the grid (shared with csdvsn)
# --------------------------------------------------------------------------

class PedestrianContext(NamedTuple):
    """The pedestrians of a problem as the pedestrian baselines see them; fixed for a solve.

    pedestrians : tuple of Pedestrian
        The scene's pedestrians at time 0 (a walker faces along its path).
    samples : (np,) int64
        Sample of the cell each one stands in (``problem.pedestrian_samples``), -1 off the ground.
    ground_z : (np,) float
        Ground height under each, metres (0 off the ground).
    feet : (np, 3) float
        World point of each one's sample, metres (its position at z 0 off the ground).
    centres : (np, 3) float
        Body centres, half the body height above the ground, metres.
    reach : (n_cam, np) bool
        The sample lies in camera i's visibility domain: in line of sight and
        within ``R(L_max) = cam.range(rho_min, zoom=zoom_range[1])``. Positions
        never move, so this holds for every pan, tilt and zoom.
    """

    pedestrians: tuple[Pedestrian, ...]
    samples: np.ndarray
    ground_z: np.ndarray
    feet: np.ndarray
    centres: np.ndarray
    reach: np.ndarray


def pedestrian_context(problem: Problem) -> PedestrianContext:
    """Gather the pedestrians, the ground under them and each camera's reach (see :class:`PedestrianContext`)."""
    grid = problem.grid
    peds = pedestrians_at(problem.scene.pedestrians, 0.0)
    samples = np.asarray(problem.pedestrian_samples, dtype=np.int64)
    on = samples >= 0
    ground_z = np.where(on, grid.points[np.maximum(samples, 0), 2] if len(grid.points) else 0.0, 0.0)
    xy = np.array([p.position for p in peds], dtype=float).reshape(-1, 2)
    feet = np.column_stack([xy, np.zeros(len(peds))])
    feet[on] = grid.points[samples[on]]
    # Row and column of every ground sample (samples are numbered row-major over the ground cells).
    cells = np.argwhere(grid.ground)
    reach = np.zeros((len(problem.cameras), len(peds)), dtype=bool)
    if on.any():
        rc = cells[samples[on]]
        for i, cam in enumerate(problem.cameras):
            vis = problem.visibility(cam)
            r, c = rc[:, 0] - vis.rows.start, rc[:, 1] - vis.cols.start
            inside = (r >= 0) & (r < vis.visible.shape[0]) & (c >= 0) & (c < vis.visible.shape[1])
            hit = np.zeros(len(rc), dtype=bool)
            hit[inside] = vis.visible[r[inside], c[inside]]
            reach[i, on] = hit
    return PedestrianContext(peds, samples, ground_z, feet, body_centres(peds, ground_z), reach)


def pedestrians_in_view(ctx: PedestrianContext, i: int, cam: PTZCamera, rho_min: float) -> np.ndarray:
    """(np,) bool: pedestrians in X_ci of camera ``i`` posed as ``cam``.

    The coverage model's test (:func:`ptz3d.coverage.covered_by_camera`) at
    the pedestrians' samples only: line of sight (``ctx.reach``) and
    :func:`ptz3d.camera.in_view` (image and pixel density), without the whole footprint.
    """
    return ctx.reach[i] & in_view(ctx.feet, cam, rho_min)


def pedestrian_quality_matrix(problem: Problem, ctx: PedestrianContext, cameras,
                              cov: Coverage | None = None) -> np.ndarray:
    """(n_cam, np) Q_p (2026 eq. 18-23) of each pedestrian in each camera, 0 where it is not in X_ci.

    Boxes are the analytic ones; X_ci comes from ``cov`` (computed when not given).
    """
    cameras = list(cameras)
    cov = problem.coverage(cameras) if cov is None else cov
    seen = np.zeros((len(cameras), len(ctx.pedestrians)), dtype=bool)
    for i, idx in enumerate(cov.indices):
        seen[i] = (ctx.samples >= 0) & np.isin(ctx.samples, idx)
    boxes = analytic_boxes(cameras, ctx.pedestrians, ctx.ground_z)
    return np.where(seen, camera_pedestrian_quality(cameras, boxes), 0.0)


def pedestrian_report(problem: Problem, ctx: PedestrianContext, cameras,
                      cov: Coverage | None = None) -> tuple[list[dict[str, Any]], float]:
    """Each pedestrian's best camera and best Q_p, and the mean best Q_p (0 without pedestrians).

    Returns ``([{"name", "camera", "qp"}, ...], mean_qp)``; ``camera`` is None
    where no camera has the pedestrian in X_ci.
    """
    cameras = list(cameras)
    q = pedestrian_quality_matrix(problem, ctx, cameras, cov)
    best, qp = best_cameras(q)
    rows = [{"name": p.name, "camera": cameras[b].name if b >= 0 else None, "qp": float(v)}
            for p, b, v in zip(ctx.pedestrians, best, qp)]
    return rows, float(np.mean(qp)) if len(qp) else 0.0


# --------------------------------------------------------------------------
# the controller
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class VSNTMTOptions(CommonOptions):
    """Options of ``vsntmt`` (the utility is in the module docstring).

    pan_step_deg : float
        One pan step, degrees (default 2).
    tilt_step_deg : float
        One tilt step, degrees (default 2).
    zoom_step : float
        One zoom step, zoom factor (default 1).
    w_centre : float
        Weight of the centring reward, sum of ``1 - d / d_I`` (default 1).
    w_view : float
        Weight of the mean camera quality Q_c at the pedestrians (default 1).
    w_count : float
        Weight of the number of pedestrians seen (default 1).
    w_step : float
        Cost of one step of pan, tilt or zoom (default 0.01, a fifth of one
        pan step's centring gain at zoom 1).

    ``iterations`` bounds the moves of each camera (default 50); ``seed`` is unused (no randomness).
    """

    pan_step_deg: float = 2.0
    tilt_step_deg: float = 2.0
    zoom_step: float = 1.0
    w_centre: float = 1.0
    w_view: float = 1.0
    w_count: float = 1.0
    w_step: float = 0.01

    def __post_init__(self) -> None:
        for name in ("pan_step_deg", "tilt_step_deg", "zoom_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"vsntmt: {name} must be positive, got {getattr(self, name)}")


# (pan, tilt, zoom) steps of the neighbourhood; "stay" first so that it wins ties.
MOVES = ((0, 0, 0), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


def camera_utility(problem: Problem, ctx: PedestrianContext, i: int, cam: PTZCamera, options: VSNTMTOptions) -> float:
    """U_i of camera ``i`` posed as ``cam``, without the step cost (module docstring)."""
    seen = pedestrians_in_view(ctx, i, cam, problem.rho_min)
    if not seen.any():
        return 0.0
    peds = [p for p, s in zip(ctx.pedestrians, seen) if s]
    boxes = analytic_boxes([cam], peds, ctx.ground_z[seen])[0]
    ok = ~np.isnan(boxes[:, 0])
    if not ok.any():
        return 0.0
    d = centre_distance(boxes[ok], cam.resolution)
    q_c = camera_quality(ctx.centres[seen][ok], cam).total
    return float(options.w_centre * np.sum(1.0 - d) + options.w_view * np.mean(q_c) + options.w_count * ok.sum())


def neighbours(cam: PTZCamera, options: VSNTMTOptions) -> list[tuple[PTZCamera, float]]:
    """The poses one move away and their size in steps; "stay" first, clamped duplicates of it dropped."""
    dpan, dtilt = math.radians(options.pan_step_deg), math.radians(options.tilt_step_deg)
    out = [(cam, 0.0)]
    for mp, mt, mz in MOVES[1:]:
        tilt = float(np.clip(cam.tilt + mt * dtilt, *cam.tilt_range))
        zoom = float(np.clip(cam.zoom + mz * options.zoom_step, *cam.zoom_range))
        steps = abs(mp) + abs(tilt - cam.tilt) / dtilt + abs(zoom - cam.zoom) / options.zoom_step
        if steps < 1e-9:
            continue
        out.append((cam.with_ptz(pan=cam.pan + mp * dpan, tilt=tilt, zoom=zoom), steps))
    return out


def best_move(problem: Problem, ctx: PedestrianContext, i: int, cam: PTZCamera, options: VSNTMTOptions) -> PTZCamera:
    """The pose of the neighbourhood with the highest ``U - w_step * steps``; ``cam`` itself on ties."""
    best, score = cam, camera_utility(problem, ctx, i, cam, options)
    for new, steps in neighbours(cam, options)[1:]:
        s = camera_utility(problem, ctx, i, new, options) - options.w_step * steps
        if s > score + 1e-12:
            best, score = new, s
    return best


class VSNTMT:
    name = "vsntmt"
    Options = VSNTMTOptions

    def solve(self, problem: Problem, options: VSNTMTOptions) -> Result:
        started = time.perf_counter()
        cams = list(problem.cameras)
        ctx = pedestrian_context(problem)
        cov = problem.coverage(cams)
        rows, mean_qp = pedestrian_report(problem, ctx, cams, cov)
        start_qp = mean_qp
        history = [history_entry(problem, 0, cams, cov=cov, mean_qp=mean_qp, moved=0)]
        t = 0
        if ctx.pedestrians:
            for t in range(1, options.iterations + 1):
                new = [best_move(problem, ctx, i, c, options) for i, c in enumerate(cams)]
                moved = sum(a != b for a, b in zip(new, cams))
                if moved == 0:
                    break
                cams = new
                cov = problem.coverage(cams)
                rows, mean_qp = pedestrian_report(problem, ctx, cams, cov)
                history.append(history_entry(problem, t, cams, cov=cov, mean_qp=mean_qp, moved=moved))
        return finish(self.name, problem, cams, history, started, options, t,
                      pedestrians=rows, mean_qp=mean_qp, mean_qp_start=start_qp)
