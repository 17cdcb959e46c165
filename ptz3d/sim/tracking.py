"""Pedestrian tracking with camera hand-off (2026 paper Appendix E).

Time runs in steps of ``dt`` seconds. At step 0 the network first covers the
scene (``pq-vpf``'s scene stage from the cameras as given, ``scene_iterations0``
iterations); that configuration's coverage is the *scene-only* reference.
Then at every step:

1. the pedestrians move (:func:`ptz3d.pedestrians.at_time`);
2. the scene stage runs a few iterations from the current pointing, holding
   the cameras that follow pedestrians, so the others re-cover the scene;
3. the pedestrian stage (Algorithm 2) keeps each pedestrian's camera while it
   still sees it, hands the pedestrian to the camera with the best Q_p when it
   does not (a *hand-off*), and pulls and zooms the cameras whose pedestrian's
   Q_p is at or below eps_p.

A pedestrian is *visible at all* at a step when some camera has a clear line
of sight to it within its range at full zoom (the visibility cache), that is
when some pan, tilt and zoom could show it; the goal is that it is covered at
every such step.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, solve
from ptz3d.control.base import Follow
from ptz3d.pedestrians import BoxSource, pedestrians_at
from ptz3d.site import Site


@dataclasses.dataclass(frozen=True)
class TrackOptions:
    """How a tracking run steps.

    duration, dt : float
        Seconds simulated and the time step (default 1 s).
    alpha : (float, float, float)
        alpha_g, alpha_q, alpha_p (Appendix E: 1, 1, 5).
    scene_iterations0 : int
        Scene-stage iterations of the first step (the scene-only start).
    scene_iterations, pedestrian_iterations : int
        Iterations of each stage at every later step.
    seed : int
        Seed of the first step's random start (unused with ``init = "current"``).
    init : str
        Where the first step's scene stage starts: ``"current"`` (the cameras
        as the scene file sets them) or ``"camera"`` (the papers' random start).
    """

    duration: float
    dt: float = 1.0
    alpha: tuple[float, float, float] = (1.0, 1.0, 5.0)
    scene_iterations0: int = 50
    scene_iterations: int = 3
    pedestrian_iterations: int = 10
    seed: int = 0
    init: str = "camera"


class TrackResult(NamedTuple):
    """steps: one dict per step (see :func:`step_record`); summary: the run's totals;
    cameras: the cameras at each step; pedestrians: the pedestrians at each step."""

    steps: list[dict[str, Any]]
    summary: dict[str, Any]
    cameras: list[tuple[PTZCamera, ...]]
    pedestrians: list[tuple]


def visible_at_all(problem: Problem) -> np.ndarray:
    """(n_ped,) True where some camera could show the pedestrian (:meth:`Problem.pedestrian_reachable`)."""
    return problem.pedestrian_reachable(problem.cameras).any(axis=0)


@dataclasses.dataclass(frozen=True)
class TrackState:
    """Where a tracking run stands after a step: the cameras and who follows whom.

    cameras : tuple of PTZCamera
        Their pan, tilt and zoom after the step.
    following : tuple of Follow
        For each pedestrian, the camera following it (None for none) and its Q_p.
    """

    cameras: tuple[PTZCamera, ...]
    following: tuple[Follow, ...] = ()

    @property
    def selection(self) -> tuple[tuple[str, str], ...]:
        """(pedestrian, camera) of every followed pedestrian: the next step keeps these while it can."""
        return tuple((f.pedestrian, f.camera) for f in self.following if f.camera is not None)

    @property
    def held(self) -> tuple[str, ...]:
        """The cameras that follow someone: the next step's scene stage leaves them where they are."""
        return tuple(sorted({f.camera for f in self.following if f.camera is not None}))


def track(site: Site, options: TrackOptions, progress: Callable[[int, int], None] | None = None,
          box_source: BoxSource | None = None) -> TrackResult:
    """Run the tracking simulation on a site (its scene's cameras and walking pedestrians).

    ``progress(step, n_steps)`` is called after each step. ``box_source``
    gives the boxes the pedestrian stage decides on and reports Q_p from (the
    images the cameras send at each step, :meth:`Problem.measured_views`);
    None: the analytic boxes.
    """
    if not options.dt > 0 or not options.duration >= 0:
        raise ValueError(f"dt must be > 0 and duration >= 0 (got dt={options.dt}, duration={options.duration})")
    a_g, a_q, a_p = options.alpha
    n_steps = int(np.floor(options.duration / options.dt + 1e-9)) + 1
    scene = site.scene
    start = solve(Problem(site), "pq-vpf", init=options.init, iterations=options.scene_iterations0, seed=options.seed,
                  alpha_g=a_g, alpha_q=a_q)
    scene_only = start.evaluation.coverage
    state = TrackState(tuple(start.cameras))
    steps, cam_history, ped_history = [], [], []
    for k in range(n_steps):
        t = k * options.dt
        peds = pedestrians_at(scene.pedestrians, t)
        problem = Problem(site, state.cameras, peds, box_source=box_source, time=t)
        result = solve(problem, "pq-vpf", init="current", iterations=0 if k == 0 else options.scene_iterations,
                       pedestrian_iterations=options.pedestrian_iterations, alpha_g=a_g, alpha_q=a_q, alpha_p=a_p,
                       selection=state.selection, hold=state.held)
        state = TrackState(tuple(result.cameras), result.following)
        # Reachability depends on where the cameras stand, not where they point.
        steps.append(step_record(k, t, state, visible_at_all(problem), result.evaluation.coverage))
        cam_history.append(state.cameras)
        ped_history.append(peds)
        if progress is not None:
            progress(k + 1, n_steps)
    return TrackResult(steps, summarise(steps, scene_only), cam_history, ped_history)


def step_record(k: int, t: float, state: TrackState, visible: np.ndarray, coverage: float) -> dict[str, Any]:
    """One line of ``steps.jsonl``: time, each camera's PTZ (degrees), each pedestrian's camera and Q_p, coverage."""
    return {
        "step": k,
        "time": t,
        "scene_coverage": coverage,
        "cameras": [{"name": c.name, "pan": float(np.degrees(c.pan)), "tilt": float(np.degrees(c.tilt)),
                     "zoom": float(c.zoom)} for c in state.cameras],
        "pedestrians": [{"name": f.pedestrian, "camera": f.camera, "qp": f.qp, "visible": bool(v)}
                        for f, v in zip(state.following, visible)],
    }


def summarise(steps: list[dict[str, Any]], scene_only: float) -> dict[str, Any]:
    """The run's totals: per pedestrian covered fraction, hand-offs, mean and minimum Q_p."""
    names = [p["name"] for p in steps[0]["pedestrians"]] if steps else []
    peds = []
    for j, name in enumerate(names):
        track_ = [s["pedestrians"][j] for s in steps]
        covered = np.array([p["camera"] is not None for p in track_])
        visible = np.array([p["visible"] for p in track_])
        qp = np.array([p["qp"] for p in track_])
        cams = [p["camera"] for p in track_]
        handoffs = sum(1 for a, b in zip(cams, cams[1:]) if a is not None and b is not None and a != b)
        peds.append({
            "name": name,
            "covered_fraction": float(covered.mean()),
            "visible_fraction": float(visible.mean()),
            "covered_when_visible": float(covered[visible].mean()) if visible.any() else 1.0,
            "handoffs": handoffs,
            "mean_qp": float(qp.mean()),
            "min_qp": float(qp.min()),
        })
    coverage = np.array([s["scene_coverage"] for s in steps])
    return {
        "steps": len(steps),
        "mean_scene_coverage": float(coverage.mean()) if len(coverage) else 0.0,
        "min_scene_coverage": float(coverage.min()) if len(coverage) else 0.0,
        "scene_only_coverage": float(scene_only),
        "pedestrians": peds,
    }
