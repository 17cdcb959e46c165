"""Coverage metrics (2026 paper eq. 1-5, ICME 2022 eq. 1), all from one :class:`~ptz3d.coverage.Coverage`.

Fractions are in [0, 1]. Targets and pedestrians are scored on the ground
samples: a target is the set of samples within its radius (X_ti), a static
pedestrian is the sample whose cell holds its position (the papers take
P_i in X). A scene without targets (or pedestrians) has target (pedestrian)
coverage 0 and contributes nothing to rho; the counts say which case it is.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.coverage import Coverage, covered_samples
from ptz3d.grid import GroundGrid
from ptz3d.occlusion import pedestrian_visibility
from ptz3d.scene import Scene
from ptz3d.site import Site


def coverage_rate(cov: Coverage) -> float:
    """rho_coverage (eq. 1): |union of X_ci| / |X|."""
    return float(cov.covered.mean()) if len(cov.counts) else 0.0


def overlap_rate(cov: Coverage) -> float:
    """rho_overlap (eq. 2): samples covered by two or more cameras, over |X|."""
    return float(cov.overlapped.mean()) if len(cov.counts) else 0.0


def target_sets(grid: GroundGrid, scene: Scene) -> list[np.ndarray]:
    """X_ti for every target: sorted sample numbers within its radius."""
    return [grid.samples_in_disk(t.position, t.radius) for t in scene.targets]


def target_coverage(cov: Coverage, sets: list[np.ndarray]) -> float:
    """rho_t (eq. 3): covered share of the union of the targets' samples (0 without targets)."""
    union = np.unique(np.concatenate(sets)) if sets else np.zeros(0, dtype=np.int64)
    return float(cov.covered[union].mean()) if len(union) else 0.0


def target_fractions(cov: Coverage, sets: list[np.ndarray]) -> np.ndarray:
    """(nt,) covered share of each target's samples (0 for a target with no ground sample)."""
    return np.array([cov.covered[s].mean() if len(s) else 0.0 for s in sets], dtype=float)


def target_successes(cov: Coverage, sets: list[np.ndarray], threshold: float = defaults.TARGET_SUCCESS) -> np.ndarray:
    """(nt,) bool: a target succeeds when at least ``threshold`` of its samples are covered."""
    return target_fractions(cov, sets) >= threshold


def pedestrian_samples(grid: GroundGrid, scene: Scene) -> np.ndarray:
    """(np,) sample number of each pedestrian's position (-1 when it is off the ground)."""
    if not scene.pedestrians:
        return np.zeros(0, dtype=np.int64)
    return grid.nearest_sample(np.array([p.position for p in scene.pedestrians]))


def pedestrian_coverage(cov: Coverage, samples: np.ndarray) -> float:
    """rho_p (eq. 4): share of pedestrians standing on a covered sample (0 without pedestrians)."""
    if len(samples) == 0:
        return 0.0
    ok = samples >= 0
    hit = np.zeros(len(samples), dtype=bool)
    hit[ok] = cov.covered[samples[ok]]
    return float(hit.mean())


def objective(coverage: float, overlap: float, target: float, pedestrian: float,
              weights: tuple[float, float, float] = defaults.RHO_WEIGHTS) -> float:
    """rho (eq. 5) = a1 (rho_coverage - rho_overlap) + a2 rho_t + a3 rho_p."""
    a1, a2, a3 = weights
    return a1 * (coverage - overlap) + a2 * target + a3 * pedestrian


def camera_effectiveness(cov: Coverage, grid: GroundGrid, cameras: list[PTZCamera] | tuple[PTZCamera, ...]) -> np.ndarray:
    """Camera effectiveness g (ICME eq. 1) of every camera, ``(n,)``.

    ``g = p cos(gamma) / (1 - omega)`` with p = |X_ci| / |X| (the camera's
    cover rate), omega = the share of |X| that only this camera covers, and
    gamma = the mean angle between the ground normal (+z) and the lines from
    the covered samples to the camera. 0 for a camera that covers nothing;
    inf when one camera alone covers every sample.
    """
    n = max(len(cov.counts), 1)
    sizes = np.array([len(idx) for idx in cov.indices], dtype=np.int64)
    out = np.zeros(len(cameras))
    if sizes.sum() == 0:
        return out
    # All cameras at once: each covered sample tagged with its camera, sums per camera by bincount.
    owner = np.repeat(np.arange(len(cameras)), sizes)
    idx = np.concatenate(cov.indices)
    centre = np.array([cam.position for cam in cameras], dtype=float)
    vx, vy, vz = (np.repeat(centre[:, k], sizes) - grid.points[idx, k] for k in range(3))
    angle = np.arccos(np.clip(vz / np.sqrt(vx * vx + vy * vy + vz * vz), -1.0, 1.0))
    seen = sizes > 0
    gamma = np.bincount(owner, weights=angle, minlength=len(cameras))[seen] / sizes[seen]
    omega = np.bincount(owner, weights=cov.counts[idx] == 1, minlength=len(cameras))[seen] / n
    p = sizes[seen] / n
    with np.errstate(divide="ignore"):
        out[seen] = np.where(omega >= 1.0, np.inf, p * np.cos(gamma) / (1.0 - omega))
    return out


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """The metrics of one camera configuration; :meth:`to_dict` is ``ptz3d evaluate --json``."""

    coverage: float
    overlap: float
    target_coverage: float
    target_fractions: tuple[float, ...]
    target_successes: int
    targets: int
    pedestrian_coverage: float
    pedestrians: int
    rho: float
    samples: int
    cameras: tuple[dict[str, Any], ...]

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {"cameras": [dict(c) for c in self.cameras], "target_fractions": list(self.target_fractions)}


def evaluate_coverage(scene: Scene, grid: GroundGrid, cov: Coverage,
                      weights: tuple[float, float, float] = defaults.RHO_WEIGHTS) -> Evaluation:
    """Every metric of a computed coverage."""
    sets = target_sets(grid, scene)
    c, o = coverage_rate(cov), overlap_rate(cov)
    t = target_coverage(cov, sets)
    p = pedestrian_coverage(cov, pedestrian_samples(grid, scene))
    fractions = target_fractions(cov, sets)
    successes = target_successes(cov, sets)
    g = camera_effectiveness(cov, grid, scene.cameras)
    pans = np.round(np.degrees([cam.pan for cam in scene.cameras]), 9).tolist()
    tilts = np.round(np.degrees([cam.tilt for cam in scene.cameras]), 9).tolist()
    cams = tuple(
        {"name": cam.name, "pan": pan, "tilt": tilt, "zoom": cam.zoom, "covered": len(idx), "effectiveness": gi}
        for cam, pan, tilt, idx, gi in zip(scene.cameras, pans, tilts, cov.indices, g.tolist())
    )
    return Evaluation(
        coverage=c, overlap=o, target_coverage=t, target_fractions=tuple(float(f) for f in fractions),
        target_successes=int(np.count_nonzero(successes)), targets=len(sets),
        pedestrian_coverage=p, pedestrians=len(scene.pedestrians), rho=objective(c, o, t, p, weights),
        samples=grid.n_samples, cameras=cams,
    )


def evaluate(scene: Scene, site=None, weights: tuple[float, float, float] = defaults.RHO_WEIGHTS) -> Evaluation:
    """Metrics for the cameras as the scene sets them, on ``site`` (built from the scene when not given)."""
    site = Site.from_scene(scene) if site is None else site
    visibility = pedestrian_visibility(site.visibility, scene.pedestrians, scene.pedestrians_occlude)
    return evaluate_coverage(scene, site.grid, covered_samples(scene.cameras, site.grid, visibility), weights)
