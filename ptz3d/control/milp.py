"""``milp`` and ``greedy``: one pose per camera from a discrete candidate grid.

Both controllers choose, for every camera, one candidate of
:mod:`ptz3d.control.candidates` (pan x tilt x zoom grid) and score a choice
with the same objective over the sample classes (merged samples)::

    F = sum_j w_j min(1, n_j) - lambda * sum_j w_j max(0, n_j - 1)

where ``n_j`` is the number of chosen candidates that cover class ``j`` and
``w_j`` the summed :meth:`Problem.sample_weights` of its samples (``a1 / N``
per sample, plus ``a2 / |targets|`` on target samples). The first sum is the
weighted coverage, the second the weighted *excess* coverage: every camera
beyond the first on a sample costs ``lambda`` times its weight. Excess rather
than rho's overlap indicator keeps the model linear without more binaries;
since ``max(0, n - 1) >= [n >= 2]``, with ``lambda >= 1`` the objective F is at
most rho (eq. 5) without its pedestrian term. ``Result.evaluation`` is always
the true metric of the chosen cameras (:meth:`Problem.evaluate`).

``milp`` solves it exactly with :func:`scipy.optimize.milp` (HiGHS)::

    maximise   sum_c p_c x_c + sum_j w_j y_j - lambda sum_j w_j e_j     (j: shared classes)
    subject to sum_{c of camera i} x_c = 1                for every camera i
               y_j <= sum_{c covers j} x_c,  0 <= y_j <= 1
               e_j >= sum_{c covers j} x_c - 1,  e_j >= 0
               x_c in {0, 1}

A class that only one camera's candidates cover can be counted at most once
(the camera takes one pose), so it needs no y_j, e_j or rows: its weight goes
into the constant ``p_c`` of every candidate that covers it. The remaining
*shared* classes (covered from two cameras or more) carry the model. With
``lambda = 0`` the e_j and their rows are left out.

Size: the model grows with the nonzeros of the class incidence, and its LP
relaxation is weak (coverage LPs are). On the protocol scenes (20 cameras,
interval 1, 216 poses each: about 3,900 candidates after dropping empty and
duplicate ones, 1.4 M nonzeros) nearly every sample keeps a candidate set of
its own (about 9,900 classes of 10,000 samples), and HiGHS does not finish its
root node in 60 s; small instances (a few cameras, coarser intervals or
candidate grids) close in seconds. ``milp`` therefore never returns less than
greedy, and always reports its bound and gap.

``greedy`` is the lazy greedy heuristic over the same candidates and objective.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time
from typing import NamedTuple

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from ptz3d.control.base import Controller, Problem, Run, history_entry
from ptz3d.control.candidates import CandidateOptions, CandidateSet, SampleClasses, build_candidates, merge_samples

OVERLAP_WEIGHT = 1.0      # lambda, the price of one unit of weighted excess coverage
TIME_LIMIT = 60.0         # seconds of HiGHS (building the candidates comes on top)
MIP_REL_GAP = 1e-4        # HiGHS stops when (bound - objective) / |objective| <= this


# --------------------------------------------------------------------------
# options
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class GreedyOptions(CandidateOptions):
    """Options of ``greedy``: the candidate grid (see :class:`CandidateOptions`) and

    overlap_weight : float
        lambda >= 0, the weight of the excess-coverage term (default 1.0).

    ``iterations`` and ``seed`` are ignored (greedy runs one step per camera
    and has no randomness).
    """

    overlap_weight: float = OVERLAP_WEIGHT

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.overlap_weight >= 0.0:
            raise ValueError(f"overlap_weight must be >= 0 (a negative price of overlap makes the MILP unbounded), "
                             f"got {self.overlap_weight}")


@dataclasses.dataclass(frozen=True)
class MILPOptions(GreedyOptions):
    """Options of ``milp``: those of ``greedy`` (its fallback) and the solver's limits.

    time_limit : float
        Seconds HiGHS may run (default 60); building the candidates is not counted.
    mip_rel_gap : float
        Relative gap at which HiGHS stops and calls the incumbent optimal (default 1e-4).
    """

    time_limit: float = TIME_LIMIT
    mip_rel_gap: float = MIP_REL_GAP

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.time_limit > 0.0:
            raise ValueError(f"time_limit must be a positive number of seconds, got {self.time_limit}")
        if not self.mip_rel_gap >= 0.0:
            raise ValueError(f"mip_rel_gap must be >= 0, got {self.mip_rel_gap}")


# --------------------------------------------------------------------------
# the objective
# --------------------------------------------------------------------------

def model_objective(incidence: sp.csr_matrix, weights: np.ndarray, chosen: np.ndarray,
                    overlap_weight: float = OVERLAP_WEIGHT) -> float:
    """F of a configuration: weighted coverage minus ``overlap_weight`` x weighted excess.

    Parameters
    ----------
    incidence : (K, J) scipy.sparse matrix
        Candidates x samples (or sample classes), 0/1.
    weights : (J,) float
    chosen : (n_cameras,) int
        The chosen candidate (row) of every camera.
    """
    counts = np.asarray(sp.csr_matrix(incidence)[np.asarray(chosen, dtype=np.int64)].sum(axis=0)).ravel()
    weights = np.asarray(weights, dtype=float)
    return float(weights @ np.minimum(counts, 1.0) - overlap_weight * (weights @ np.maximum(counts - 1.0, 0.0)))


def camera_starts(camera: np.ndarray, n_cameras: int) -> np.ndarray:
    """(n_cameras + 1,) int: candidates of camera i are rows ``starts[i]:starts[i+1]``."""
    return np.searchsorted(camera, np.arange(n_cameras + 1), side="left")


def combinatorial_bound(incidence: sp.csr_matrix, camera: np.ndarray, weights: np.ndarray) -> float:
    """A cheap upper bound on F for any ``lambda >= 0``.

    F <= the weighted union <= min(sum of all weights, sum over cameras of the
    heaviest candidate's weight).
    """
    n = int(camera[-1]) + 1 if len(camera) else 0
    if n == 0:
        return 0.0
    cand_weight = sp.csr_matrix(incidence) @ np.asarray(weights, dtype=float)
    best = np.maximum.reduceat(cand_weight, camera_starts(camera, n)[:-1])
    return float(min(np.sum(weights), best.sum()))


# --------------------------------------------------------------------------
# exact: the MILP
# --------------------------------------------------------------------------

class MILPSolution(NamedTuple):
    """What :func:`solve_milp` found.

    chosen : (n_cameras,) int64 or None
        Candidate of every camera in the incumbent; None when HiGHS found none.
    objective : float
        F of the incumbent (recomputed exactly from ``chosen``); nan without one.
    bound : float
        Upper bound on F: HiGHS's dual bound or :func:`combinatorial_bound`, the smaller.
    gap : float
        ``(bound - objective) / max(|objective|, 1e-12)``; inf without an incumbent.
    status : str
        HiGHS's message.
    optimal : bool
        HiGHS proved the incumbent optimal (within ``mip_rel_gap``).
    time_limit_hit : bool
    nodes : int
        Branch-and-bound nodes.
    variables, constraints : int
        Size of the model handed to HiGHS.
    bound_source : str
        ``"highs"`` or ``"combinatorial"``: which bound was the smaller.
    solve_s : float
        Seconds in HiGHS.
    """

    chosen: np.ndarray | None
    objective: float
    bound: float
    gap: float
    status: str
    optimal: bool
    time_limit_hit: bool
    nodes: int
    variables: int
    constraints: int
    bound_source: str
    solve_s: float


def shared_classes(incidence: sp.csr_matrix, camera: np.ndarray) -> np.ndarray:
    """(J,) bool: classes covered by candidates of two or more cameras.

    The candidates of a class, in increasing order, have non-decreasing camera
    numbers; a class is shared when the camera changes along its list.
    """
    cols = sp.csr_matrix(incidence.T)
    cols.sort_indices()
    cam = np.asarray(camera)[cols.indices]
    change = np.zeros(len(cam), dtype=bool)
    change[1:] = cam[1:] != cam[:-1]
    change[cols.indptr[:-1][np.diff(cols.indptr) > 0]] = False     # the first entry of a row starts nothing
    row_of = np.repeat(np.arange(cols.shape[0]), np.diff(cols.indptr))
    return np.bincount(row_of[change], minlength=cols.shape[0]) > 0


def solve_milp(incidence: sp.csr_matrix, camera: np.ndarray, weights: np.ndarray,
               overlap_weight: float = OVERLAP_WEIGHT, time_limit: float = TIME_LIMIT,
               mip_rel_gap: float = MIP_REL_GAP) -> MILPSolution:
    """Choose one candidate per camera maximising F (module header) with HiGHS.

    Parameters
    ----------
    incidence : (K, J) scipy.sparse matrix
        Candidates x sample classes, 0/1.
    camera : (K,) int
        Camera of each candidate, non-decreasing, every camera 0..n-1 present.
    weights : (J,) float
        Weight of each class (>= 0).
    overlap_weight : float
        lambda >= 0.
    time_limit, mip_rel_gap : float
        HiGHS limits (seconds, relative gap).
    """
    a = sp.csr_matrix(incidence, dtype=float)
    camera = np.asarray(camera, dtype=np.int64)
    w = np.asarray(weights, dtype=float)
    k, n_cam = a.shape[0], int(camera[-1]) + 1
    starts = camera_starts(camera, n_cam)
    if np.any(np.diff(starts) == 0):
        raise ValueError("every camera needs at least one candidate")
    shared = shared_classes(a, camera)
    private_gain = a[:, ~shared] @ w[~shared]            # (K,) weight each candidate surely adds
    a_s, w_s = a[:, shared], w[shared]
    j = a_s.shape[1]
    with_excess = overlap_weight > 0.0 and j > 0

    # Variables [x (K) | y (J) | e (J, only with lambda > 0)]; milp minimises, so negate F.
    cost = [-private_gain, -w_s] + ([overlap_weight * w_s] if with_excess else [])
    partition = sp.csr_matrix((np.ones(k), (camera, np.arange(k))), shape=(n_cam, k))
    at, eye, zero_j = a_s.T.tocsr(), sp.identity(j, format="csr"), sp.csr_matrix((j, j))
    blocks = [[partition, sp.csr_matrix((n_cam, j))], [-at, eye]]         # sum x = 1; y - A^T x <= 0
    lower, upper = [np.ones(n_cam), np.full(j, -np.inf)], [np.ones(n_cam), np.zeros(j)]
    if with_excess:
        blocks = [row + [z] for row, z in zip(blocks, [sp.csr_matrix((n_cam, j)), zero_j])]
        blocks.append([at, zero_j, -eye])                                  # A^T x - e <= 1
        lower.append(np.full(j, -np.inf))
        upper.append(np.ones(j))
    matrix = sp.bmat(blocks, format="csr")
    n_var = matrix.shape[1]
    lb = np.zeros(n_var)
    ub = np.concatenate([np.ones(k + j), np.full(n_var - k - j, np.inf)])
    integrality = np.concatenate([np.ones(k), np.zeros(n_var - k)])

    t0 = time.perf_counter()
    res = scipy.optimize.milp(
        np.concatenate(cost), integrality=integrality, bounds=scipy.optimize.Bounds(lb, ub),
        constraints=scipy.optimize.LinearConstraint(matrix, np.concatenate(lower), np.concatenate(upper)),
        options={"time_limit": float(time_limit), "mip_rel_gap": float(mip_rel_gap), "disp": False},
    )
    solve_s = time.perf_counter() - t0

    chosen = None
    objective = math.nan
    if res.x is not None:
        x = res.x[:k]
        # The largest x of each camera's block (HiGHS returns integers up to its tolerance).
        chosen = np.array([starts[i] + int(np.argmax(x[starts[i]:starts[i + 1]])) for i in range(n_cam)], dtype=np.int64)
        objective = model_objective(a, w, chosen, overlap_weight)
    highs_bound = -res.mip_dual_bound if res.mip_dual_bound is not None else math.inf
    if not math.isfinite(highs_bound):
        highs_bound = math.inf
    cheap = combinatorial_bound(a, camera, w)
    bound, source = (highs_bound, "highs") if highs_bound <= cheap else (cheap, "combinatorial")
    if chosen is not None:
        # The incumbent is exactly feasible, so the optimum is at least its F; HiGHS's
        # bound can sit a tolerance below it.
        bound = max(bound, objective)
        gap = max(bound - objective, 0.0) / max(abs(objective), 1e-12)
    else:
        gap = math.inf
    return MILPSolution(
        chosen=chosen, objective=objective, bound=float(bound), gap=float(gap), status=str(res.message),
        optimal=bool(res.status == 0), time_limit_hit=bool(res.status == 1),
        nodes=int(res.mip_node_count or 0), variables=int(n_var), constraints=int(matrix.shape[0]),
        bound_source=source, solve_s=solve_s,
    )


# --------------------------------------------------------------------------
# heuristic: lazy greedy
# --------------------------------------------------------------------------

class GreedySolution(NamedTuple):
    """What :func:`greedy_select` chose.

    chosen : (n_cameras,) int64
        Candidate of every camera.
    order : (n_cameras,) int64
        Cameras in the order they were assigned.
    gains : (n_cameras,) float
        Marginal gain in F of each assignment, in that order.
    objective : float
        F of the final choice.
    """

    chosen: np.ndarray
    order: np.ndarray
    gains: np.ndarray
    objective: float


def greedy_select(incidence: sp.csr_matrix, camera: np.ndarray, weights: np.ndarray,
                  overlap_weight: float = OVERLAP_WEIGHT) -> GreedySolution:
    """Assign cameras one at a time, each step the candidate of largest marginal gain in F.

    The gain of candidate c given the cameras assigned so far is the weight of
    the classes it newly covers minus ``lambda`` times the weight of those it
    covers again. A class's term only ever falls (from ``+w_j`` to
    ``-lambda w_j``) as cameras are added, so a gain computed earlier is an
    upper bound on the current one: the lazy evaluation (recompute the top of
    the priority queue only) picks exactly what a full re-evaluation would.
    Ties go to the lower candidate number, so the result is deterministic.

    Guarantee: F is submodular for every ``lambda >= 0`` (a concave function
    of each class's count), but monotone only for ``lambda = 0``. For
    ``lambda = 0`` (pure weighted coverage) greedy over this partition matroid
    (one candidate per camera) is a 1/2-approximation (Fisher, Nemhauser and
    Wolsey 1978); the 1 - 1/e bound holds for a cardinality constraint, not
    here. For ``lambda > 0`` F is not monotone, gains can be negative, and
    every camera must still take a pose: there is no approximation guarantee.

    Parameters
    ----------
    incidence : (K, J) scipy.sparse matrix
        Candidates x sample classes, 0/1.
    camera : (K,) int
        Camera of each candidate (every camera 0..n-1 present).
    weights : (J,) float
    overlap_weight : float
        lambda >= 0.
    """
    a = sp.csr_matrix(incidence, dtype=float)
    a.sort_indices()
    camera = np.asarray(camera, dtype=np.int64)
    w = np.asarray(weights, dtype=float)
    n_cam = int(camera[-1]) + 1 if len(camera) else 0
    counts = np.zeros(a.shape[1], dtype=np.int64)
    chosen = np.full(n_cam, -1, dtype=np.int64)

    def gain(c: int) -> float:
        idx = a.indices[a.indptr[c]:a.indptr[c + 1]]
        wc, new = w[idx], counts[idx] == 0
        return float(wc[new].sum() - overlap_weight * wc[~new].sum())

    # Entries (-gain, candidate, step at which the gain was computed).
    heap = [(-gain(c), c, 0) for c in range(a.shape[0])]
    heapq.heapify(heap)
    order, gains = [], []
    step = 0
    while heap and step < n_cam:
        neg, c, at = heapq.heappop(heap)
        if chosen[camera[c]] >= 0:
            continue                                   # its camera already has a pose
        if at < step:
            heapq.heappush(heap, (-gain(c), c, step))  # stale: refresh and look again
            continue
        chosen[camera[c]] = c
        idx = a.indices[a.indptr[c]:a.indptr[c + 1]]
        counts[idx] += 1
        order.append(int(camera[c]))
        gains.append(-neg)
        step += 1
    return GreedySolution(chosen, np.array(order, dtype=np.int64), np.array(gains, dtype=float),
                          model_objective(a, w, chosen, overlap_weight))


# --------------------------------------------------------------------------
# the controllers
# --------------------------------------------------------------------------

def reduce_problem(problem: Problem, options: CandidateOptions,
                   weights: np.ndarray | None = None) -> tuple[CandidateSet, SampleClasses, dict]:
    """Candidates and merged sample classes of a problem (weights: :meth:`Problem.sample_weights` unless
    given), and their sizes for ``Result.extra``."""
    t0 = time.perf_counter()
    cands = build_candidates(problem, options.pan_step_deg, options.tilt_values_deg, options.zooms)
    classes = merge_samples(cands.incidence, problem.sample_weights() if weights is None else weights)
    sizes = {
        "poses": int(cands.n_poses),                       # candidates before dropping empty/duplicate ones
        "candidates": int(cands.incidence.shape[0]),
        "nonzeros_raw": int(cands.incidence.nnz),          # candidates x samples
        "nonzeros": int(classes.incidence.nnz),            # candidates x sample classes
        "samples_coverable": int(np.count_nonzero(classes.of_sample >= 0)),
        "sample_classes": int(classes.incidence.shape[1]),
        "build_s": time.perf_counter() - t0,
    }
    return cands, classes, sizes


class MILP(Controller):
    """``milp``: the exact optimum of F over the candidate grid, or the best HiGHS finds in time.

    Greedy runs first (it is cheap); the result is HiGHS's incumbent, or
    greedy's choice when HiGHS stopped at the time limit with no incumbent or
    a worse one. ``Result.extra`` holds ``objective`` (F of the returned
    cameras), ``bound`` (an upper bound on F over the candidate grid),
    ``gap``, ``status`` (HiGHS's message), ``optimal`` (HiGHS proved
    optimality within ``mip_rel_gap``), ``time_limit_hit``, ``solution``
    (``"milp"`` or ``"greedy"``), ``milp_objective`` (None without an
    incumbent), ``greedy_objective``, the sizes of the model
    (``candidates``, ``nonzeros``, ``sample_classes``, ...) and timings.
    History: iteration 0 the starting cameras, iteration 1 the solution.
    ``iterations`` and ``seed`` are ignored.
    """

    name = "milp"
    Options = MILPOptions

    def run(self, problem: Problem, options: MILPOptions) -> Run:
        history = [history_entry(problem, 0, problem.cameras)]
        if not problem.cameras:
            return Run((), history, 0, objective=0.0, bound=0.0, gap=0.0,
                       optimal=True, status="no cameras")
        cands, classes, sizes = reduce_problem(problem, options)
        greedy = greedy_select(classes.incidence, cands.camera, classes.weights, options.overlap_weight)
        sol = solve_milp(classes.incidence, cands.camera, classes.weights, options.overlap_weight,
                         options.time_limit, options.mip_rel_gap)
        # Return the better of HiGHS's incumbent and greedy's choice: stopped by the time
        # limit, HiGHS may hold no incumbent or one worse than greedy's. The bound holds for both.
        if sol.chosen is not None and sol.objective >= greedy.objective:
            chosen, objective, solution = sol.chosen, sol.objective, "milp"
        else:
            chosen, objective, solution = greedy.chosen, greedy.objective, "greedy"
        bound = max(sol.bound, objective)
        gap = (bound - objective) / max(abs(objective), 1e-12)
        cams = cands.cameras(problem.cameras, chosen)
        history.append(history_entry(problem, 1, cams, model_objective=objective))
        return Run(
            cams, history, 1,
            objective=objective, bound=bound, gap=gap, status=sol.status, optimal=sol.optimal,
            time_limit_hit=sol.time_limit_hit, solution=solution,
            milp_objective=None if sol.chosen is None else sol.objective, greedy_objective=greedy.objective,
            nodes=sol.nodes, variables=sol.variables, constraints=sol.constraints,
            bound_source=sol.bound_source, solve_s=sol.solve_s, **sizes,
        )


class Greedy(Controller):
    """``greedy``: lazy greedy over the candidate grid (see :func:`greedy_select` for its guarantee).

    History: iteration 0 the starting cameras, then iteration k once k cameras
    have their pose (the others still at their starting pose). ``Result.extra``
    holds ``objective`` (F) and the sizes of the candidate set.
    """

    name = "greedy"
    Options = GreedyOptions

    def run(self, problem: Problem, options: GreedyOptions) -> Run:
        history = [history_entry(problem, 0, problem.cameras)]
        if not problem.cameras:
            return Run((), history, 0, objective=0.0)
        if not problem.requirements.implicit:
            return self._run_requirements(problem, options, history)
        cands, classes, sizes = reduce_problem(problem, options)
        sol = greedy_select(classes.incidence, cands.camera, classes.weights, options.overlap_weight)
        return self._placed(problem, cands, sol.chosen, sol.order, sol.gains, history, objective=sol.objective, **sizes)

    def _run_requirements(self, problem: Problem, options: GreedyOptions, history: list) -> Run:
        """Greedy on the requirement score - lambda overlap (:mod:`ptz3d.control.requirement_counts`)."""
        from ptz3d.control.requirement_counts import RequirementCounts, level_candidates, requirement_greedy

        empty = RequirementCounts(problem, [None] * len(problem.cameras), options.overlap_weight)
        cands = level_candidates(problem, empty, options)
        chosen, order, gains = requirement_greedy(problem, cands, options.overlap_weight)
        return self._placed(problem, cands.set, chosen, order, gains, history, objective=float(sum(gains)),
                            candidates=int(cands.set.incidence.shape[0]))

    @staticmethod
    def _placed(problem: Problem, cands, chosen, order, gains, history: list, **extra) -> Run:
        """The run of a greedy choice: one history entry per camera placed, in order."""
        cams = list(problem.cameras)
        objective = 0.0
        for k, (i, g) in enumerate(zip(order, gains), start=1):
            cams[i] = problem.cameras[i].with_ptz(*cands.poses[chosen[i]])
            objective += g
            history.append(history_entry(problem, k, cams, camera=problem.cameras[i].name, gain=float(g),
                                         model_objective=objective))
        return Run(cams, history, len(order), **extra)
