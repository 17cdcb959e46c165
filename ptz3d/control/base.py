"""What every controller shares: the Problem it solves and the Result it returns.

A controller is a :class:`Controller` with a ``name``, an ``Options``
dataclass (its documented defaults) and ``run(problem, options) -> Run``;
the one run template, :meth:`Controller.solve`, turns that into a
:class:`Result`. The registry
in :mod:`ptz3d.control` finds them by name, so the CLI, the experiments and the
plots treat every method alike.

Every controller is deterministic for a seed, records one history entry per
iteration (see :func:`history_entry`), and stops at ``iterations`` or earlier
by its own rule.
"""

from __future__ import annotations

import contextvars
import dataclasses
import functools
import time
from typing import Any, Callable, ClassVar, NamedTuple

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera, in_view
from ptz3d.coverage import Coverage, covered_samples
from ptz3d.metrics import (
    Evaluation, coverage_rate, evaluate_coverage, objective, overlap_rate, pedestrian_coverage, pedestrian_samples,
    target_coverage, target_sets,
)
from ptz3d.occlusion import OccludedVisibility, pedestrian_visibility
from ptz3d.pedestrians import BoxSource, analytic_boxes, body_centres, camera_pedestrian_quality
from ptz3d.requirements import (
    LevelFootprint, RequirementReport, RequirementSet, best_levels, level_footprints,
    met_masks, pedestrian_box_densities, pedestrian_reach_density, reachable_shares, shares_of,
)
from ptz3d.scene import Scene
from ptz3d.site import Site, check_mounts
from ptz3d.visibility import Visibility


class Follow(NamedTuple):
    """One pedestrian after a pedestrian stage: the camera that follows it and how well it sees it.

    pedestrian : str
    camera : str or None
        The following camera's name, None when no camera sees the pedestrian.
    qp : float
        Q_p of the pedestrian in that camera (0 without one).
    best_qp : float
        The best Q_p any camera has of it.
    """

    pedestrian: str
    camera: str | None
    qp: float
    best_qp: float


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


class Problem:
    """A site and a camera configuration: what a controller solves and an evaluation scores.

    Any number of problems share one :class:`~ptz3d.site.Site` (its mesh,
    raycaster, grid and line-of-sight cache); a problem only adds the cameras,
    the pedestrians where they stand now, and the weights of rho.

    Parameters
    ----------
    site : Site
    cameras : sequence of PTZCamera, optional
        Default: the site's installed cameras. Their mounts are checked against the site.
    pedestrians : sequence of Pedestrian, optional
        Default: the scene's (a tracker passes where they are at its step).
    weights : (float, float, float)
        alpha_1..3 of rho (2026 eq. 5).
    box_source : BoxSource, optional
        Where :meth:`measured_views` takes the pedestrians' boxes from: the
        camera images (:class:`ptz3d.render.boxes.RenderBoxSource`, or a
        detector, :class:`ptz3d.render.detectors.HOGBoxSource`). None: the
        analytic boxes, which :meth:`pedestrian_views` always uses.
    time : float
        The moment the pedestrians stand for, seconds: a box source renders
        the walkers' gait then (a tracker passes its step's time).
    """

    def __init__(self, site: Site, cameras=None, pedestrians=None,
                 weights: tuple[float, float, float] = defaults.RHO_WEIGHTS, box_source: BoxSource | None = None,
                 time: float = 0.0):
        self.site = site
        self.cameras = site.scene.cameras if cameras is None else tuple(cameras)
        # The site checked its own mounts; cameras standing elsewhere are checked here.
        if [c.position for c in self.cameras] != [c.position for c in site.scene.cameras]:
            check_mounts(self.cameras, site.grid, site.scene.source)
        self.pedestrians = site.scene.pedestrians if pedestrians is None else tuple(pedestrians)
        self.weights = weights
        self.box_source = box_source
        self.time = float(time)
        self._visibility_at: dict[float, Visibility | OccludedVisibility] = {}   # by density (visibility_at)
        self._sight: dict[tuple, np.ndarray] = {}                               # by camera position (pedestrian_sight)

    @classmethod
    def from_scene(cls, scene: Scene, rho_min: float = defaults.RHO_MIN, mesh=None,
                   weights: tuple[float, float, float] = defaults.RHO_WEIGHTS) -> "Problem":
        """Build the scene's site (``mesh`` defaults to the scene's) and pose its cameras on it."""
        return cls(Site.from_scene(scene, rho_min, mesh=mesh), weights=weights)

    def with_cameras(self, cameras) -> "Problem":
        """The same site and pedestrians with other cameras (for example a controller's result)."""
        return Problem(self.site, cameras, self.pedestrians, self.weights, self.box_source, self.time)

    # What the site owns, under the names every controller uses.
    grid = property(lambda self: self.site.grid, doc="The site's ground grid.")
    rho_min = property(lambda self: self.site.rho_min, doc="Minimum pixel density, px/m.")

    @functools.cached_property
    def visibility(self) -> Visibility | OccludedVisibility:
        """The line of sight of the coverage model: the site's cache, less the pedestrians' shadows.

        With pedestrians and the scene's ``pedestrians_occlude`` on, an
        :class:`~ptz3d.occlusion.OccludedVisibility` over the site's cache for
        where these pedestrians stand (built once per problem); otherwise the
        site's :class:`~ptz3d.visibility.Visibility` itself.
        """
        return pedestrian_visibility(self.site.visibility, self.pedestrians, self.site.scene.pedestrians_occlude,
                                     self.pedestrian_ground)

    @functools.cached_property
    def scene(self) -> Scene:
        """The site's scene with these cameras and pedestrians."""
        return dataclasses.replace(self.site.scene, cameras=self.cameras, pedestrians=self.pedestrians)

    def coverage(self, cameras: list[PTZCamera] | tuple[PTZCamera, ...]) -> Coverage:
        return covered_samples(cameras, self.grid, self.visibility, self.rho_min)

    def evaluate(self, cameras: list[PTZCamera] | tuple[PTZCamera, ...], cov: Coverage | None = None) -> Evaluation:
        cov = self.coverage(cameras) if cov is None else cov
        return evaluate_coverage(self.scene.with_cameras(cameras), self.grid, cov, self.weights)

    @functools.cached_property
    def target_sets(self) -> list[np.ndarray]:
        """X_ti of every target: sorted sample numbers within its radius."""
        return target_sets(self.grid, self.scene)

    @functools.cached_property
    def target_mask(self) -> np.ndarray:
        """(N,) bool, samples inside any target disk."""
        mask = np.zeros(self.grid.n_samples, dtype=bool)
        for s in self.target_sets:
            mask[s] = True
        return mask

    @functools.cached_property
    def pedestrian_samples(self) -> np.ndarray:
        """(np,) sample number of each pedestrian (-1 off the ground)."""
        return pedestrian_samples(self.grid, self.scene)

    @functools.cached_property
    def pedestrian_ground(self) -> np.ndarray:
        """(np,) terrain height under each pedestrian, metres (:meth:`GroundGrid.ground_height`)."""
        if not self.pedestrians:
            return np.zeros(0)
        return self.grid.ground_height(np.array([p.position for p in self.pedestrians], dtype=float))

    def pedestrian_reachable(self, cameras) -> np.ndarray:
        """(n_cam, n_ped) bool: the line of sight from the camera to the pedestrian's cell is
        clear within its range at full zoom, so that some pan, tilt and zoom could show it.

        When pedestrians occlude (:attr:`visibility`), the mesh decides for the
        cell and no other pedestrian's body may stand across the line of sight
        to the middle of this one's (:func:`ptz3d.occlusion.pedestrians_hidden`);
        the shadows on the ground do not hide a pedestrian whose body is seen.
        """
        peds = self.pedestrians
        out = np.zeros((len(cameras), len(peds)), dtype=bool)
        if not len(peds):
            return out
        r, c = self.grid.cell_of(np.array([p.position for p in peds], dtype=float))
        vis = self.visibility
        occluded = isinstance(vis, OccludedVisibility)
        for i, cam in enumerate(cameras):
            out[i] = (vis.base if occluded else vis).visible_cells(cam, r, c)
        if occluded and len(cameras):
            out &= ~vis.hidden_pedestrians(cameras)
        return out

    def pedestrian_views(self, cameras, reachable: np.ndarray | None = None) -> PedestrianViews:
        """Every pedestrian's box and Q_p in every camera (analytic boxes, 2026 eq. 18-23).

        A camera sees a pedestrian (the papers' P_j in X_ci) when the coverage
        model holds at the pedestrian's feet: the point projects into the image
        with at least rho_min px/m, and the line of sight to the sample of its
        cell is clear (line of sight is cached per sample). Elsewhere its
        quality is 0. The feet, not the cell centre, decide, so a zoomed
        camera keeps a pedestrian whose cell centre falls just outside the
        image. ``reachable`` ((n_cam, n_ped) bool) is
        :meth:`pedestrian_reachable` of these cameras when the caller has it:
        it depends on where a camera stands, not where it points, so every
        view proposed for one camera shares that camera's row.
        """
        peds = self.pedestrians
        feet = np.column_stack([np.array([p.position for p in peds], dtype=float).reshape(-1, 2), self.pedestrian_ground])
        if reachable is None:
            seen = self.pedestrian_reachable(cameras)
        else:
            seen = np.array(reachable, dtype=bool).reshape(len(cameras), len(peds))
        for i, cam in enumerate(cameras):
            seen[i] &= in_view(feet, cam, self.rho_min)
        boxes = analytic_boxes(cameras, peds, self.pedestrian_ground)
        seen &= ~np.isnan(boxes[..., 0])
        quality = np.where(seen, camera_pedestrian_quality(cameras, boxes), 0.0) if len(cameras) else np.zeros((0, len(peds)))
        return PedestrianViews(boxes, quality, seen)

    def measured_views(self, cameras) -> PedestrianViews:
        """What the cameras' images show of the pedestrians: :meth:`pedestrian_views` with the box source's boxes.

        The decisions of the pedestrian stage (who follows whom, whose Q_p is
        at or below eps_p, the Q_p reported) read these; its iterations in
        between predict with the analytic boxes. A camera sees a pedestrian
        when the coverage model holds (:meth:`pedestrian_views`) and the source
        gives a box (visible pixels, or a matched detection); Q_p is computed
        from that box. Only the cameras whose model sees someone are asked
        (rendered), the others see no one. Without a box source this is
        :meth:`pedestrian_views`.
        """
        views = self.pedestrian_views(cameras)
        if self.box_source is None or not len(cameras) or not len(self.pedestrians):
            return views
        boxes = np.full(views.boxes.shape, np.nan)
        ask = np.flatnonzero(views.seen.any(axis=1))
        if len(ask):
            boxes[ask] = self.box_source([cameras[i] for i in ask], self.pedestrians, self.pedestrian_ground,
                                         time=self.time)
        seen = views.seen & ~np.isnan(boxes[..., 0])
        quality = np.where(seen, camera_pedestrian_quality(cameras, boxes), 0.0)
        return PedestrianViews(boxes, quality, seen)

    def pedestrian_details(self, cameras) -> list[dict[str, Any]]:
        """Each pedestrian's perception in its best camera, one dict per pedestrian (``evaluate --json``).

        ``name``; ``covered``: some camera sees it (the rule of
        :meth:`pedestrian_views`); ``camera``: the one with the highest Q_p
        (None when none sees it); its analytic ``box`` ``[x0, y0, x1, y1]``
        pixels; and ``q_pr``, ``q_pv``, ``q_p`` there (2026 eq. 18-23; eq.
        20's d is the box centre's distance from the image centre, over the
        half diagonal, docs/conventions.md). 0 and None where none sees it.
        """
        from ptz3d.pedestrians import best_cameras, resolution_quality, view_quality

        views = self.pedestrian_views(cameras)
        best, q = best_cameras(views.quality)
        out = []
        for j, p in enumerate(self.pedestrians):
            row: dict[str, Any] = {"name": p.name, "covered": bool(best[j] >= 0), "camera": None, "box": None,
                                   "q_pr": 0.0, "q_pv": 0.0, "q_p": 0.0}
            if best[j] >= 0:
                cam, box = cameras[best[j]], views.boxes[best[j], j]
                size = np.asarray(cam.resolution, dtype=float)
                row.update(camera=cam.name, box=[float(box[0]), float(box[1]), float(box[0] + box[2]), float(box[1] + box[3])],
                           q_pr=float(resolution_quality(box, size)), q_pv=float(view_quality(box, size)), q_p=float(q[j]))
            out.append(row)
        return out

    # ------------------------------------------------------------------
    # operational requirements (ptz3d.requirements)
    # ------------------------------------------------------------------

    @functools.cached_property
    def requirements(self) -> RequirementSet:
        """The scene's requirements on this grid (the implicit one, weighted as rho, without ``[[requirements]]``)."""
        return RequirementSet.build(self.scene, self.grid, self.site.roi_samples, self.rho_min, self.rho_weights())

    def visibility_at(self, rho: float) -> Visibility | OccludedVisibility:
        """The coverage model's line of sight (:attr:`visibility`) reaching out to density ``rho``, px/m."""
        if rho >= self.rho_min:
            return self.visibility
        if rho not in self._visibility_at:
            self._visibility_at[rho] = pedestrian_visibility(self.site.at_density(rho).visibility, self.pedestrians,
                                                             self.site.scene.pedestrians_occlude, self.pedestrian_ground)
        return self._visibility_at[rho]

    def level_footprints(self, cameras) -> list[LevelFootprint]:
        """Each camera's samples at the requirements' densities (:func:`ptz3d.requirements.level_footprints`)."""
        levels = self.requirements.levels
        return level_footprints(cameras, self.grid, self.visibility_at(float(levels[0])), levels)

    @functools.cached_property
    def pedestrian_centres(self) -> np.ndarray:
        """(np, 3) the middle of each pedestrian's body, world metres."""
        return body_centres(self.pedestrians, self.pedestrian_ground)

    def pedestrian_sight(self, cameras) -> np.ndarray:
        """(n_cam, n_ped) bool: the line of sight to the middle of each body is clear.

        Of the mesh, and of the other bodies when the pedestrians occlude
        (:meth:`OccludedVisibility.hidden_pedestrians`). It depends on where a
        camera stands only, so it is kept per position.
        """
        from ptz3d.raycast import line_of_sight

        cache = self._sight
        out = np.zeros((len(cameras), len(self.pedestrians)), dtype=bool)
        if not len(self.pedestrians):
            return out
        for i, cam in enumerate(cameras):
            key = tuple(cam.position)
            if key not in cache:
                raycaster = self.site.raycaster
                cache[key] = np.ones(len(self.pedestrians), dtype=bool) if raycaster is None else \
                    line_of_sight(raycaster, cam.center, self.pedestrian_centres)
            out[i] = cache[key]
        if isinstance(self.visibility, OccludedVisibility) and len(cameras):
            out &= ~self.visibility.hidden_pedestrians(cameras)
        return out

    def pedestrian_densities(self, cameras) -> np.ndarray:
        """(n_cam, n_ped) the density each camera gives each pedestrian's box, px/m (0: not met at any density)."""
        return pedestrian_box_densities(cameras, self.pedestrians, self.pedestrian_ground, self.pedestrian_sight(cameras))

    def requirement_score(self, cameras, cov: Coverage | None = None, reachable: bool = False,
                          met: list[np.ndarray] | None = None) -> RequirementReport:
        """How these cameras meet every requirement: per-requirement shares and the requirement score.

        The one objective of placement, tours and the requirement-aware
        controllers (:mod:`ptz3d.requirements`). ``cov``, the coverage of
        ``cameras`` when known, spares a second coverage pass for the implicit
        requirement; ``met``, their :meth:`requirement_met` when known (a
        figure draws it), spares the whole pass; ``reachable`` adds each share
        some pose could reach.
        """
        reqs = self.requirements
        shares = shares_of(reqs, self.requirement_met(cameras, cov) if met is None else met)
        reach = tuple(float(x) for x in self.requirement_reachable()) if reachable else None
        return RequirementReport(reqs.requirements, reqs.sizes, tuple(float(x) for x in shares), reach,
                                 reqs.score_of(shares), reqs.implicit)

    def site_scores(self, cameras, cov: Coverage | None = None) -> dict[str, Any]:
        """The shares of a pointing measured against the site's ceilings: what ``evaluate`` and ``result.json`` add.

        ``reachable`` and ``coverage_of_reachable``
        (:func:`ptz3d.reachable.reachable_share`), and the requirements with
        their reachable shares (:meth:`requirement_score`, ``reachable=True``).
        """
        from ptz3d.reachable import reachable_share

        cameras = tuple(cameras)
        cov = self.coverage(cameras) if cov is None else cov
        return reachable_share(self.site, cameras, cov).to_dict() | \
            self.requirement_score(cameras, cov, reachable=True).to_dict()

    def requirement_met(self, cameras, cov: Coverage | None = None) -> list[np.ndarray]:
        """Per requirement, (n_r,) bool: which of its samples (``requirements.samples[r]``), or
        pedestrians (all of them, in scene order), the cameras meet (:func:`ptz3d.requirements.met_masks`).

        ``cov``, the coverage of ``cameras`` when known, gives the implicit
        requirement's samples without a second coverage pass.
        """
        reqs = self.requirements
        cameras = tuple(cameras)
        if reqs.implicit and cov is not None:
            best = cov.covered.astype(np.int8)          # levels = (rho_min,): covered is level 1
        else:
            best = best_levels(self.level_footprints(cameras), self.grid.n_samples)
        ped_best = np.zeros(len(self.pedestrians))
        if len(reqs.pedestrian_rows) and cameras:
            ped_best = self.pedestrian_densities(cameras).max(axis=0)
        return met_masks(reqs, best, ped_best)

    def requirement_reachable(self) -> np.ndarray:
        """(R,) each requirement's share that some camera could meet at some pose (the reachable rule at its density)."""
        from ptz3d.reachable import reachable_samples

        reqs = self.requirements
        at = {r.px_per_m: reachable_samples(self.site.at_density(r.px_per_m), self.cameras)
              for r in reqs.requirements if not r.pedestrians}
        peds = np.zeros(len(self.pedestrians))
        if len(reqs.pedestrian_rows):
            peds = pedestrian_reach_density(self.cameras, self.pedestrian_centres, self.pedestrian_sight(self.cameras))
        return reachable_shares(reqs, at, peds)

    def rho_weights(self) -> np.ndarray:
        """(N,) each sample's weight in rho: :meth:`sample_weights` plus a3 / |pedestrians| per pedestrian on it."""
        w = self.sample_weights()
        feet = self.pedestrian_samples
        feet = feet[feet >= 0]
        if len(feet):
            np.add.at(w, feet, self.weights[2] / len(self.pedestrian_samples))
        return w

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


# The progress callback of the run in progress (:meth:`Controller.solve`); every
# controller records each iteration with history_entry, which reports it here,
# so no controller carries the callback itself.
_PROGRESS: contextvars.ContextVar[Callable[[int, tuple], None] | None] = contextvars.ContextVar("progress", default=None)


def history_entry(problem: Problem, iteration: int, cameras, max_force: float = float("nan"),
                  cov: Coverage | None = None, **extra: Any) -> dict[str, Any]:
    """One row of a controller's history: iteration, objective (rho), coverage, overlap, max force.

    Only the metrics of rho are computed (not the per-camera effectiveness), so
    that recording every iteration stays cheap; pass ``cov`` when it is known.
    The run's progress callback, if any, hears the iteration and its cameras.
    """
    report = _PROGRESS.get()
    if report is not None:
        report(int(iteration), tuple(cameras))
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
    coverage : Coverage or None
        X_ci of the chosen cameras, computed once for ``evaluation``, for
        figures (not written to result files).
    following : tuple of Follow
        Who follows each pedestrian, for controllers that follow pedestrians
        (empty otherwise); written to result files as ``extra["pedestrians"]``.
    requirements : RequirementReport or None
        How the chosen cameras meet the scene's requirements (the implicit
        one without ``[[requirements]]``): every method is scored the same way.
    """

    method: str
    cameras: tuple[PTZCamera, ...]
    evaluation: Evaluation
    history: list[dict[str, Any]]
    time_s: float
    iterations: int
    options: dict[str, Any]
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)
    coverage: Coverage | None = dataclasses.field(default=None, repr=False)
    following: tuple[Follow, ...] = ()
    requirements: RequirementReport | None = dataclasses.field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: the metrics of ``ptz3d evaluate --json`` plus method, iterations, time_s, history."""
        extra = self.extra
        if self.following:
            rows = [{"name": f.pedestrian, "camera": f.camera, "qp": f.qp, "best_qp": f.best_qp} for f in self.following]
            extra = extra | {"pedestrians": rows, "mean_qp": float(np.mean([f.qp for f in self.following]))}
        scores = {} if self.requirements is None else self.requirements.to_dict()
        return self.evaluation.to_dict() | scores | {
            "method": self.method,
            "iterations": self.iterations,
            "time_s": self.time_s,
            "options": self.options,
            "extra": extra,
            "history": self.history,
        }


class Run:
    """What a controller's :meth:`Controller.run` hands back; the run template makes it a :class:`Result`.

    cameras : the chosen cameras; history : one dict per iteration;
    iterations : how many ran; cov : their :class:`Coverage` when the run
    already knows it (else it is computed once); following : who follows each
    pedestrian (:class:`Follow`); ``extra`` : method-specific numbers for
    :attr:`Result.extra`.
    """

    def __init__(self, cameras, history: list[dict[str, Any]], iterations: int, cov: Coverage | None = None,
                 following: tuple[Follow, ...] = (), **extra: Any):
        self.cameras = tuple(cameras)
        self.history = history
        self.iterations = int(iterations)
        self.coverage = cov
        self.following = tuple(following)
        self.extra = extra


class Controller:
    """Base of every controller: the one run template.

    A controller names itself (``name``), documents its options (``Options``)
    and implements :meth:`run`; :meth:`solve` times the run and builds the
    :class:`Result` (final evaluation, time, options) the same way for all.
    """

    name: ClassVar[str]
    Options: ClassVar[type]

    def solve(self, problem: Problem, options: Any, progress: Callable[[int, tuple], None] | None = None) -> Result:
        """Run the controller and build its :class:`Result`.

        ``progress(iteration, cameras)`` is called as each iteration is
        recorded, with that iteration's cameras (at most ``options.iterations``
        for most controllers; a last stage may repeat the final number). An
        exception it raises ends the run there (how ``ptz3d serve`` cancels).
        """
        started = time.perf_counter()
        token = _PROGRESS.set(progress)
        try:
            run = self.run(problem, options)
        finally:
            _PROGRESS.reset(token)
        result = finish(self.name, problem, run.cameras, run.history, started, options, run.iterations, run.coverage,
                        **run.extra)
        result.following = run.following
        return result

    def run(self, problem: Problem, options: Any) -> Run:
        """Choose the cameras; see the module docstring for what every run records."""
        raise NotImplementedError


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
           iterations: int, cov: Coverage | None = None, **extra: Any) -> Result:
    """Build a Result: evaluate the final cameras (``cov`` if already known), stamp the time and the options."""
    cameras = tuple(cameras)
    cov = problem.coverage(cameras) if cov is None else cov
    result = Result(
        method=name, cameras=cameras, evaluation=problem.evaluate(cameras, cov), history=history,
        time_s=time.perf_counter() - started, iterations=iterations,
        options=dataclasses.asdict(options), extra=extra, coverage=cov,
    )
    result.requirements = problem.requirement_score(cameras, cov)  # after the time: a score, not the method's work
    return result
