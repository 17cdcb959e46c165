"""The exact plan: the same choice over the same (candidate, pose) rows as a MILP (HiGHS), to measure against."""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from ptz3d.control.base import Problem
from ptz3d.control.candidates import merge_samples
from ptz3d.control.requirement_counts import LevelCandidates, RequirementCounts
from ptz3d.placement.choice import Choice
from ptz3d.placement.goal import SCORE_TOL, Goal
from ptz3d.requirements import meets

MILP_TIME_LIMIT = 60.0    # seconds of HiGHS for each exact solve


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
