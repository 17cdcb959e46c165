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
  analytic box (eq. 20-21, the box of the shared rule below), so the first
  term is the "distance between pedestrian bounding boxes and the center of
  the image".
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


S_i is the set of pedestrians that camera i sees by the project's single
rule, :meth:`ptz3d.control.base.Problem.pedestrian_views` (the rule of
``csdvsn``, ``pq-vpf`` and the experiments too): the coverage model of
:mod:`ptz3d.coverage` holds at the pedestrian's feet (in the image with at
least rho_min px/m, and a clear line of sight to the sample of its cell) and
its analytic box is in the image. The Q_p reported in ``Result.extra`` is that
rule's Q_p, so every method is scored alike. Each camera's utility depends
only on its own view, so the cameras are updated all at once (taking them
one after another would make the same moves). Every accepted move raises its
camera's utility by more than its step cost, so the climb cannot cycle; it
stops when no camera moves or after ``iterations``. A camera that sees no
pedestrian and cannot gain one in one step keeps its pose.

The weights and steps are not in the 2026 paper (nor its Giordano citation's
numbers); the defaults make the three rewards comparable (each in [0, 1] per
pedestrian) and the step cost small against one pan step's centring gain
(about 0.05 of d_I for 2 degrees at zoom 1 and 60 degrees of hfov).

Shared with ``csdvsn``
----------------------
Neither baseline defines what a camera sees of a pedestrian: both ask
:meth:`Problem.pedestrian_views` (boxes, Q_p, seen) and
:meth:`Problem.pedestrian_reachable`. Only the report put in ``Result.extra``
(:func:`qp_report`) is shared from this module.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control.base import CommonOptions, Controller, Problem, Run, history_entry
from ptz3d.pedestrians import best_cameras, body_centres, centre_distance
from ptz3d.quality import camera_quality


def qp_report(pedestrians, cameras, quality: np.ndarray) -> tuple[list[dict[str, Any]], float]:
    """Each pedestrian's best camera by Q_p and that Q_p, and their mean (0 without pedestrians).

    ``quality`` is ``problem.pedestrian_views(cameras).quality``. Returns
    ``([{"name", "camera", "qp"}, ...], mean_qp)``; ``camera`` is None where
    no camera sees the pedestrian.
    """
    best, qp = best_cameras(quality)
    rows = [{"name": p.name, "camera": cameras[b].name if b >= 0 else None, "qp": float(v)}
            for p, b, v in zip(pedestrians, best, qp)]
    return rows, float(np.mean(qp)) if len(qp) else 0.0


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


def camera_utility(problem: Problem, cam: PTZCamera, centres: np.ndarray, options: VSNTMTOptions) -> float:
    """U_i of a camera posed as ``cam``, without the step cost (module docstring).

    ``centres`` are the pedestrians' body centres, (np, 3) metres.
    """
    views = problem.pedestrian_views([cam])
    seen = views.seen[0]
    if not seen.any():
        return 0.0
    d = centre_distance(views.boxes[0, seen], cam.resolution)
    q_c = camera_quality(centres[seen], cam).total
    return float(options.w_centre * np.sum(1.0 - d) + options.w_view * np.mean(q_c) + options.w_count * seen.sum())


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


def best_move(problem: Problem, cam: PTZCamera, centres: np.ndarray, options: VSNTMTOptions) -> PTZCamera:
    """The pose of the neighbourhood with the highest ``U - w_step * steps``; ``cam`` itself on ties."""
    best, score = cam, camera_utility(problem, cam, centres, options)
    for new, steps in neighbours(cam, options)[1:]:
        s = camera_utility(problem, new, centres, options) - options.w_step * steps
        if s > score + 1e-12:
            best, score = new, s
    return best


class VSNTMT(Controller):
    name = "vsntmt"
    Options = VSNTMTOptions

    def run(self, problem: Problem, options: VSNTMTOptions) -> Run:
        cams = list(problem.cameras)
        peds = problem.scene.pedestrians
        centres = body_centres(peds, problem.pedestrian_ground)
        cov = problem.coverage(cams)
        rows, mean_qp = qp_report(peds, cams, problem.pedestrian_views(cams).quality)
        start_qp = mean_qp
        history = [history_entry(problem, 0, cams, cov=cov, mean_qp=mean_qp, moved=0)]
        t = 0
        if peds:
            for t in range(1, options.iterations + 1):
                new = [best_move(problem, c, centres, options) for c in cams]
                moved = sum(a != b for a, b in zip(new, cams))
                if moved == 0:
                    break
                cams = new
                cov = problem.coverage(cams)
                rows, mean_qp = qp_report(peds, cams, problem.pedestrian_views(cams).quality)
                history.append(history_entry(problem, t, cams, cov=cov, mean_qp=mean_qp, moved=moved))
        return Run(cams, history, t,
                   pedestrians=rows, mean_qp=mean_qp, mean_qp_start=start_qp)
