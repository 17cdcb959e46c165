"""``vpf``: the classic rotational virtual potential field (Tao et al. 2007; Ma et al. 2009, VFA-ACE).

The 2026 paper's Appendix A and Algorithm 3 describe it. Each camera's coverage
centroid (the mean of the samples it covers, or its aim point when it covers
nothing) is a particle that runs on a circle around the camera. Neighbouring
centroids within ``r_c`` repel it with ``k_q / d_ij^2`` (eq. A1).

Only the tangential component F' of that repulsion counts (eq. A2), and only its
sign: the pan steps by a fixed ``delta_pan`` toward F'. The 3D variant (Ma et al.
2009, the one the ICME paper compares against) also steps the tilt by
``delta_tilt``, using the sign of the radial component. An outward push lowers
the tilt, so the camera looks further away.

The loop stops when every |F'| (and radial |F_r|) is below ``eps``, or after
``iterations``. Zoom stays at 1: VFA-ACE has no zoom. The method sees neither the
scene's layout nor its targets, which is what the papers' ablation shows.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from ptz3d.control.base import CommonOptions, Controller, Problem, Run, history_entry
from ptz3d.coverage import Coverage, covered_samples


@dataclasses.dataclass(frozen=True)
class RotationalOptions(CommonOptions):
    """Options of ``vpf``.

    k_q : float
        Repulsion constant, m^2.
    r_c : float
        Neighbour radius, metres.
    delta_pan_deg, delta_tilt_deg : float
        Fixed angular steps per iteration, degrees.
    eps : float
        Force threshold below which a particle is at rest.
    variant : "3d" or "2d"
        "3d" also steps the tilt (Ma et al. 2009); "2d" pans only (Tao et al. 2007).
    keep_best : bool
        Return the best configuration visited (by rho) rather than the last,
        as the VPF engine does, so that the two are compared alike.
    """

    k_q: float = 100.0
    r_c: float = 30.0
    delta_pan_deg: float = 5.0
    delta_tilt_deg: float = 2.0
    eps: float = 1e-3
    variant: Literal["3d", "2d"] = "3d"
    keep_best: bool = True


def coverage_centroids(problem: Problem, cams, covered: tuple[np.ndarray, ...]) -> np.ndarray:
    """(n, 2) mean of each camera's covered samples; its aim point (or position) when it covers none."""
    pts = problem.grid.points[:, :2]
    out = np.empty((len(cams), 2))
    for i, (cam, idx) in enumerate(zip(cams, covered)):
        if len(idx):
            out[i] = pts[idx].mean(axis=0)
        else:
            aim = problem.grid.aim_point(cam)
            out[i] = aim[:2] if aim is not None else cam.position[:2]
    return out


def repulsion(centroids: np.ndarray, k_q: float, r_c: float) -> np.ndarray:
    """(n, 2) sum over neighbours within r_c of ``k_q / d^2`` along unit(c_i - c_j) (eq. A1)."""
    diff = centroids[:, None, :] - centroids[None, :, :]
    d2 = np.einsum("ijk,ijk->ij", diff, diff)
    near = (d2 <= r_c * r_c) & (d2 > 1e-12)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(near[..., None], k_q * diff / (d2 * np.sqrt(d2))[..., None], 0.0)
    return f.sum(axis=1)


class RotationalVPF(Controller):
    name = "vpf"
    Options = RotationalOptions

    def run(self, problem: Problem, options: RotationalOptions) -> Run:
        cams = list(problem.cameras)
        n = len(cams)
        dpan, dtilt = math.radians(options.delta_pan_deg), math.radians(options.delta_tilt_deg)
        history = []
        best = None  # (objective, cameras) of the best configuration visited
        t = 0
        for t in range(1, options.iterations + 1):
            covered = tuple(covered_samples(cams, problem.grid, problem.visibility, problem.rho_min).indices)
            cov = Coverage.from_indices(covered, problem.grid.n_samples)
            force = repulsion(coverage_centroids(problem, cams, covered), options.k_q, options.r_c)
            pans = np.array([c.pan for c in cams])
            tangential = force[:, 0] * -np.sin(pans) + force[:, 1] * np.cos(pans)  # along increasing pan
            radial = force[:, 0] * np.cos(pans) + force[:, 1] * np.sin(pans)       # away from the camera
            if options.variant == "2d":
                radial = np.zeros(n)
            history.append(history_entry(problem, t - 1, cams, float(np.hypot(tangential, radial).max(initial=0.0)), cov))
            if best is None or history[-1]["objective"] > best[0]:
                best = (history[-1]["objective"], cams)
            moving_pan = np.abs(tangential) >= options.eps
            moving_tilt = np.abs(radial) >= options.eps
            if not (moving_pan.any() or moving_tilt.any()):
                break
            new = []
            for i, cam in enumerate(cams):
                pan = cam.pan + (dpan * np.sign(tangential[i]) if moving_pan[i] else 0.0)
                # An outward push lowers the tilt (the camera looks further out).
                tilt = cam.tilt - (dtilt * np.sign(radial[i]) if moving_tilt[i] else 0.0)
                new.append(cam.with_ptz(pan=pan, tilt=float(np.clip(tilt, *cam.tilt_range))))
            cams = new
        history.append(history_entry(problem, t, cams, float("nan"), stage="final"))
        if options.keep_best and best is not None and best[0] > history[-1]["objective"]:
            cams = best[1]
        return Run(cams, history, t)
