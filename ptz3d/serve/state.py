"""The state of a ``ptz3d serve`` session: one site, the cameras' pointing, their coverage, undo, save.

Every client of one server sees this one state (the web page is a view of
it). It holds the site in memory and each camera's covered samples X_ci; a
camera that moves is the only one recomputed (its footprint window and line
of sight, :func:`~ptz3d.coverage.covered_in_frame`), and the per-sample
counts change by its old and new samples alone. The metrics are then those
of ``ptz3d evaluate`` on the same pointing
(:func:`~ptz3d.metrics.evaluate_coverage` on the same :class:`Coverage`).

The operational requirements (:mod:`ptz3d.requirements`) are kept the same
way: each camera's footprint at the requirements' densities, and the per
level counts and shares of
:class:`~ptz3d.control.requirement_counts.RequirementCounts`, which a moved
camera leaves and rejoins alone. When the lowest requirement density is the
coverage model's ``rho_min`` (always, unless a requirement asks for less)
that footprint's samples are the camera's X_ci, so one pass gives both.
:meth:`ServeState.requirement_report` is then
:meth:`Problem.requirement_score <ptz3d.control.base.Problem.requirement_score>`
of the current pointing.

**Preset tours** (a ``tours.json`` of ``ptz3d patrol``, :func:`ptz3d.patrol.tours_of_file`):
the clock of :meth:`ServeState.set_time` runs them too. At ``t`` seconds each
toured camera takes its tour's pose at ``t`` modulo the cycle
(:func:`ptz3d.patrol.cameras_at`); between two stops it is **moving**: it keeps
the pose of the stop it left (no interpolation) and sees nothing, as
:func:`ptz3d.patrol.cycle_score` counts it, so the shares averaged over a cycle
are the tours' time shares. Every stop's footprint is computed once, when the
tours are loaded; stepping the clock recomputes no camera.

Angles here are degrees, as the page and the files show them; the cameras
hold radians. All methods are thread-safe (one lock): the page's handlers
run in the web server's threads, a solve in a worker.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.control.requirement_counts import Footprint, RequirementCounts
from ptz3d.coverage import Coverage, covered_in_frames
from ptz3d.errors import UsageError
from ptz3d.files.tours import Tours
from ptz3d.metrics import Evaluation
from ptz3d.patrol import Tour, cameras_at, tours_of_file
from ptz3d.requirements import RequirementReport
from ptz3d.site import Site

# Most steps ``undo`` can take back.
UNDO_DEPTH = 100
# The covered samples of a camera that sees nothing (one on the move between two stops).
NOTHING = np.zeros(0, dtype=np.int64)


class TourPlace(NamedTuple):
    """Where a toured camera is at a time of the cycle: ``stop`` it holds (0 the first), or None while it moves
    from ``last`` (the stop it left); ``stops``, how many its tour has."""

    name: str
    stop: int | None
    last: int
    stops: int


def tour_places(tours: Sequence[Tour], t: float, cycle: float) -> list[TourPlace]:
    """Each tour's place at ``t`` seconds (modulo ``cycle``): its stop by :func:`ptz3d.patrol.cameras_at`, and when
    it moves, the stop it left (the last whose dwell began at or before ``t``)."""
    at = cameras_at(tours, t, cycle)
    t = t % cycle
    out = []
    for tour, cam in zip(tours, at):
        starts = np.array([a for a, _ in tour.windows()])
        last = int(np.searchsorted(starts, t + 1e-9, side="right")) - 1
        last = len(tour.stops) - 1 if last < 0 else last
        stop = None if cam is None else next(j for j in range(len(tour.stops)) if tour.camera_at(j) == cam)
        out.append(TourPlace(tour.camera.name, stop, last if stop is None else stop, len(tour.stops)))
    return out


class ServeState:
    """The cameras of one site as the page shows them, with their coverage kept up to date one camera at a time.

    Parameters
    ----------
    site : Site
        Built once (:meth:`Site.from_scene`).
    cameras : sequence of PTZCamera, optional
        The starting pointing (a ``--result``); default the scene's installed one.
    tours : Tours, optional
        Preset tours of some of the cameras (:func:`ptz3d.files.tours.read_tours` of a ``--tours``): the clock
        (:meth:`set_time`) runs them (module header).
    """

    def __init__(self, site: Site, cameras: tuple[PTZCamera, ...] | list[PTZCamera] | None = None,
                 tours: Tours | None = None):
        self.site = site
        self.installed = tuple(site.scene.cameras)
        self._lock = threading.RLock()
        self._undo: list[tuple[PTZCamera, ...]] = []
        self._problem = Problem(site)
        self.recomputed = 0  # cameras whose coverage was computed, for tests and the benchmark
        self.time = 0.0  # seconds: where the walking pedestrians are, and the tours (set_time)
        self.cameras: tuple[PTZCamera, ...] = ()
        self.moving: frozenset[str] = frozenset()  # toured cameras between two stops now: they see nothing
        self._indices: list[np.ndarray] = []
        # Each tour stop's footprint and X_ci, computed once (the only poses cached: a tour's are revisited).
        self._stops: dict[PTZCamera, tuple[Footprint, np.ndarray]] = {}
        self.tours: tuple[Tour, ...] = ()
        self.cycle: float | None = None
        n_cameras = len(self.installed if cameras is None else cameras)
        # Per-level counts and shares of the requirements; the overlap term of the search objective is not used here.
        self._requirements = RequirementCounts(self._problem, [None] * n_cameras, overlap_weight=0.0)
        start = tuple(self.installed if cameras is None else cameras)
        if tours is not None:
            self.tours, self.cycle = tours_of_file(tours, start), tours.cycle_s
            posed = [tour.camera_at(j) for tour in self.tours for j in range(len(tour.stops))]
            self._stops = dict(zip(posed, zip(*self._footprints(posed))))
        self._set_all(start)
        self.selected = self.cameras[0].name if self.cameras else None

    # ------------------------------------------------------------------
    # reading
    # ------------------------------------------------------------------

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cameras)

    def camera(self, name: str) -> PTZCamera:
        """The camera called ``name``; a usage error for an unknown one."""
        try:
            return self.cameras[self.names.index(name)]
        except ValueError:
            some = ", ".join(self.names[:10]) + (f" and {len(self.names) - 10} more" if len(self.names) > 10 else "")
            raise UsageError(f"no camera {name!r}; the scene has {some or 'none'}") from None

    def coverage(self) -> Coverage:
        """The current :class:`Coverage` (per-camera X_ci and the per-sample counts)."""
        with self._lock:
            return Coverage(tuple(self._indices), self._counts.copy())

    def evaluation(self) -> Evaluation:
        """Every metric of the current pointing, as ``ptz3d evaluate`` reports it."""
        with self._lock:
            return self._problem.evaluate(self.cameras, Coverage(tuple(self._indices), self._counts))

    def requirement_report(self) -> RequirementReport:
        """How the current pointing meets every requirement: its shares and the requirement score.

        :meth:`Problem.requirement_score <ptz3d.control.base.Problem.requirement_score>`
        of the cameras (without the reachable shares), from the counts kept
        move by move. An explicit requirement's share is a count over its
        samples (or pedestrians), so it is rounded to that count: the sums of
        ``1 / n`` a move adds and takes away leave no drift.
        """
        with self._lock:
            reqs = self._problem.requirements
            shares = self._requirements.met.copy()
        sizes = np.array(reqs.sizes)
        if not reqs.implicit:
            shares = np.round(shares * sizes) / np.maximum(sizes, 1)
        shares = np.clip(shares, 0.0, 1.0)
        return RequirementReport(reqs.requirements, tuple(int(n) for n in sizes), tuple(float(x) for x in shares), None,
                                 reqs.score_of(shares), reqs.implicit)

    def pedestrian_details(self) -> list[dict]:
        """Each pedestrian's best camera, box and Q_pr, Q_pv, Q_p now: ``evaluate --json``'s ``pedestrian_details``
        (:meth:`~ptz3d.control.base.Problem.pedestrian_details`), at time 0 as the metrics are."""
        with self._lock:
            return self._problem.pedestrian_details(self.cameras)

    def pedestrians_now(self):
        """The scene's pedestrians where they walk to at :attr:`time` seconds (:func:`ptz3d.pedestrians.pedestrians_at`)."""
        from ptz3d.pedestrians import pedestrians_at

        return pedestrians_at(self.site.scene.pedestrians, self.time)

    def set_time(self, t: float) -> tuple[str, ...]:
        """Walk the pedestrians to ``t`` seconds, and with tours, pose each toured camera at ``t`` (module header).

        The pedestrians' metrics stay those of the scene file (time 0, as Save
        writes it); the camera view shows and counts them where they are now.
        Returns the names of the cameras whose pose, or whether they move,
        changed (the page redraws those). The tours' steps take no undo step.
        """
        if not (isinstance(t, (int, float)) and math.isfinite(t) and t >= 0):
            raise UsageError(f"time: {t!r} is not a finite number of seconds >= 0")
        with self._lock:
            self.time = float(t)
            if not self.tours:
                return ()
            places = {p.name: p for p in self.tour_places()}
            by_name = {tour.camera.name: tour for tour in self.tours}
            cameras = tuple(by_name[c.name].camera_at(places[c.name].last) if c.name in places else c for c in self.cameras)
            moving = frozenset(n for n, p in places.items() if p.stop is None)
            changed = tuple(c.name for c, old in zip(cameras, self.cameras)
                            if c != old or (c.name in moving) != (c.name in self.moving))
            if changed:
                self._set_all(cameras, moving)
            return changed

    def tour_places(self) -> list[TourPlace]:
        """Each toured camera's place at :attr:`time` (:func:`tour_places`); empty without tours."""
        return tour_places(self.tours, self.time, self.cycle) if self.tours else []

    def pedestrians_in_view(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Each pedestrian's box in the camera's image (n_ped, 4: x, y, w, h pixels) and its Q_p there (0: not seen), now.

        The rule of :meth:`~ptz3d.control.base.Problem.pedestrian_views`: the
        coverage model at the pedestrian's feet, and the analytic box.
        """
        with self._lock:
            problem = Problem(self.site, self.cameras, self.pedestrians_now()) if self.time else self._problem
            views = problem.pedestrian_views([self.camera(name)])
        return views.boxes[0], views.quality[0]

    def limits(self, name: str) -> dict[str, tuple[float, float]]:
        """Pan, tilt (degrees) and zoom ranges of a camera, as the page's sliders offer them."""
        cam = self.camera(name)
        return {"pan": (0.0, 360.0), "tilt": tuple(math.degrees(t) for t in cam.tilt_range), "zoom": tuple(cam.zoom_range)}

    # ------------------------------------------------------------------
    # changing
    # ------------------------------------------------------------------

    def select(self, name: str) -> None:
        with self._lock:
            self.camera(name)
            self.selected = name

    def move(self, name: str, pan: float | None = None, tilt: float | None = None, zoom: float | None = None) -> PTZCamera:
        """Point one camera (degrees, zoom factor; None keeps a value), clamped to its limits; recompute it alone.

        A value that is not a finite number is a usage error. Returns the
        camera as pointed (after clamping).
        """
        for key, v in (("pan", pan), ("tilt", tilt), ("zoom", zoom)):
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise UsageError(f"{key}: {v!r} is not a finite number")
        with self._lock:
            i = self.names.index(self.camera(name).name)
            cam = self.cameras[i]
            lo, hi = cam.tilt_range
            moved = cam.with_ptz(
                pan=None if pan is None else math.radians(pan % 360.0),
                tilt=None if tilt is None else float(np.clip(math.radians(tilt), lo, hi)),
                zoom=None if zoom is None else float(np.clip(zoom, *cam.zoom_range)),
            )
            if moved == cam:
                return cam
            self._push_undo()
            self._replace(i, moved)
            return moved

    def apply(self, cameras: tuple[PTZCamera, ...] | list[PTZCamera], remember: bool = True) -> None:
        """Point every camera at once (a solve's result); one undo step, unless ``remember`` is False
        (stepping through a solve's history, whose start was remembered once)."""
        cameras = tuple(cameras)
        if tuple(c.name for c in cameras) != self.names:
            raise UsageError("the cameras to apply are not this scene's (names differ)")
        with self._lock:
            if remember:
                self._push_undo()
            self._set_all(cameras)

    def reset(self) -> None:
        """Back to the installed pointing (the scene file's); one undo step."""
        self.apply(self.installed)

    def undo(self) -> bool:
        """Take back the last change; False when there is none."""
        with self._lock:
            if not self._undo:
                return False
            self._set_all(self._undo.pop())
            return True

    # ------------------------------------------------------------------
    # inside
    # ------------------------------------------------------------------

    def _push_undo(self) -> None:
        self._undo.append(self.cameras)
        del self._undo[:-UNDO_DEPTH]

    def _set_all(self, cameras: tuple[PTZCamera, ...], moving: frozenset[str] = frozenset()) -> None:
        """Every camera's coverage, in one batch of rays; only those that changed are recomputed (a tour's stop is
        taken from the stops' cache). The cameras named in ``moving`` see nothing (module header)."""
        old = dict(zip(self.names, self._indices))
        old_cams = dict(zip(self.names, self.cameras))
        changed = [i for i, c in enumerate(cameras)
                   if old_cams.get(c.name) != c or (c.name in moving) != (c.name in self.moving)]
        seeing = [i for i in changed if cameras[i].name not in moving]
        footprints, fresh = self._footprints([cameras[i] for i in seeing])
        for i in changed:
            if self._requirements.footprints[i] is not None:
                self._requirements.lift(i)
                self._requirements.footprints[i] = None
        for i, fp in zip(seeing, footprints):
            self._requirements.place(i, fp)
        by_index = {i: NOTHING for i in changed} | dict(zip(seeing, fresh))
        self._indices = [by_index[i] if i in by_index else old[c.name] for i, c in enumerate(cameras)]
        self.cameras = cameras
        self.moving = frozenset(moving)
        self._counts = Coverage.from_indices(self._indices, self.site.grid.n_samples).counts

    def _replace(self, i: int, cam: PTZCamera) -> None:
        """Camera ``i`` becomes ``cam``: its samples leave the counts and its new ones join (no other camera is touched)."""
        (footprint,), (new,) = self._footprints([cam])
        # X_ci holds each sample once, so plain fancy indexing counts it once.
        self._counts[self._indices[i]] -= 1
        self._counts[new] += 1
        self._indices[i] = new
        if self._requirements.footprints[i] is not None:   # None: it was moving on its tour
            self._requirements.lift(i)
        self._requirements.place(i, footprint)
        self.cameras = self.cameras[:i] + (cam,) + self.cameras[i + 1:]
        self.moving = self.moving - {cam.name}              # pointed by hand: it holds still and sees

    def _footprints(self, cameras: list[PTZCamera]) -> tuple[list[Footprint], list[np.ndarray]]:
        """Each camera's footprint at the requirements' densities, and its X_ci at ``rho_min`` (module header).

        A tour stop's come from the stops' cache; the others are computed in one batch (counted in :attr:`recomputed`).
        """
        todo = [c for c in cameras if c not in self._stops]
        self.recomputed += len(todo)
        made = dict(zip(todo, zip(*self._compute(todo)))) if todo else {}
        pairs = [self._stops[c] if c in self._stops else made[c] for c in cameras]
        return [fp for fp, _ in pairs], [ix for _, ix in pairs]

    def _compute(self, cameras: list[PTZCamera]) -> tuple[list[Footprint], list[np.ndarray]]:
        footprints = self._requirements.cover_many(cameras)
        if float(self._problem.requirements.levels[0]) == float(self.site.rho_min):
            # The footprint's samples are those covered at levels[0] = rho_min, on the same line of sight: X_ci.
            return footprints, [fp.indices for fp in footprints]
        fresh = covered_in_frames(cameras, self.site.grid, self._problem.visibility, self.site.rho_min)
        return footprints, [f.indices for f in fresh]

    # ------------------------------------------------------------------
    # saving
    # ------------------------------------------------------------------

    def result_document(self, method: str = "serve") -> dict[str, Any]:
        """The ``result.json`` document of the current pointing, in ``solve -o``'s format."""
        from ptz3d.files.results import result_document, versions

        with self._lock:
            # The pointing as saved holds still: a camera moving on its tour is saved at the stop it left, seeing.
            cov = Coverage.from_indices([self._stops[c][1] if c.name in self.moving else ix
                                         for c, ix in zip(self.cameras, self._indices)], self.site.grid.n_samples)
            run = self._problem.evaluate(self.cameras, cov).to_dict() | {
                "method": method, "iterations": 0, "time_s": 0.0, "options": {}, "extra": {}, "history": []}
            scores = self._problem.site_scores(self.cameras, cov)
            return result_document(run, scores, self.site.scene.source, versions())

    def save(self, out: str | Path) -> tuple[Path, Path]:
        """Write ``out/scene.toml`` (with the files it names) and ``out/result.json`` together, as ``solve -o`` does."""
        from ptz3d.files.output_set import output_set
        from ptz3d.files.results import write_result
        from ptz3d.files.scene_writer import write_scene

        out = Path(out)
        with self._lock:
            doc = self.result_document()
            scene = self.site.scene.with_cameras(self.cameras)
        with output_set(out, "serve") as stage:
            write_result(stage / "result.json", doc)
            write_scene(scene, stage / "scene.toml", folder=out)
        return out / "scene.toml", out / "result.json"
