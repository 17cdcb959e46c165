"""Where the cameras go: mounts, a model for each, and their pointing, chosen together (``ptz3d plan``).

A **candidate** is a camera that could be installed: a mount (a pole, a wall
bracket, a roof edge, or where a scene camera stands now) with one camera
model that fits it, at the mount's centre. Its cost is the mount's plus the
model's. A plan chooses at most one candidate per mount and a pose for each,
to maximise the requirement score (:meth:`Problem.requirement_score`, the one
objective of :mod:`ptz3d.requirements`) under one of three goals:

* ``cameras = N``: the best score with at most N cameras;
* ``score = S``: the fewest cameras whose score reaches S;
* ``budget = B``: the best score whose cost is at most B.

How (:func:`plan`):

1. **Candidates and their poses.** Every candidate takes the pose grid of
   ``greedy`` (24 pans x 9 tilts), with the poses aimed at zones that ask
   more than detection (:func:`~ptz3d.control.requirement_counts.level_candidates`),
   each scored at every requirement's density: one incidence over all
   (candidate, pose) pairs.
2. **Greedy.** Lazy greedy on the score: each step adds the (candidate, pose)
   of the largest gain (per unit cost, for a budget) on a mount not used
   yet, until the goal is met or nothing adds more. The score after each step
   is the curve's first estimate of the best score with that many cameras.
3. **Relocation.** Each chosen camera in turn is taken out and put back at
   the best (candidate, pose) of its own mount or any free one, given the
   others, when that raises the score: a camera may move to another pole, or
   take another model, or re-aim. Sweeps repeat until none moves.
4. **Fewer cameras** (``score``): the camera whose removal costs least is
   dropped, the rest relocated; while the score still reaches S, again.
5. **Pointing.** ``local-search`` refines the chosen cameras' continuous pan,
   tilt and zoom (``init = current``), which can only raise the score.

:func:`exact_plan` solves the same choice over the same (candidate, pose)
pairs as a MILP (HiGHS), for small instances and to measure against;
:func:`set_cover_greedy` is the plain baseline (greedy alone, step 2, what a
placement tool without pointing amounts to). Coverage overlap is not in the
objective (its weight is 0 by default): what a camera adds is what it newly
meets.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time
from typing import Callable, NamedTuple, Sequence

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from ptz3d import defaults
from ptz3d.budget import human, memory_budget
from ptz3d.camera import PTZCamera
from ptz3d.control.base import Problem
from ptz3d.control.candidates import CandidateOptions, merge_samples
from ptz3d.control.local_search import LocalSearch, LocalSearchOptions
from ptz3d.control.requirement_counts import LevelCandidates, RequirementCounts, level_candidates
from ptz3d.errors import BudgetError, SceneError, UsageError
from ptz3d.mounts import auto_mounts, check_mounts, mount_positions
from ptz3d.requirements import meets
from ptz3d.scene import CameraModel, Mount
from ptz3d.site import Site

GAIN_TOL = 1e-12          # a move must raise the score by more than this
SCORE_TOL = 1e-9          # a score within this of S reaches S (float sums)
RELOCATION_SWEEPS = 5     # at most this many relocation sweeps per stage (each moves every camera at most once)
MILP_TIME_LIMIT = 60.0    # seconds of HiGHS for the exact plan
# The camera of a scene without [[camera_models]]: ptz3d's default (DESIGN.md section 3).
DEFAULT_MODEL = CameraModel("default", math.radians(defaults.HFOV_DEG), tuple(defaults.RESOLUTION),
                            tuple(defaults.ZOOM_RANGE), tuple(math.radians(t) for t in defaults.TILT_RANGE_DEG), 1.0)


class Candidate(NamedTuple):
    """One camera that could be installed.

    mount : int, its mount's number in the plan's mounts.
    model : str, the camera model's name (a scene camera's own lens: its model, or its name).
    camera : PTZCamera at the mount's centre with the model's lens, named after the mount.
    cost : the mount's cost plus the model's.
    """

    mount: int
    model: str
    camera: PTZCamera
    cost: float


@dataclasses.dataclass(frozen=True)
class Goal:
    """What a plan asks for: exactly one of ``cameras``, ``score`` (in [0, 1]) or ``budget``."""

    cameras: int | None = None
    score: float | None = None
    budget: float | None = None

    def __post_init__(self) -> None:
        given = [k for k in ("cameras", "score", "budget") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"a plan's goal is one of cameras, score or budget, got {given or 'none'}")

    @property
    def kind(self) -> str:
        return next(k for k in ("cameras", "score", "budget") if getattr(self, k) is not None)

    def describe(self) -> str:
        value = getattr(self, self.kind)
        return {"cameras": f"the best {value} cameras", "score": f"the fewest cameras reaching score {value:g}",
                "budget": f"the best score within cost {value:g}"}[self.kind]


@dataclasses.dataclass(frozen=True)
class PlanOptions(CandidateOptions):
    """Options of a plan: the candidate pose grid (:class:`~ptz3d.control.candidates.CandidateOptions`) and

    overlap_weight : float
        lambda >= 0, the price of a sample seen twice, in the greedy and
        relocation objective ``score - lambda * overlap`` (default 0: the score alone).
    refine : bool
        Refine the chosen cameras' pointing with ``local-search`` (default True).
    relocate : bool
        Run the relocation sweeps (default True; False leaves greedy's choice, the baseline).
    pan_step_deg, tilt_values_deg, zooms
        The pose grid (default pan every 15 degrees, :data:`~ptz3d.defaults.PLAN_TILTS_DEG`,
        :data:`~ptz3d.defaults.PLAN_ZOOMS`: zoomed poses low on the horizon are what reach far).
    interval : float or None
        The sampling step the choice is made on; None: the scene's, or coarser when the
        candidates' poses would be too many (:func:`planning_interval`).
    """

    overlap_weight: float = 0.0
    refine: bool = True
    relocate: bool = True
    pan_step_deg: float = 15.0
    tilt_values_deg: tuple[float, ...] = defaults.PLAN_TILTS_DEG
    zooms: tuple[float, ...] = defaults.PLAN_ZOOMS
    interval: float | None = None


@dataclasses.dataclass
class Plan:
    """A chosen set of cameras and what it scores.

    candidates : every candidate of the plan.
    chosen : candidate numbers chosen, in the order they were placed.
    cameras : the chosen cameras, posed, named after their mounts.
    score : the requirement score of ``cameras`` (the one model, :meth:`Problem.requirement_score`).
    curve : per number of cameras k = 1, 2, ..., ``{"cameras", "cost", "score"}``: the
        best score found with k cameras (greedy's prefixes, improved where relocation found better).
    ceiling : the score of every candidate at every pose at once: the most any plan of them reaches.
    stages : seconds per stage, and counts of the moves made.
    """

    candidates: list[Candidate]
    chosen: list[int]
    cameras: tuple[PTZCamera, ...]
    score: float
    curve: list[dict]
    ceiling: float
    goal: Goal
    stages: dict = dataclasses.field(default_factory=dict)

    @property
    def cost(self) -> float:
        return float(sum(self.candidates[c].cost for c in self.chosen))

    def knee(self) -> int | None:
        """The curve's knee (Kneedle: the point farthest above the chord from its first to its last point), as a number of cameras."""
        return knee_of([p["cameras"] for p in self.curve], [p["score"] for p in self.curve])


def knee_of(x: Sequence[float], y: Sequence[float]) -> int | None:
    """The x of the point of (x, y) farthest above the straight line from the first point to the last; None under 3 points."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3 or x[-1] == x[0]:
        return None
    line = y[0] + (y[-1] - y[0]) * (x - x[0]) / (x[-1] - x[0])
    k = int(np.argmax(y - line))
    return int(x[k]) if y[k] - line[k] > 0 else None


# --------------------------------------------------------------------------
# candidates
# --------------------------------------------------------------------------

def scene_models(models: Sequence[CameraModel]) -> tuple[CameraModel, ...]:
    """The models a mount may take: the scene's, or ptz3d's default camera when it names none."""
    return tuple(models) if models else (DEFAULT_MODEL,)


def make_candidates(mounts: Sequence[Mount], positions: np.ndarray, models: Sequence[CameraModel],
                    cameras: Sequence[PTZCamera] = ()) -> tuple[list[Mount], list[Candidate]]:
    """Every (mount, model) candidate, and the scene cameras' positions as mounts of their own lens.

    ``positions`` : (len(mounts), 3) each mount's centre (:func:`ptz3d.mounts.mount_positions`).
    A mount takes each of its ``models`` (all of ``models`` when it names none);
    a scene camera is a mount of kind ``"camera"`` that costs nothing (it is
    installed) with one candidate, itself, at its model's cost (1 without one).
    Returns ``(mounts, candidates)``, the mounts in candidate order: the
    given ones, then one per camera.
    """
    models = scene_models(models)
    by_name = {m.name: m for m in models}
    out: list[Candidate] = []
    all_mounts = list(mounts)
    for m, (mount, pos) in enumerate(zip(mounts, np.asarray(positions, dtype=float).reshape(-1, 3))):
        for model in (by_name[n] for n in mount.models) if mount.models else models:
            cam = PTZCamera(mount.name, tuple(pos), pan=0.0, tilt=float(np.clip(math.radians(defaults.DRAFT_TILT_DEG),
                                                                                   *model.tilt_range)),
                            zoom=float(model.zoom_range[0]), hfov=model.hfov, resolution=model.resolution,
                            zoom_range=model.zoom_range, tilt_range=model.tilt_range,
                            model=model.name if model is not DEFAULT_MODEL else None)
            out.append(Candidate(m, model.name, cam, float(mount.cost + model.cost)))
    for cam in cameras:
        all_mounts.append(Mount(cam.name, position=tuple(cam.position), cost=0.0, kind="camera"))
        cost = by_name[cam.model].cost if cam.model in by_name else 1.0
        out.append(Candidate(len(all_mounts) - 1, cam.model or cam.name, cam, float(cost)))
    return all_mounts, out


MOUNT_SOURCES = ("scene", "auto", "both")


def plan_candidates(site: Site, source: str) -> tuple[list[Mount], list[Candidate]]:
    """The mounts and candidates of ``--mounts source``: ``scene`` (the scene's mounts and cameras),
    ``auto`` (:func:`ptz3d.mounts.auto_mounts`) or ``both``.

    The scene's mounts are checked against the site (:func:`ptz3d.mounts.check_mounts`).

    Raises
    ------
    SceneError
        A scene mount inside a building, below the ground or outside the ROI;
        a mount named like a scene camera (the chosen camera takes its mount's name).
    UsageError
        No candidate at all.
    """
    scene = site.scene
    mounts: list[Mount] = []
    cameras: tuple[PTZCamera, ...] = ()
    if source in ("scene", "both"):
        mounts += list(scene.mounts)
        cameras = scene.cameras
        taken = {c.name.casefold() for c in cameras}
        for i, m in enumerate(scene.mounts):
            if m.name.casefold() in taken:
                raise SceneError(scene.source, f"mounts[{i}].name", f"{m.name!r} is also a camera's name, and a camera "
                                 "placed on a mount takes its name; rename the mount or the camera")
    positions = mount_positions(mounts, site.grid)
    check_mounts(mounts, positions, site.grid, site.roi, scene.source)
    if source in ("auto", "both"):
        auto = auto_mounts(site)
        taken = {m.name.casefold() for m in mounts} | {c.name.casefold() for c in cameras}
        auto = [m for m in auto if m.name.casefold() not in taken]
        mounts += auto
        positions = np.concatenate([positions.reshape(-1, 3), mount_positions(auto, site.grid).reshape(-1, 3)])
    all_mounts, candidates = make_candidates(mounts, positions, scene.camera_models, cameras)
    if not candidates:
        hint = {"scene": "the scene has no [[mounts]] and no [[cameras]]; add some, or use --mounts auto",
                "auto": "no open ground, facade or roof edge was found for a mount; add [[mounts]] and use --mounts scene",
                "both": "add [[mounts]] to the scene"}[source]
        raise UsageError(f"--mounts {source}: no candidate mount; {hint}")
    return all_mounts, candidates


def prune_by_effectiveness(site: Site, cameras: Sequence[PTZCamera], score: float) -> tuple[PTZCamera, ...]:
    """The ICME paper's effectiveness as a pruning rule, the baseline of ``plan --mounts scene --score S``.

    Cameras are removed lowest g first (:func:`ptz3d.metrics.camera_effectiveness`,
    recomputed after each removal), their poses kept, while the requirement
    score of the rest stays at least ``score``. Returns the cameras kept.
    """
    from ptz3d.metrics import camera_effectiveness

    kept = list(cameras)
    problem = Problem(site, tuple(kept))
    while len(kept) > 1:
        cov = problem.coverage(tuple(kept))
        g = camera_effectiveness(cov, site.grid, kept)
        trial = kept[:int(np.argmin(g))] + kept[int(np.argmin(g)) + 1:]
        if problem.requirement_score(tuple(trial)).score < score - SCORE_TOL:
            break
        kept = trial
    return tuple(kept)


def check_plan_budget(site: Site, candidates: Sequence[Candidate], options: PlanOptions,
                      budget_bytes: int | None = None) -> PlanOptions:
    """Refuse a plan whose candidate poses cannot fit the memory budget; the options with the planning interval set.

    The (candidate, pose, sample) triples are measured on a few candidates
    (:func:`planning_interval`, bounded work) before the others are built, and
    cost :data:`~ptz3d.defaults.PLAN_BYTES_PER_TRIPLE` each beside the site.

    Raises
    ------
    BudgetError
    """
    from ptz3d.site import estimate_bytes

    budget = memory_budget() if budget_bytes is None else budget_bytes
    interval, triples = planning_interval(site, candidates, options) if options.interval is None else \
        (options.interval, None)
    if triples is not None:
        faces = len(site.mesh.faces) if site.mesh is not None else 0
        need = triples * defaults.PLAN_BYTES_PER_TRIPLE + estimate_bytes(site.scene, faces, site.rho_min)
        if need > budget:
            raise BudgetError(f"plan: {len(candidates):,} candidates x their poses need about {human(need)} (about "
                              f"{triples:,} pose-sample pairs at a {interval:g} m step), over the {human(budget)} budget; "
                              "use fewer mounts (or models), a coarser candidate grid or interval, or raise --max-memory")
    return dataclasses.replace(options, interval=float(interval))


# --------------------------------------------------------------------------
# the choice over (candidate, pose) pairs
# --------------------------------------------------------------------------

class Choice:
    """Chosen (candidate, pose) rows of :class:`LevelCandidates`, at most one per mount, with the score's counts.

    ``state`` counts the chosen rows' footprints (:class:`RequirementCounts`
    over every candidate, the unchosen ones out); ``row_of[i]`` is the row
    candidate ``i`` holds, or -1.
    """

    def __init__(self, problem: Problem, cands: LevelCandidates, mount: np.ndarray, cost: np.ndarray,
                 overlap_weight: float):
        self.problem, self.cands = problem, cands
        self.mount = mount                           # (P,) each candidate's mount
        self.cost = cost                             # (P,) each candidate's cost
        self.row_candidate = cands.set.camera        # (K,) each row's candidate
        self.row_mount = mount[self.row_candidate]
        self.row_cost = cost[self.row_candidate]
        self.state = RequirementCounts(problem, [None] * len(problem.cameras), overlap_weight)
        self.row_of = np.full(len(problem.cameras), -1, dtype=np.int64)
        self.order: list[int] = []                   # candidates in the order placed
        self.mount_used = np.zeros(int(mount.max(initial=-1)) + 1, dtype=bool)

    @property
    def n(self) -> int:
        return len(self.order)

    @property
    def total_cost(self) -> float:
        return float(self.cost[self.order].sum()) if self.order else 0.0

    def score(self) -> float:
        """The requirement score of the chosen rows' footprints (at the grid's poses)."""
        s = self.state
        return float(np.minimum(s.met / s.min_share, 1.0) @ s.coef)

    def add(self, row: int) -> None:
        i = int(self.row_candidate[row])
        self.state.place(i, self.cands.footprint(row))
        self.row_of[i] = row
        self.mount_used[self.mount[i]] = True
        self.order.append(i)

    def remove(self, i: int) -> int:
        """Take candidate ``i`` out; its row."""
        row = int(self.row_of[i])
        self.state.lift(i)
        self.state.footprints[i] = None
        self.row_of[i] = -1
        self.mount_used[self.mount[i]] = False
        self.order.remove(i)
        return row

    def gains(self) -> np.ndarray:
        """(K,) what each row would add to the objective now (``-inf`` on used mounts)."""
        g = self.state.row_gains(self.cands, 0, len(self.row_candidate))
        g[self.mount_used[self.row_mount]] = -np.inf
        return g

    def cameras(self) -> tuple[PTZCamera, ...]:
        poses = self.cands.set.poses
        return tuple(self.problem.cameras[i].with_ptz(*poses[self.row_of[i]]) for i in self.order)


def greedy_choice(choice: Choice, goal: Goal, limit: int | None = None,
                  on_step: Callable[[Choice], None] | None = None) -> None:
    """Lazy greedy (module header, step 2): add rows until the goal is met, nothing gains, or ``limit`` cameras.

    The gains only fall as rows are added (the capped shares are concave in
    counts that only grow; with ``overlap_weight = 0``), so a gain computed
    earlier bounds today's and the lazy evaluation is exact. With a budget
    the key is gain per unit cost among the rows that still fit.
    """
    by_cost = goal.kind == "budget"
    gains = choice.gains()
    key = gains / choice.row_cost if by_cost else gains
    heap = [(-float(k), int(r), 0) for r, k in enumerate(key) if np.isfinite(k) and k > GAIN_TOL]
    heapq.heapify(heap)
    step = choice.n
    most = limit if limit is not None else len(choice.mount_used)
    while heap and choice.n < most:
        if goal.kind == "score" and choice.score() >= goal.score - SCORE_TOL:
            break
        neg, r, at = heapq.heappop(heap)
        if choice.mount_used[choice.row_mount[r]]:
            continue
        if by_cost and choice.total_cost + choice.row_cost[r] > goal.budget + 1e-9:
            continue
        if at < step:
            g = choice.state.gain(choice.cands.footprint(r))
            if g > GAIN_TOL:
                heapq.heappush(heap, (-(g / choice.row_cost[r] if by_cost else g), r, step))
            continue
        choice.add(r)
        step += 1
        if on_step is not None:
            on_step(choice)


def relocate(choice: Choice, goal: Goal, sweeps: int = RELOCATION_SWEEPS) -> int:
    """Relocation sweeps (module header, step 3); the number of moves made.

    Each chosen candidate is taken out and the best row of its own mount or a
    free one put in its place, when it raises the objective by more than
    :data:`GAIN_TOL` (and, with a budget, keeps the cost within it).

    The gains of every row are kept between moves (:class:`RowGains`): a move
    changes the counts on the samples of the rows taken out and put in only,
    so only the rows whose footprint's box meets theirs are scored again.
    That is exact while no requirement's cap is within reach of one row
    (the gain is then linear in the counts); otherwise, and with pedestrian
    requirements, every row is scored again at each step.
    """
    moves = 0
    gains = RowGains(choice)
    for _ in range(sweeps):
        moved = False
        for i in list(choice.order):
            row = choice.remove(i)
            g = gains.now([row])
            here = float(g[row])
            g = g.copy()
            g[choice.mount_used[choice.row_mount]] = -np.inf
            if goal.kind == "budget":
                g[choice.total_cost + choice.row_cost > goal.budget + 1e-9] = -np.inf
            best = int(np.argmax(g))
            if g[best] > here + GAIN_TOL:
                choice.add(best)
                gains.moved([row, best])
                moves += 1
                moved = True
            else:
                choice.add(row)
                gains.moved([row])
        if not moved:
            break
    return moves


class RowGains:
    """Every row's gain given the chosen rows, kept up to date by re-scoring the rows near each change.

    ``now(changed)`` is the (K,) gains after the rows ``changed`` were taken out
    or put in since the last call (unmasked: rows of used mounts included);
    ``moved(changed)`` records a change made after it.
    """

    def __init__(self, choice: Choice):
        self.choice = choice
        state, cands = choice.state, choice.cands
        a = cands.set.incidence
        self.local = not len(state.peds) and a.nnz > 0
        owner = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr))
        xy = choice.problem.grid.points[a.indices, :2]
        self.box = np.full((a.shape[0], 4), np.nan)             # x0, y0, x1, y1 of each row's samples
        filled = np.diff(a.indptr) > 0
        starts = a.indptr[:-1][filled]
        for k, (op, col) in enumerate(((np.minimum, 0), (np.minimum, 1), (np.maximum, 0), (np.maximum, 1))):
            self.box[filled, k] = op.reduceat(xy[:, col], starts)
        # The most one row adds to each ground requirement's share: the cap is out of reach while met + this < m.
        self.most = np.zeros(len(state.met))
        for g, r in enumerate(state.ground):
            self.most[r] = np.bincount(owner, weights=state.weights[g, a.indices], minlength=a.shape[0]).max(initial=0.0)
        self.gains = None
        self.pending: list[int] = []

    def _linear(self) -> bool:
        s = self.choice.state
        return self.local and bool(np.all(s.met + self.most < s.min_share - 1e-12))

    def _near(self, rows: Sequence[int]) -> np.ndarray:
        box = self.box[np.asarray(rows, dtype=np.int64)]
        box = box[np.isfinite(box).all(axis=1)]
        if not len(box):
            return np.zeros(0, dtype=np.int64)
        b = self.box
        hit = np.zeros(len(b), dtype=bool)
        with np.errstate(invalid="ignore"):
            for x0, y0, x1, y1 in box:
                hit |= (b[:, 0] <= x1) & (b[:, 2] >= x0) & (b[:, 1] <= y1) & (b[:, 3] >= y0)
        return np.flatnonzero(hit)

    def moved(self, rows: Sequence[int]) -> None:
        self.pending += [int(r) for r in rows]

    def now(self, rows: Sequence[int] = ()) -> np.ndarray:
        self.moved(rows)
        state, cands = self.choice.state, self.choice.cands
        if self.gains is None or not self._linear():
            self.gains = state.row_gains(cands, 0, cands.set.incidence.shape[0])
        elif self.pending:
            near = self._near(self.pending)
            self.gains[near] = state.gains_of_rows(cands, near)
        self.pending = []
        return self.gains


def fewer_cameras(choice: Choice, goal: Goal, on_step: Callable[[Choice], None] | None = None) -> int:
    """Step 4: drop the camera whose removal costs least and relocate the rest, while the score reaches S; cameras dropped."""
    dropped = 0
    while choice.n > 1:
        saved = drop_one(choice, goal)
        if choice.score() >= goal.score - SCORE_TOL:
            dropped += 1
            if on_step is not None:
                on_step(choice)
            continue
        restore(choice, saved)           # one fewer does not reach S: back to the set that did
        break
    return dropped


def drop_one(choice: Choice, goal: Goal) -> list[tuple[int, int]]:
    """Take out the camera whose removal costs least, relocate the rest; the (candidate, row) pairs before, for :func:`restore`."""
    saved = [(int(i), int(choice.row_of[i])) for i in choice.order]
    loss = []
    for i in list(choice.order):
        row = choice.remove(i)
        loss.append((choice.state.gain(choice.cands.footprint(row)), i))
        choice.add(row)
    choice.remove(min(loss)[1])
    relocate(choice, goal)
    return saved


def restore(choice: Choice, saved: list[tuple[int, int]]) -> None:
    """Put back the chosen rows :func:`drop_one` saved."""
    for i in list(choice.order):
        choice.remove(i)
    for _, row in saved:
        choice.add(row)


def ceiling_score(problem: Problem, cands: LevelCandidates) -> float:
    """The score of every (candidate, pose) at once: no choice of them scores more."""
    state = RequirementCounts(problem, [None] * len(problem.cameras), 0.0)
    a = cands.set.incidence
    best = np.zeros(problem.grid.n_samples, dtype=np.int8)
    if a.nnz:
        np.maximum.at(best, a.indices, a.data.astype(np.int8))
    reqs = problem.requirements
    shares = np.zeros(reqs.n)
    for g, r in enumerate(state.ground):
        s = reqs.samples[r]
        shares[r] = float(reqs.weights[r][best[s] > reqs.level_index[r]].sum())
    for p, r in enumerate(state.peds):
        hit = meets(cands.pedestrians, state.ped_rho[p]).any(axis=0) if len(cands.pedestrians) else np.zeros(0, bool)
        shares[r] = hit.sum() / state.n_pedestrians
    return reqs.score_of(shares)


# --------------------------------------------------------------------------
# the plan
# --------------------------------------------------------------------------

def prepare(site: Site, candidates: Sequence[Candidate], options: PlanOptions,
            pedestrians=None) -> tuple[Problem, LevelCandidates]:
    """The problem of every candidate and the footprints of all their poses (module header, step 1)."""
    cameras = tuple(c.camera for c in candidates)
    problem = Problem(site, None if cameras == site.scene.cameras else cameras, pedestrians)
    empty = RequirementCounts(problem, [None] * len(problem.cameras), options.overlap_weight)
    return problem, level_candidates(problem, empty, options)


def planning_interval(site: Site, candidates: Sequence[Candidate], options: PlanOptions) -> tuple[float, int]:
    """``(interval, triples)``: the sampling step to choose on, and the (candidate, pose, sample) triples there.

    The triples are measured on :data:`~ptz3d.defaults.PLAN_SAMPLE_CANDIDATES`
    seeded candidates and scaled to all. Past :data:`~ptz3d.defaults.PLAN_MAX_NONZEROS`
    the step doubles (a quarter of the triples), at most
    :data:`~ptz3d.defaults.PLAN_MAX_COARSENING` times; a heightmap scene and one
    with an ROI mask keep theirs (their rasters are at that step).
    """
    scene = site.scene
    rng = np.random.default_rng(options.seed)
    pick = rng.choice(len(candidates), min(len(candidates), defaults.PLAN_SAMPLE_CANDIDATES), replace=False)
    sample = [candidates[int(k)] for k in np.sort(pick)]
    _, cands = prepare(site, sample, options)
    triples = int(cands.set.incidence.nnz * len(candidates) / max(len(sample), 1))
    interval = scene.interval
    if scene.heightmap is not None or scene.roi_mask is not None:
        return interval, triples
    for _ in range(defaults.PLAN_MAX_COARSENING):
        if triples <= defaults.PLAN_MAX_NONZEROS:
            break
        interval, triples = 2.0 * interval, triples // 4
    return interval, triples


def planning_site(site: Site, interval: float, candidates: Sequence[Candidate]) -> Site:
    """The site on a coarser grid with the candidates installed (:meth:`Site.at_interval`), or ``site`` at its own step.

    ``site`` itself, too, when a requirement's zone holds no sample of the coarser grid.
    """
    if interval == site.scene.interval:
        return site
    coarse = site.at_interval(interval, [c.camera for c in candidates])
    try:
        Problem(coarse).requirements            # a zone narrower than the coarse step holds no sample there
    except SceneError:
        return site
    return coarse


def plan(site: Site, candidates: Sequence[Candidate], goal: Goal, options: PlanOptions | None = None,
         progress: Callable[[str, int, int | None], None] | None = None, prepared=None) -> Plan:
    """Choose cameras among ``candidates`` for ``goal`` (module header).

    ``progress(stage, done, total)`` is told how far each stage has come.
    ``prepared`` : the :func:`prepare` of these candidates, when already made.

    Raises
    ------
    UsageError
        A goal no choice can meet: more cameras than mounts, a score above
        the candidates' ceiling, a budget below the cheapest camera.
    """
    options = PlanOptions() if options is None else options
    report = progress or (lambda stage, done, total: None)
    stages: dict = {}
    started = time.perf_counter()
    mount = np.array([c.mount for c in candidates], dtype=np.int64)
    cost = np.array([c.cost for c in candidates], dtype=float)
    check_goal(goal, mount, cost)
    report("candidate poses", 0, None)
    choose_on = site
    if prepared is None:
        interval = options.interval
        if interval is None:
            interval, stages["triples_estimate"] = planning_interval(site, candidates, options)
        choose_on = planning_site(site, interval, candidates)
        prepared = prepare(choose_on, candidates, options)
    problem, cands = prepared
    choose_on = problem.site
    stages["interval"] = choose_on.scene.interval
    stages["candidate_poses_s"] = time.perf_counter() - started
    stages["rows"] = int(cands.set.incidence.shape[0])
    stages["nonzeros"] = int(cands.set.incidence.nnz)
    ceiling = ceiling_score(problem, cands)
    if goal.kind == "score" and goal.score > ceiling + SCORE_TOL:
        raise UsageError(f"--score {goal.score:g} is above what every candidate together reaches ({ceiling:.4f}, "
                         f"all {len(candidates)} candidates at all their poses); ask for at most {math.floor(ceiling * 1e4) / 1e4:g}, "
                         "or add mounts")

    choice = Choice(problem, cands, mount, cost, options.overlap_weight)
    curve: dict[int, tuple[float, float]] = {}

    def record(c: Choice) -> None:
        k, s = c.n, c.score()
        if k not in curve or s > curve[k][1]:
            curve[k] = (c.total_cost, s)
        report("greedy", k, goal.cameras)

    t = time.perf_counter()
    greedy_choice(choice, goal, limit=goal.cameras, on_step=record)
    k = choice.n
    # The curve runs on past the goal, so that it shows what more cameras would add; the rows added
    # past it come off again (the counts are sums: the state is greedy's at the goal once more).
    n_mounts = len(choice.mount_used)
    further = Goal(budget=2.0 * goal.budget) if goal.kind == "budget" else Goal(cameras=min(n_mounts, max(2 * k, k + 5)))
    greedy_choice(choice, further, limit=further.cameras, on_step=record)
    while choice.n > k:
        choice.remove(choice.order[-1])
    stages["greedy_s"] = time.perf_counter() - t
    stages["greedy_cameras"] = k
    t = time.perf_counter()
    if options.relocate:
        report("relocation", 0, None)
        stages["relocations"] = relocate(choice, goal)
        record(choice)
        if goal.kind == "cameras" and choice.n < goal.cameras:   # room freed by moves: fill it
            greedy_choice(choice, goal, limit=goal.cameras, on_step=record)
            stages["relocations"] += relocate(choice, goal)
            record(choice)
        if goal.kind == "score":
            report("fewer cameras", choice.n, None)
            stages["dropped"] = fewer_cameras(choice, goal, on_step=record)
    stages["relocation_s"] = time.perf_counter() - t
    if goal.kind == "score" and choice.score() < goal.score - SCORE_TOL:
        # Greedy stops when nothing adds: the ceiling counts poses no single camera holds at once.
        stages["short_of_goal"] = True
    cameras = choice.cameras()
    t = time.perf_counter()
    if options.refine and cameras:
        report("pointing", 0, None)
        cameras = refine_pointing(site, cameras, options, pedestrians=problem.pedestrians)
    score = Problem(site, cameras, problem.pedestrians).requirement_score(cameras).score if cameras else 0.0
    if goal.kind == "score" and options.refine and options.relocate:
        # The grid's poses are a floor: refined pointing may reach S with one camera fewer than they do.
        stages["dropped_by_pointing"] = 0
        while choice.n > 1:
            saved = drop_one(choice, goal)
            trial = refine_pointing(site, choice.cameras(), options, pedestrians=problem.pedestrians)
            trial_score = Problem(site, trial, problem.pedestrians).requirement_score(trial).score
            if trial_score < goal.score - SCORE_TOL:
                restore(choice, saved)
                break
            cameras, score = trial, trial_score
            stages["dropped_by_pointing"] += 1
    stages["pointing_s"] = time.perf_counter() - t
    stages["total_s"] = time.perf_counter() - started
    points = [{"cameras": n, "cost": round(c, 9), "score": s} for n, (c, s) in sorted(curve.items())]
    # The best score with k cameras is at least the best with fewer (a camera can look at nothing new).
    best = 0.0
    for p in points:
        best = p["score"] = max(best, p["score"])
    return Plan(list(candidates), list(choice.order), cameras, float(score), points, float(ceiling), goal, stages)


def check_goal(goal: Goal, mount: np.ndarray, cost: np.ndarray) -> None:
    """Refuse a goal no choice of these candidates can meet, before any work (UsageError, one line)."""
    n_mounts = len(np.unique(mount))
    if goal.kind == "cameras" and not 1 <= goal.cameras <= n_mounts:
        raise UsageError(f"--cameras {goal.cameras} is above the {n_mounts} candidate mounts; ask for at most "
                         f"{n_mounts}, or add mounts (--mounts both, or [[mounts]] in the scene)"
                         if goal.cameras > n_mounts else f"--cameras {goal.cameras}: give at least 1")
    if goal.kind == "score" and not 0.0 < goal.score <= 1.0:
        raise UsageError(f"--score {goal.score:g} is outside (0, 1]; give the requirement score to reach, for example 0.9")
    if goal.kind == "budget" and (not len(cost) or goal.budget < cost.min() - 1e-9):
        cheapest = float(cost.min()) if len(cost) else float("nan")
        raise UsageError(f"--budget {goal.budget:g} is below the cheapest camera ({cheapest:g}: its mount's cost plus "
                         "its model's); give at least that")


def refine_pointing(site: Site, cameras: Sequence[PTZCamera], options: PlanOptions, pedestrians=None) -> tuple[PTZCamera, ...]:
    """The cameras with their pointing refined by ``local-search`` from where they look (step 5); never a lower score."""
    problem = Problem(site, tuple(cameras), pedestrians)
    ls = LocalSearchOptions(pan_step_deg=options.pan_step_deg, tilt_values_deg=options.tilt_values_deg,
                            zooms=options.zooms, overlap_weight=options.overlap_weight, restarts=0, seed=options.seed)
    result = LocalSearch().solve(problem, ls)
    before = problem.requirement_score(tuple(cameras)).score
    after = result.requirements.score if result.requirements is not None else problem.requirement_score(result.cameras).score
    return tuple(result.cameras) if after >= before else tuple(cameras)


def set_cover_greedy(site: Site, candidates: Sequence[Candidate], goal: Goal, options: PlanOptions | None = None,
                     prepared=None) -> Plan:
    """The plain baseline: greedy over the same (mount, model, pose) rows alone, no relocation, no pointing refinement."""
    base = dataclasses.replace(PlanOptions() if options is None else options, refine=False, relocate=False)
    return plan(site, candidates, goal, base, prepared=prepared)


# --------------------------------------------------------------------------
# the exact plan (MILP)
# --------------------------------------------------------------------------

class ExactPlan(NamedTuple):
    """The MILP's answer over the (candidate, pose) rows.

    rows : chosen row numbers; cameras : their count; score : its score at
    those poses; status : HiGHS's message; optimal : whether it proved the
    optimum within the time limit; bound : its dual bound on the objective
    (cameras for a score goal, the score otherwise); time_s.
    """

    rows: list[int]
    cameras: int
    score: float
    optimal: bool
    bound: float
    status: str
    time_s: float


def exact_fewest(problem: Problem, cands: LevelCandidates, mount: np.ndarray, cost: np.ndarray, score: float,
                 start: int, time_limit: float = MILP_TIME_LIMIT) -> ExactPlan:
    """The fewest (candidate, pose) rows whose score reaches ``score``, exactly, from ``start`` rows known to reach it.

    Minimising the count under a score constraint directly leaves HiGHS a
    weak LP bound; the best score of N rows (:func:`exact_plan`) only grows
    with N, so the fewest is the N at which the best of N - 1 falls short.
    It walks down from ``start`` (greedy's count, which reaches the score at
    the grid's poses), one MILP per step, each within ``time_limit``; ``optimal``
    is False when a step stopped at its limit without proving its answer.
    """
    started = time.perf_counter()
    best = None
    optimal = True
    n = int(start)
    while n >= 1:
        step = exact_plan(problem, cands, mount, cost, Goal(cameras=n), time_limit)
        if step.score < score - SCORE_TOL:
            # n rows cannot reach it when the step is optimal, or its bound says so.
            optimal = step.optimal or step.bound < score - SCORE_TOL
            break
        best = step
        n -= 1
    if best is None:
        return ExactPlan([], 0, 0.0, False, float("nan"), "no choice of the start's size reaches the score",
                         time.perf_counter() - started)
    return best._replace(optimal=optimal, bound=float(best.cameras if optimal else n + 1),
                         time_s=time.perf_counter() - started)


def exact_plan(problem: Problem, cands: LevelCandidates, mount: np.ndarray, cost: np.ndarray, goal: Goal,
               time_limit: float = MILP_TIME_LIMIT) -> ExactPlan:
    """The optimum choice of (candidate, pose) rows for ``goal``, by :func:`scipy.optimize.milp` (HiGHS)::

        x_c in {0, 1}        one per row;  sum of the rows of a mount <= 1
        0 <= y_rj <= 1       sample class j of requirement r met: y_rj <= sum of the rows meeting it
        0 <= t_r <= 1        t_r <= share_r / m_r = sum_j w_rj y_rj / m_r
        score = sum_r coef_r t_r

    minimising ``sum x`` with ``score >= S``, or maximising the score with
    ``sum x <= N`` or ``sum cost x <= B``. The samples of a requirement that
    the same rows meet are merged into one class (lossless: they are met
    together). Exact at the grid's poses, no overlap term.
    """
    started = time.perf_counter()
    a = cands.set.incidence
    n_rows = a.shape[0]
    reqs = problem.requirements
    state = RequirementCounts(problem, [None] * len(problem.cameras), 0.0)
    coef, m = state.coef, state.min_share
    blocks = []                                                   # per requirement: (rows x classes) 0/1, class weights
    for g, r in enumerate(state.ground):
        s = reqs.samples[r]
        sub = sp.csr_matrix(a[:, s])
        sub.data = (sub.data > reqs.level_index[r]).astype(float)
        sub.eliminate_zeros()
        classes = merge_samples(sub, reqs.weights[r])
        blocks.append((r, classes.incidence, classes.weights))
    for p, r in enumerate(state.peds):
        hit = sp.csr_matrix(meets(cands.pedestrians, state.ped_rho[p]).astype(float))
        classes = merge_samples(hit, np.full(hit.shape[1], 1.0 / state.n_pedestrians))
        blocks.append((r, classes.incidence, classes.weights))
    n_y = sum(b[1].shape[1] for b in blocks)
    n_t = reqs.n
    n = n_rows + n_y + n_t
    rows_a, lo, hi = [], [], []
    # One row per mount: sum of its rows <= 1.
    row_mount = mount[cands.set.camera]
    mounts, mount_row = np.unique(row_mount, return_inverse=True)
    rows_a.append(sp.csr_matrix((np.ones(n_rows), (mount_row, np.arange(n_rows))), shape=(len(mounts), n)))
    lo.append(np.full(len(mounts), -np.inf))
    hi.append(np.ones(len(mounts)))
    y0 = n_rows
    score_coef = np.zeros(n)
    for r, inc, w in blocks:
        k = inc.shape[1]
        # y_j - sum_c inc[c, j] x_c <= 0
        yrows = sp.hstack([-inc.T.tocsr(), sp.csr_matrix((k, y0 - n_rows)), sp.identity(k, format="csr"),
                           sp.csr_matrix((k, n - y0 - k))], format="csr")
        rows_a.append(yrows)
        lo.append(np.full(k, -np.inf))
        hi.append(np.zeros(k))
        # t_r - sum_j w_j y_j / m_r <= 0
        trow = np.zeros(n)
        trow[y0:y0 + k] = -w / m[r]
        trow[n_rows + n_y + r] = 1.0
        rows_a.append(sp.csr_matrix(trow))
        lo.append([-np.inf])
        hi.append([0.0])
        y0 += k
    score_coef[n_rows + n_y:] = coef
    integrality = np.zeros(n)
    integrality[:n_rows] = 1
    bounds = scipy.optimize.Bounds(np.zeros(n), np.ones(n))
    if goal.kind == "score":
        c = np.zeros(n)
        c[:n_rows] = 1.0
        rows_a.append(sp.csr_matrix(score_coef))
        lo.append([goal.score - SCORE_TOL])
        hi.append([np.inf])
    else:
        c = -score_coef
        weight = np.zeros(n)
        weight[:n_rows] = 1.0 if goal.kind == "cameras" else cost[cands.set.camera]
        rows_a.append(sp.csr_matrix(weight))
        lo.append([-np.inf])
        hi.append([float(goal.cameras if goal.kind == "cameras" else goal.budget) + 1e-9])
    constraints = scipy.optimize.LinearConstraint(sp.vstack(rows_a, format="csr"), np.concatenate(lo), np.concatenate(hi))
    res = scipy.optimize.milp(c, constraints=constraints, integrality=integrality, bounds=bounds,
                              options={"time_limit": float(time_limit), "mip_rel_gap": 0.0})
    if res.x is None:
        return ExactPlan([], 0, 0.0, False, float("nan"), str(res.message), time.perf_counter() - started)
    chosen = [int(r) for r in np.flatnonzero(res.x[:n_rows] > 0.5)]
    choice = Choice(problem, cands, mount, cost, 0.0)
    for r in chosen:
        choice.add(r)
    bound = getattr(res, "mip_dual_bound", float("nan"))
    bound = float(bound) if goal.kind == "score" else -float(bound)
    return ExactPlan(chosen, len(chosen), choice.score(), res.status == 0, bound, str(res.message),
                     time.perf_counter() - started)
