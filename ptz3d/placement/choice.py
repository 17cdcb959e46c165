"""The choice over (candidate, pose) rows: at most one per mount, greedy, relocation, fewer cameras, the ceiling.

The rows are :class:`~ptz3d.control.requirement_counts.LevelCandidates` of
every candidate camera; the score's counts are a
:class:`~ptz3d.control.requirement_counts.RequirementCounts` over them
(:mod:`ptz3d.placement` tells the stages).
"""

from __future__ import annotations

import heapq
from typing import Callable, Sequence

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control.base import Problem
from ptz3d.control.candidates import CandidateOptions
from ptz3d.control.requirement_counts import LevelCandidates, RequirementCounts, level_candidates
from ptz3d.placement.candidates import Candidate
from ptz3d.placement.goal import GAIN_TOL, SCORE_TOL, Goal
from ptz3d.requirements import meets
from ptz3d.site import Site

FREE_PRICE = 1e-9         # the price a gain per unit cost divides by for a camera that costs nothing
RELOCATION_SWEEPS = 5     # at most this many relocation sweeps per stage (each moves every camera at most once)


def prepare(site: Site, candidates: Sequence[Candidate], options: CandidateOptions,
            pedestrians=None) -> tuple[Problem, LevelCandidates]:
    """The problem of every candidate and the footprints of all their poses (module header, step 1)."""
    cameras = tuple(c.camera for c in candidates)
    problem = Problem(site, None if cameras == site.scene.cameras else cameras, pedestrians)
    empty = RequirementCounts(problem, [None] * len(problem.cameras), options.overlap_weight)
    return problem, level_candidates(problem, empty, options)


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
    # Per unit cost with a budget: an installed camera costs nothing, and its key is then its gain over a tiny price.
    price = np.maximum(choice.row_cost, FREE_PRICE)
    key = gains / price if by_cost else gains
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
                heapq.heappush(heap, (-(g / price[r] if by_cost else g), r, step))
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
        xy = choice.problem.grid.points[a.indices, :2]
        self.box = np.full((a.shape[0], 4), np.nan)             # x0, y0, x1, y1 of each row's samples
        filled = np.diff(a.indptr) > 0
        starts = a.indptr[:-1][filled]
        for k, (op, col) in enumerate(((np.minimum, 0), (np.minimum, 1), (np.maximum, 0), (np.maximum, 1))):
            self.box[filled, k] = op.reduceat(xy[:, col], starts)
        # The most one row adds to each ground requirement's share: the cap is out of reach while met + this < m.
        self.most = state.most_per_row(a)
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
