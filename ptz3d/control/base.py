"""What every controller shares: the Problem it solves and the Result it returns.

A controller is a class with a ``name``, an ``Options`` dataclass (its
documented defaults) and ``solve(problem, options) -> Result``. The registry
in :mod:`ptz3d.control` finds them by name, so the CLI, the experiments and the
plots treat every method alike.

Every controller is deterministic for a seed, records one history entry per
iteration (see :func:`history_entry`), and stops at ``iterations`` or earlier
by its own rule.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from typing import Any, ClassVar, NamedTuple, Protocol

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.coverage import Coverage, covered_samples
from ptz3d.grid import GroundGrid, check_cameras, make_grid
from ptz3d.mesh import scene_mesh
from ptz3d.metrics import (
    Evaluation, coverage_rate, evaluate_coverage, objective, overlap_rate, pedestrian_coverage, pedestrian_samples,
    target_coverage, target_sets,
)
from ptz3d.pedestrians import analytic_boxes, camera_pedestrian_quality
from ptz3d.quality import scene_quality
from ptz3d.scene import Scene
from ptz3d.visibility import Visibility


class PedestrianViews(NamedTuple):
    """How the cameras see the pedestrians (see :meth:`Problem.pedestrian_views`).

    boxes : (n_cam, n_ped, 4) float
        ``(u, v, w, h)`` pixels, NaN where the body misses the image.
    quality : (n_cam, n_ped) float
        Q_p, 0 where the camera does not cover the pedestrian.
    seen : (n_cam, n_ped) bool
        The pedestrian's sample is in the camera's X_ci.
    """

    boxes: np.ndarray
    quality: np.ndarray
    seen: np.ndarray


@dataclasses.dataclass(eq=False)
class Problem:
    """A scene made ready to solve: its grid, cached line of sight, and quality maps.

    Build it once with :meth:`from_scene`; every controller and every
    evaluation of a run share its visibility cache.
    """

    scene: Scene
    grid: GroundGrid
    visibility: Visibility
    rho_min: float = defaults.RHO_MIN
    weights: tuple[float, float, float] = defaults.RHO_WEIGHTS

    @classmethod
    def from_scene(cls, scene: Scene, rho_min: float = defaults.RHO_MIN, mesh=None,
                   weights: tuple[float, float, float] = defaults.RHO_WEIGHTS) -> "Problem":
        """Grid the scene and cast every camera's line of sight (``mesh`` defaults to the scene's)."""
        mesh = scene_mesh(scene) if mesh is None else mesh
        grid = make_grid(scene, mesh)
        check_cameras(scene, grid)
        vis = Visibility(grid, mesh, rho_min)
        vis.precompute(scene.cameras)
        return cls(scene, grid, vis, rho_min, weights)

    @property
    def cameras(self) -> tuple[PTZCamera, ...]:
        """The cameras as the scene sets them (the starting configuration)."""
        return self.scene.cameras

    def coverage(self, cameras: list[PTZCamera] | tuple[PTZCamera, ...]) -> Coverage:
        return covered_samples(cameras, self.grid, self.visibility, self.rho_min)

    def evaluate(self, cameras: list[PTZCamera] | tuple[PTZCamera, ...], cov: Coverage | None = None) -> Evaluation:
        cov = self.coverage(cameras) if cov is None else cov
        return evaluate_coverage(self.scene.with_cameras(cameras), self.grid, cov, self.weights)

    @functools.cached_property
    def scene_quality(self) -> np.ndarray:
        """(ny, nx) Q_s of the scene (2026 eq. 12) with the default weights."""
        return scene_quality(self.grid, self.scene.targets)

    @functools.cached_property
    def target_sets(self) -> list[np.ndarray]:
        """X_ti of every target: sorted sample numbers within its radius."""
        return target_sets(self.grid, self.scene)

    @functools.cached_property
    def pedestrian_samples(self) -> np.ndarray:
        """(np,) sample number of each pedestrian (-1 off the ground)."""
        return pedestrian_samples(self.grid, self.scene)

    @functools.cached_property
    def pedestrian_ground(self) -> np.ndarray:
        """(np,) ground height under each pedestrian, metres (0 off the ground)."""
        s = self.pedestrian_samples
        return np.where(s >= 0, self.grid.points[np.maximum(s, 0), 2], 0.0) if len(s) else np.zeros(0)

    def pedestrian_reachable(self, cameras) -> np.ndarray:
        """(n_cam, n_ped) bool: the line of sight from the camera to the pedestrian's cell is
        clear within its range at full zoom, so that some pan, tilt and zoom could show it."""
        peds = self.scene.pedestrians
        samples = self.pedestrian_samples
        out = np.zeros((len(cameras), len(peds)), dtype=bool)
        if not len(peds):
            return out
        r, c = self.grid.cell_of(np.array([p.position for p in peds], dtype=float))
        for i, cam in enumerate(cameras):
            vis = self.visibility(cam)
            rr, cc = r - vis.rows.start, c - vis.cols.start
            inside = (samples >= 0) & (rr >= 0) & (rr < vis.visible.shape[0]) & (cc >= 0) & (cc < vis.visible.shape[1])
            out[i, inside] = vis.visible[rr[inside], cc[inside]]
        return out

    def pedestrian_views(self, cameras, covered: tuple[np.ndarray, ...] | None = None) -> PedestrianViews:
        """Every pedestrian's box and Q_p in every camera (analytic boxes, 2026 eq. 18-23).

        A camera sees a pedestrian (the papers' P_j in X_ci) when the coverage
        model holds at the pedestrian's feet: the point projects into the image
        with at least rho_min px/m, and the line of sight to the sample of its
        cell is clear (line of sight is cached per sample). Elsewhere its
        quality is 0. ``covered`` is accepted for symmetry and unused: the
        feet, not the cell centre, decide, so a zoomed camera keeps a
        pedestrian whose cell centre falls just outside the image.
        """
        from ptz3d.camera import in_view

        peds = self.scene.pedestrians
        feet = np.column_stack([np.array([p.position for p in peds], dtype=float).reshape(-1, 2), self.pedestrian_ground])
        seen = self.pedestrian_reachable(cameras)
        for i, cam in enumerate(cameras):
            seen[i] &= in_view(feet, cam, self.rho_min)
        boxes = analytic_boxes(cameras, peds, self.pedestrian_ground)
        seen &= ~np.isnan(boxes[..., 0])
        quality = np.where(seen, camera_pedestrian_quality(cameras, boxes), 0.0) if len(cameras) else np.zeros((0, len(peds)))
        return PedestrianViews(boxes, quality, seen)

    @functools.cached_property
    def target_mask(self) -> np.ndarray:
        """(N,) bool, samples inside any target disk."""
        mask = np.zeros(self.grid.n_samples, dtype=bool)
        for s in self.target_sets:
            mask[s] = True
        return mask

    def sample_weights(self) -> np.ndarray:
        """(N,) weight of each sample in rho (eq. 5) up to the overlap term.

        rho = a1 (coverage - overlap) + a2 rho_t + a3 rho_p: a sample counts
        a1 / N, a target sample a further a2 / |targets|. Pedestrians are left
        to the pedestrian controllers.
        """
        a1, a2, _ = self.weights
        w = np.full(self.grid.n_samples, a1 / max(self.grid.n_samples, 1))
        n_t = int(self.target_mask.sum())
        if n_t:
            w[self.target_mask] += a2 / n_t
        return w


def history_entry(problem: Problem, iteration: int, cameras, max_force: float = float("nan"),
                  cov: Coverage | None = None, **extra: Any) -> dict[str, Any]:
    """One row of a controller's history: iteration, objective (rho), coverage, overlap, max force.

    Only the metrics of rho are computed (not the per-camera effectiveness), so
    that recording every iteration stays cheap; pass ``cov`` when it is known.
    """
    cov = problem.coverage(cameras) if cov is None else cov
    c, o = coverage_rate(cov), overlap_rate(cov)
    t = target_coverage(cov, problem.target_sets)
    p = pedestrian_coverage(cov, problem.pedestrian_samples)
    row = {"iteration": iteration, "objective": objective(c, o, t, p, problem.weights), "coverage": c,
           "overlap": o, "target_coverage": t, "max_force": float(max_force)}
    row.update(extra)
    return row


@dataclasses.dataclass
class Result:
    """What a controller returns.

    method : str
        Registered name of the controller.
    cameras : tuple of PTZCamera
        The chosen pan, tilt and zoom of every camera.
    evaluation : Evaluation
        Metrics of that configuration.
    history : list of dict
        One entry per iteration (see :func:`history_entry`).
    time_s : float
        Wall time of ``solve``, seconds (visibility of the Problem excluded).
    iterations : int
        Iterations run.
    options : dict
        The options used, defaults filled in.
    extra : dict
        Method-specific numbers (for example the MILP's bound and gap).
    """

    method: str
    cameras: tuple[PTZCamera, ...]
    evaluation: Evaluation
    history: list[dict[str, Any]]
    time_s: float
    iterations: int
    options: dict[str, Any]
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: the metrics of ``ptz3d evaluate --json`` plus method, iterations, time_s, history."""
        return self.evaluation.to_dict() | {
            "method": self.method,
            "iterations": self.iterations,
            "time_s": self.time_s,
            "options": self.options,
            "extra": self.extra,
            "history": self.history,
        }


class Controller(Protocol):
    """The interface of every controller (see the module docstring)."""

    name: ClassVar[str]
    Options: ClassVar[type]

    def solve(self, problem: Problem, options: Any) -> Result: ...


@dataclasses.dataclass(frozen=True)
class CommonOptions:
    """Options every controller takes.

    iterations : int
        Upper bound on iterations (the papers use 50).
    seed : int
        Seed of any randomness (NSGA-II, random restarts); deterministic per seed.
    """

    iterations: int = 50
    seed: int = 0


def finish(name: str, problem: Problem, cameras, history: list[dict], started: float, options: Any,
           iterations: int, **extra: Any) -> Result:
    """Build a Result: evaluate the final cameras, stamp the time and the options."""
    cameras = tuple(cameras)
    return Result(
        method=name, cameras=cameras, evaluation=problem.evaluate(cameras), history=history,
        time_s=time.perf_counter() - started, iterations=iterations,
        options=dataclasses.asdict(options), extra=extra,
    )
