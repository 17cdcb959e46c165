"""``local-search``: greedy over the candidate grid, then each camera refined on the exact coverage function.

Not from the papers. It maximises, over every camera's continuous pan, tilt
and zoom, ::

    F = sum_j w_j [n_j >= 1] - lambda * sum_j w_j [n_j >= 2]

where ``n_j`` is the number of cameras covering sample ``j`` (the one coverage
model, :func:`ptz3d.coverage.covered_by_camera`) and ``w_j`` its weight in rho
(:meth:`Problem.rho_weights`: ``a1 / N``, plus ``a2 / |targets|`` on target
samples, plus ``a3 / |pedestrians|`` for each pedestrian standing on it). With ``lambda = a1 = 1`` F is rho (eq. 5) without its pedestrian
term: coverage minus overlap plus the target term. The default ``lambda =
0.5`` buys more coverage for some overlap: on the tuning seeds (100-102,
disjoint from the reported 0-19) it is the largest coverage whose overlap
stays under 8 % on empty and target scenes (docs/results/tuning/local-search.txt).

1. **Start.** Lazy greedy over the candidate grid of ``greedy`` (24 pans x 9
   tilts by default), the cameras as given (``init = current``), and
   ``restarts`` seeded random picks from the grid; the start with the largest
   F is kept. Each camera's grid is built from its own footprint windows
   when first asked for, and kept within the memory budget
   (:mod:`ptz3d.control.candidate_store`): never one incidence of every
   camera x every pose.
2. **Sweeps.** In each sweep every camera in turn (in scene order) takes the
   best of these moves, if it raises F:

   * *re-aim*: the best candidate of the grid given where the others look
     (one sparse product over that camera's candidates);
   * *pattern steps*: pan +- ``step_pan_deg``, tilt +- ``step_tilt_deg``,
     zoom x 2^(+- ``step_log2_zoom``), on the exact coverage function;

   and then each camera and its nearest neighbour try to *swap* aim points
   (each aimed at the ground point the other looked at, zoom kept).
   A sweep that moves nothing halves the pattern steps; the search stops when
   the pan step falls below ``min_step_deg``, or after ``iterations`` sweeps.

A move re-evaluates only the moved camera: its covered samples (range-culled,
with the site's cached line of sight, its trial poses in one array pass)
against the others' counts. A camera that found no move is not tried again
until a camera moves whose footprint windows, before or after, come within
its reach, or the steps halve (``skip_settled``, exact: see :class:`_Stale`).
Cameras named in ``hold`` keep their pose and count. Every
move raises F, camera order is fixed and the restarts are seeded, so a run
is deterministic per seed and F never falls. History: iteration 0 the start,
then one entry per sweep, with ``objective_f`` (F) and the moves taken.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control.base import Controller, Problem, Run, history_entry
from ptz3d.control.candidate_store import CandidateStore, store_budget, store_greedy
from ptz3d.control.candidates import CandidateOptions, CandidateSet, rows_to_csr, merge_samples
from ptz3d.control.milp import camera_starts, greedy_select
from ptz3d.control.requirement_counts import LevelCandidates, RequirementCounts, level_candidates, requirement_greedy
from ptz3d.coverage import Coverage, PoseArrays, covered_poses, footprint_windows

OVERLAP_WEIGHT = 0.5     # lambda, chosen on the tuning seeds (docs/results/tuning/local-search.txt); 1 makes F rho
STEP_PAN_DEG = 7.5       # half the candidate grid's pan spacing: the first pattern step refines between its poses
STEP_TILT_DEG = 5.0      # half its tilt spacing
STEP_LOG2_ZOOM = 0.5     # zoom x 1.41 or / 1.41
MIN_STEP_DEG = 0.25      # below this pan step the search has converged (about 0.2 m at 50 m)
RESTARTS = 2
# Up to this many (candidate, sample) pairs the greedy start is the ``greedy`` method's own, over
# merged sample classes, whose float sums break ties as that method does. Past it the merge costs
# more than the whole search, and lazy greedy over each camera's grid (the same rule, its ties
# exact) runs instead: a city of 1,000 cameras has 75 million pairs, a protocol scene 2 million.
CLASS_GREEDY_MAX_NONZEROS = 8_000_000
GAIN_TOL = 1e-12         # a move must raise F by more than this (float noise is not a gain)


@dataclasses.dataclass(frozen=True)
class LocalSearchOptions(CandidateOptions):
    """Options of ``local-search``: the candidate grid (see :class:`CandidateOptions`) and

    overlap_weight : float
        lambda >= 0, the price of a sample covered twice or more (default 0.5; 1 makes F rho).
    restarts : int
        Seeded random starts drawn from the candidate grid, besides greedy and the current pointing (default 2).
    step_pan_deg, step_tilt_deg : float
        First pattern steps, degrees (default 7.5 and 5: half the grid's spacing).
    step_log2_zoom : float
        First zoom step, in log2 of the zoom factor (default 0.5).
    min_step_deg : float
        The search stops when the pan step falls below this (default 0.25).
    swaps : bool
        Try swapping aim points between neighbouring cameras (default True).
    skip_settled : bool
        Do not try again a camera (or pair) that found no move, while nothing
        within its reach has moved since (default True). Exact: the result is
        the same either way, only faster on large sites.
    hold : tuple of str
        Names of cameras that keep their pose: they count, but nothing moves
        them (the halo of a tile, :mod:`ptz3d.tiling`; as ``vpf`` 's option). Default none.

    ``iterations`` bounds the sweeps; ``seed`` seeds the restarts.
    """

    overlap_weight: float = OVERLAP_WEIGHT
    restarts: int = RESTARTS
    step_pan_deg: float = STEP_PAN_DEG
    step_tilt_deg: float = STEP_TILT_DEG
    step_log2_zoom: float = STEP_LOG2_ZOOM
    min_step_deg: float = MIN_STEP_DEG
    swaps: bool = True
    skip_settled: bool = True
    hold: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "hold", tuple(str(n) for n in self.hold))
        if not self.overlap_weight >= 0.0:
            raise ValueError(f"overlap_weight must be >= 0, got {self.overlap_weight}")
        for key in ("step_pan_deg", "step_tilt_deg", "step_log2_zoom", "min_step_deg"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"{key} must be positive, got {getattr(self, key)}")


class CoverageCounts:
    """The cameras' covered samples and per-sample counts, and the gain F of a camera's samples given the others.

    ``lift(i)`` takes camera ``i`` out of the counts, ``gain(samples)`` is
    what those samples would add to F with it out, ``place(i, samples)`` puts
    it back covering ``samples``. Between a lift and a place the counts are
    those of the other cameras.
    """

    def __init__(self, problem: Problem, cameras, weights: np.ndarray, overlap_weight: float,
                 indices: list[np.ndarray] | None = None):
        self.problem, self.weights, self.overlap_weight = problem, weights, overlap_weight
        self.indices = self.cover_many(cameras) if indices is None else list(indices)
        self.counts = np.bincount(np.concatenate(self.indices), minlength=problem.grid.n_samples) if self.indices \
            else np.zeros(problem.grid.n_samples, dtype=np.int64)

    def cover(self, cam: PTZCamera) -> np.ndarray:
        return self.cover_many([cam])[0]

    def value(self, samples: np.ndarray) -> np.ndarray:
        """Each sample's gain when one more camera covers it: +w (newly covered), -lambda w (newly overlapped), 0."""
        n = self.counts[samples]
        return self.weights[samples] * ((n == 0) - self.overlap_weight * (n == 1))

    def gain(self, samples: np.ndarray) -> float:
        return float(self.value(samples).sum())

    def pair_gain(self, first: np.ndarray, second: np.ndarray) -> float:
        """What two lifted cameras covering ``first`` and ``second`` would add to F together."""
        g = self.gain(first)
        self.counts[first] += 1
        g += self.gain(second)
        self.counts[first] -= 1
        return g

    def cover_poses(self, cam: PTZCamera, poses: np.ndarray) -> list[np.ndarray]:
        """The samples ``cam`` covers at each ``(pan, tilt, zoom)`` of ``poses``, in one array pass."""
        p = self.problem
        return covered_poses(PoseArrays.of_poses(cam, poses), [cam], np.zeros(len(poses), dtype=np.int64), p.grid,
                             p.visibility, p.rho_min)

    def cover_many(self, cams) -> list[np.ndarray]:
        """The samples each camera covers, all in one array pass (:func:`ptz3d.coverage.covered_poses`)."""
        cams = list(cams)
        if not cams:
            return []
        p = self.problem
        return covered_poses(PoseArrays.of_cameras(cams), cams, np.arange(len(cams)), p.grid, p.visibility, p.rho_min)

    def row_gains(self, cands: LevelCandidates, lo: int, hi: int) -> np.ndarray:
        """(hi - lo,) the gain of candidates ``lo..hi-1`` (rows of the candidates' incidence) at once."""
        rows = cands.set.incidence[lo:hi]
        return np.bincount(np.repeat(np.arange(rows.shape[0]), np.diff(rows.indptr)),
                           weights=self.value(rows.indices), minlength=rows.shape[0])

    def candidate_footprint(self, cands, c: int) -> np.ndarray:
        """The samples candidate ``c`` covers."""
        a = cands.set.incidence
        return np.asarray(a.indices[a.indptr[c]:a.indptr[c + 1]], dtype=np.int64)

    def seen_pedestrians(self, i: int) -> None:
        """Nothing: this objective counts pedestrians through their samples, within every camera's reach."""
        return None

    def share_snapshot(self) -> None:
        """Nothing: this objective's gains depend on the counts alone, not on shares met."""
        return None

    def lift(self, i: int) -> None:
        self.counts[self.indices[i]] -= 1

    def place(self, i: int, samples: np.ndarray) -> None:
        self.indices[i] = samples
        self.counts[samples] += 1

    def objective(self) -> float:
        """F of the current counts."""
        return float(self.weights @ ((self.counts >= 1) - self.overlap_weight * (self.counts >= 2)))

    def coverage(self) -> Coverage:
        return Coverage(tuple(self.indices), self.counts.copy())


class LocalSearch(Controller):
    """``local-search`` (see the module header). ``Result.extra``: ``objective_f``, ``start``, the moves by kind."""

    name = "local-search"
    Options = LocalSearchOptions

    def run(self, problem: Problem, options: LocalSearchOptions) -> Run:
        if not problem.cameras:
            return Run((), [history_entry(problem, 0, ())], 0, objective_f=0.0, start="current")
        fixed = np.array([c.name in options.hold for c in problem.cameras], dtype=bool)
        if problem.requirements.implicit:
            starts, scored, cands, sizes = _coverage_starts(problem, options, fixed)
            reach_rho = problem.rho_min
        else:
            starts, scored, cands, sizes = _requirement_starts(problem, options)
            reach_rho = float(problem.requirements.levels[0])
        _hold(problem, starts, scored, fixed)
        start_objectives = {name: s.objective() for name, s in scored.items()}
        start = max(start_objectives, key=start_objectives.get)  # ties: the first (current, then greedy)
        state, cams = scored[start], list(starts[start])

        history = [history_entry(problem, 0, cams, cov=state.coverage(), objective_f=state.objective(), start=start)]
        steps = np.array([math.radians(options.step_pan_deg), math.radians(options.step_tilt_deg), options.step_log2_zoom])
        moves = {"re-aim": 0, "pattern": 0, "swap": 0}
        neighbours = _nearest_neighbours(cams)
        neighbours = [(i, j) for i, j in neighbours if not (fixed[i] or fixed[j])]
        stale = _Stale(cams, reach_rho, cands.reach, neighbours, problem.grid)
        stale.hold(fixed)
        if isinstance(state, RequirementCounts):
            stale.watch_shares(state.share_reach(cams), state.min_share)
        sweep = 0
        while sweep < options.iterations and steps[0] >= math.radians(options.min_step_deg):
            sweep += 1
            moved = 0
            for i in range(len(cams)):
                if fixed[i] or (options.skip_settled and not stale.camera[i]):
                    continue  # nothing it could see changed since it last found no move: it would find none again
                before = cams[i]
                seen, shares = state.seen_pedestrians(i), state.share_snapshot()
                kind = _improve_camera(state, cams, i, cands, steps)
                if kind:
                    moves[kind] += 1
                    moved += 1
                    stale.moved(i, before, cams[i], steps, pedestrians=state.seen_pedestrians(i) != seen,
                                shares=(shares, state.share_snapshot()))
                else:
                    stale.camera[i] = False
            if options.swaps:
                for k, (i, j) in enumerate(neighbours):
                    if options.skip_settled and not stale.pair[k]:
                        continue
                    before_i, before_j = cams[i], cams[j]
                    seen, shares = (state.seen_pedestrians(i), state.seen_pedestrians(j)), state.share_snapshot()
                    if _try_swap(state, cams, i, j):
                        moves["swap"] += 1
                        moved += 1
                        changed = seen != (state.seen_pedestrians(i), state.seen_pedestrians(j))
                        after = (shares, state.share_snapshot())
                        stale.moved(i, before_i, cams[i], steps, pedestrians=changed, shares=after)
                        stale.moved(j, before_j, cams[j], steps, pedestrians=changed, shares=after)
                    else:
                        stale.pair[k] = False
            if not moved:
                steps = steps / 2.0
                stale.all()  # smaller steps are new trials for every camera
            history.append(history_entry(problem, sweep, cams, cov=state.coverage(), objective_f=state.objective(),
                                         moved=moved, step_pan_deg=math.degrees(steps[0])))
        sizes |= cands.sizes()
        return Run(cams, history, sweep, cov=state.coverage(), objective_f=state.objective(), start=start,
                   start_objectives=start_objectives, moves=moves, **sizes)


def _coverage_starts(problem: Problem, options: LocalSearchOptions, fixed: np.ndarray):
    """The starts on today's objective F (no ``[[requirements]]``): current, greedy, seeded random picks.

    Each camera's candidate grid is built on first use and kept within the
    budget (:class:`~ptz3d.control.candidate_store.CandidateStore`); greedy
    builds every camera's once, as it must know each camera's best gain.
    """
    t0 = time.perf_counter()
    weights = problem.rho_weights()
    store = CandidateStore(problem, options, store_budget(problem, options), held=fixed)
    store.build_all()
    if store.nonzeros.sum() <= CLASS_GREEDY_MAX_NONZEROS:
        chosen = _class_greedy(problem, store, weights, options.overlap_weight)
    else:
        chosen = store_greedy(store, weights, options.overlap_weight)
    starts = {"current": tuple(problem.cameras), "greedy": store.cameras(problem.cameras, chosen)}
    picks = {"greedy": chosen} | _random_starts(starts, problem, store.sizes, store.cameras, options)
    counts = CoverageCounts(problem, problem.cameras, weights, options.overlap_weight)
    scored = {"current": counts}
    for name, pick in picks.items():
        rows = [store[i].footprint(c) for i, c in enumerate(pick)]
        scored[name] = CoverageCounts(problem, starts[name], weights, options.overlap_weight, indices=rows)
    return starts, scored, _StoreCandidates(store), {"build_s": time.perf_counter() - t0}


def _hold(problem: Problem, starts: dict, scored: dict, fixed: np.ndarray) -> None:
    """Put every fixed camera of every start back where it stands (the requirement starts pick for all)."""
    for i in np.flatnonzero(fixed):
        cam = problem.cameras[i]
        for name, cams in starts.items():
            if cams[i] != cam:
                state = scored[name]
                state.lift(i)
                state.place(i, state.cover(cam))
                starts[name] = cams[:i] + (cam,) + cams[i + 1:]


def _class_greedy(problem: Problem, store: CandidateStore, weights: np.ndarray, overlap_weight: float) -> np.ndarray:
    """``greedy`` 's own picks (:func:`~ptz3d.control.milp.greedy_select` over merged sample classes), as each
    camera's candidate numbers: the same start as the ``greedy`` method, float sums and ties included."""
    rows = [store[i].footprint(c) for i in range(len(store)) for c in range(store.sizes[i])]
    camera = np.repeat(np.arange(len(store)), store.sizes)
    classes = merge_samples(rows_to_csr(rows, problem.grid.n_samples), weights)
    chosen = greedy_select(classes.incidence, camera, classes.weights, overlap_weight).chosen
    return chosen - camera_starts(camera, len(store))[:-1]


def _requirement_starts(problem: Problem, options: LocalSearchOptions):
    """The starts on the requirement objective (:mod:`ptz3d.control.requirement_counts`)."""
    t0 = time.perf_counter()
    empty = RequirementCounts(problem, [None] * len(problem.cameras), options.overlap_weight)
    cands = level_candidates(problem, empty, options)
    sizes = {"poses": int(cands.set.n_poses), "candidates": int(cands.set.incidence.shape[0]),
             "nonzeros_raw": int(cands.set.incidence.nnz), "build_s": time.perf_counter() - t0}
    starts = {"current": tuple(problem.cameras)}
    chosen, _, _ = requirement_greedy(problem, cands, options.overlap_weight)
    starts["greedy"] = cands.set.cameras(problem.cameras, chosen)
    grid = _GridCandidates(problem, cands)
    first = grid.bounds[:-1]                        # a camera's candidate k is row first[i] + k
    randoms = _random_starts(starts, problem, np.diff(grid.bounds),
                             lambda cams, pick: cands.set.cameras(cams, pick + first), options)
    picks = {"greedy": chosen} | {name: pick + first for name, pick in randoms.items()}
    scored = {"current": RequirementCounts(problem, empty.cover_many(problem.cameras), options.overlap_weight)}
    for name, pick in picks.items():
        scored[name] = RequirementCounts(problem, [cands.footprint(c) for c in pick], options.overlap_weight)
    return starts, scored, grid, sizes


def _random_starts(starts: dict, problem: Problem, sizes: np.ndarray, pose, options: LocalSearchOptions) -> dict:
    """Add ``restarts`` seeded random picks to ``starts``: for each camera one of its ``sizes[i]``
    candidates, posed by ``pose(cameras, pick)``; return the picks by name."""
    rng = np.random.default_rng(options.seed)
    picks = {}
    for k in range(options.restarts):
        pick = np.array([rng.integers(0, n) for n in sizes], dtype=np.int64)
        starts[f"random {k + 1}"] = pose(problem.cameras, pick)
        picks[f"random {k + 1}"] = pick
    return picks


class _StoreCandidates:
    """Today's objective's candidates: each camera's grid from the store, gains over its domain."""

    def __init__(self, store: CandidateStore):
        self.store = store
        self.reach = store.reach

    def gains(self, state: CoverageCounts, i: int) -> np.ndarray:
        cc = self.store[i]
        return cc.row_gains(state.value(cc.domain))

    def pose(self, i: int, c: int) -> np.ndarray:
        return self.store[i].poses[c]

    def footprint(self, state: CoverageCounts, i: int, c: int) -> np.ndarray:
        return self.store[i].footprint(c)

    def sizes(self) -> dict:
        s = self.store
        return {"poses": int(s.tried.sum()), "candidates": int(s.sizes.sum()), "nonzeros_raw": int(s.nonzeros.sum()),
                "candidate_builds": s.builds, "candidate_peak_bytes": s.peak_bytes}


class _GridCandidates:
    """The requirement objective's candidates: one incidence of every camera's grid (:class:`LevelCandidates`)."""

    def __init__(self, problem: Problem, cands: LevelCandidates):
        self.cands = cands
        self.bounds = camera_starts(cands.set.camera, len(problem.cameras))
        self.reach = _candidate_reach(problem, cands.set, self.bounds)

    def gains(self, state: RequirementCounts, i: int) -> np.ndarray:
        lo, hi = self.bounds[i], self.bounds[i + 1]
        return state.row_gains(self.cands, lo, hi) if hi > lo else np.zeros(0)

    def pose(self, i: int, c: int) -> np.ndarray:
        return self.cands.set.poses[self.bounds[i] + c]

    def footprint(self, state: RequirementCounts, i: int, c: int) -> np.ndarray:
        return state.candidate_footprint(self.cands, self.bounds[i] + c)

    def sizes(self) -> dict:
        return {}


def _candidate_reach(problem: Problem, cands: CandidateSet, bounds: np.ndarray) -> np.ndarray:
    """(n_cameras,) the horizontal distance from each camera to the farthest sample of its candidates, metres.

    One camera's rows at a time, so the work holds one camera's entries, not the whole incidence's.
    """
    a = cands.incidence
    out = np.zeros(len(problem.cameras))
    for i, cam in enumerate(problem.cameras):
        cols = a.indices[a.indptr[bounds[i]]:a.indptr[bounds[i + 1]]]
        if len(cols):
            xy = problem.grid.points[cols, :2]
            out[i] = np.sqrt(np.max((xy[:, 0] - cam.position[0]) ** 2 + (xy[:, 1] - cam.position[1]) ** 2))
    return out * (1.0 + 1e-9)                      # a hair out, as the range tests are inclusive


class _Stale:
    """Which cameras, and which neighbour pairs, must be tried again in a sweep.

    A camera's trials (its re-aim candidates and pattern steps) depend only on
    the counts of the samples their poses can cover, all within its *reach*:
    the horizontal radius R at the largest zoom its pattern steps try, or the
    farthest sample of its grid candidates (``candidate_reach``). A move changes
    counts only within the mover's old and new coverage, inside its footprint
    windows before and after (:func:`ptz3d.coverage.footprint_windows`: the
    image and range bounds of those two poses). So a camera that found no
    move, with no move since whose windows meet its reach, would find none again: skipping it changes no
    result, only the time (a test runs both ways). The same holds for a pair's
    swap, within the two cameras' reaches. Halving the steps makes every trial new.
    """

    def __init__(self, cams: list[PTZCamera], rho_min: float, candidate_reach: np.ndarray, pairs: list[tuple[int, int]],
                 grid):
        self.grid, self.rho_min = grid, rho_min
        self.xy = np.array([c.position[:2] for c in cams], dtype=float)
        # R(L) = L R(1) (ptz3d.camera.max_range), so each reach is R(1) times the largest zoom tried.
        self.unit = np.array([c.range(rho_min, zoom=1.0) for c in cams])
        self.zoom = np.array([c.zoom for c in cams], dtype=float)
        self.zoom_max = np.array([c.zoom_range[1] for c in cams], dtype=float)
        self.candidate_reach = np.asarray(candidate_reach, dtype=float)   # (n,) metres
        self.pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        self.camera = np.ones(len(cams), dtype=bool)
        self.pair = np.ones(len(self.pairs), dtype=bool)
        self.share_reach: np.ndarray | None = None
        self.fixed = np.zeros(len(cams), dtype=bool)
        self.min_share: np.ndarray | None = None

    def watch_shares(self, share_reach: np.ndarray, min_share: np.ndarray) -> None:
        """Also mark the cameras whose gains a change of a share met may change (the requirement objective).

        A requirement's term ``min(share / m, 1)`` is linear below its cap and
        flat above it, so a camera's gains do not depend on the share while it
        stays where the most that camera can add (``share_reach``, (n, R))
        keeps below the cap, or while it stays at or above the cap; a change
        across marks the camera stale wherever it stands.
        """
        self.share_reach, self.min_share = np.asarray(share_reach, dtype=float), np.asarray(min_share, dtype=float)

    def hold(self, fixed: np.ndarray) -> None:
        """Never mark these cameras stale (they keep their pose)."""
        self.fixed = np.asarray(fixed, dtype=bool)
        self.camera &= ~self.fixed

    def all(self) -> None:
        self.camera[:] = ~self.fixed
        self.pair[:] = True

    def moved(self, i: int, before: PTZCamera, after: PTZCamera, steps: np.ndarray, pedestrians: bool = False,
              shares: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Camera ``i`` went from ``before`` to ``after``: every camera and pair that can see the change is stale.

        ``pedestrians``: the move changed which pedestrians the camera meets,
        which any camera may see from afar (a box's height is not bounded by
        the range at the ground's density): every camera is stale.
        ``shares``: the shares met before and after (:meth:`watch_shares`).
        """
        if pedestrians:
            self.all()
        if shares is not None and shares[0] is not None and self.share_reach is not None:
            old, new = shares
            for r in np.flatnonzero(old != new):
                m, a = self.min_share[r], self.share_reach[:, r]
                # A hair inside the cap, so that float rounding never puts a camera on the wrong side.
                steady = ((old[r] + a <= m - 1e-9) & (new[r] + a <= m - 1e-9)) | ((old[r] >= m) & (new[r] >= m))
                self.camera |= ~steady & ~self.fixed
                if len(self.pairs):
                    self.pair |= ~steady[self.pairs[:, 0]] | ~steady[self.pairs[:, 1]]
        self.zoom[i] = after.zoom
        tried = np.maximum(np.minimum(self.zoom * 2.0 ** steps[2], self.zoom_max), self.zoom)
        reach = np.maximum(self.unit * tried, self.candidate_reach)
        # Every sample whose count the move changed lies in the mover's footprint window before or after.
        hit = np.zeros(len(self.xy), dtype=bool)
        grid = self.grid
        for r0, r1, c0, c1 in footprint_windows(PoseArrays.of_cameras([before, after]), grid, self.rho_min).tolist():
            if r1 > r0 and c1 > c0:
                dx = np.maximum(np.maximum(grid.xs[c0] - self.xy[:, 0], self.xy[:, 0] - grid.xs[c1 - 1]), 0.0)
                dy = np.maximum(np.maximum(grid.ys[r0] - self.xy[:, 1], self.xy[:, 1] - grid.ys[r1 - 1]), 0.0)
                hit |= dx * dx + dy * dy <= reach * reach
        hit[i] = True
        self.camera |= hit & ~self.fixed
        if len(self.pairs):
            self.pair |= hit[self.pairs[:, 0]] | hit[self.pairs[:, 1]]


def _improve_camera(state: CoverageCounts | RequirementCounts, cams: list[PTZCamera], i: int, cands,
                    steps: np.ndarray) -> str | None:
    """Move camera ``i`` to the best of its re-aim and pattern moves if that raises F; the kind of move, or None.

    ``cands``: the candidates (:class:`_StoreCandidates` or :class:`_GridCandidates`).
    """
    cam = cams[i]
    state.lift(i)
    here = state.indices[i]
    best_gain, best, kind = state.gain(here) + GAIN_TOL, None, None
    # Re-aim: every grid candidate of this camera at once.
    per_row = cands.gains(state, i)
    if len(per_row):
        k = int(np.argmax(per_row))
        if per_row[k] > best_gain:
            best_gain, kind = float(per_row[k]), "re-aim"
            best = (cam.with_ptz(*cands.pose(i, k)), cands.footprint(state, i, k))
    trials = _pattern_poses(cam, steps)
    for trial, fp in zip(trials, state.cover_poses(cam, trials)):
        g = state.gain(fp)
        if g > best_gain:
            best_gain, best, kind = g, (cam.with_ptz(*trial), fp), "pattern"
    if best is None:
        state.place(i, here)
        return None
    cams[i] = best[0]
    state.place(i, best[1])
    return kind


def _pattern_poses(cam: PTZCamera, steps: np.ndarray) -> np.ndarray:
    """(m, 3) the pattern moves of one camera as ``(pan, tilt, zoom)``: pan, tilt and zoom one step each
    way, within its ranges (no repeats)."""
    dp, dt, dz = steps
    lo, hi = cam.tilt_range
    zlo, zhi = cam.zoom_range
    out = [((cam.pan + s * dp) % (2.0 * math.pi), cam.tilt, cam.zoom) for s in (1, -1)]
    for s in (1, -1):
        t = float(np.clip(cam.tilt + s * dt, lo, hi))
        if t != cam.tilt:
            out.append((cam.pan, t, cam.zoom))
        z = float(np.clip(cam.zoom * 2.0 ** (s * dz), zlo, zhi))
        if z != cam.zoom:
            out.append((cam.pan, cam.tilt, z))
    return np.array(out, dtype=float)


def _pattern(cam: PTZCamera, steps: np.ndarray) -> list[PTZCamera]:
    """:func:`_pattern_poses` as cameras."""
    return [cam.with_ptz(*pose) for pose in _pattern_poses(cam, steps)]


def _nearest_neighbours(cams: list[PTZCamera], chunk: int = 1024) -> list[tuple[int, int]]:
    """Each camera with its nearest other camera (by mount position), each pair once, in order.

    Ties go to the lower camera. The distances go ``chunk`` cameras at a time, so memory stays bounded.
    """
    if len(cams) < 2:
        return []
    xyz = np.array([c.position for c in cams], dtype=float)
    pairs = set()
    for start in range(0, len(cams), chunk):
        d = np.linalg.norm(xyz[start:start + chunk, None] - xyz[None], axis=2)
        rows = np.arange(len(d))
        d[rows, start + rows] = np.inf
        for i, j in zip((start + rows).tolist(), np.argmin(d, axis=1).tolist()):
            pairs.add((min(i, j), max(i, j)))
    return sorted(pairs)


def _try_swap(state: CoverageCounts, cams: list[PTZCamera], i: int, j: int) -> bool:
    """Aim camera ``i`` where ``j`` looked and ``j`` where ``i`` looked (zooms kept); keep it if F rises."""
    a, b = cams[i].aim_point(), cams[j].aim_point()
    if a is None or b is None:
        return False
    ti, tj = cams[i].aimed_at(b), cams[j].aimed_at(a)
    old_i, old_j = state.indices[i], state.indices[j]
    state.lift(i)
    state.lift(j)
    new_i, new_j = state.cover_many([ti, tj])
    if state.pair_gain(new_i, new_j) > state.pair_gain(old_i, old_j) + GAIN_TOL:
        cams[i], cams[j] = ti, tj
        state.place(i, new_i)
        state.place(j, new_j)
        return True
    state.place(i, old_i)
    state.place(j, old_j)
    return False
