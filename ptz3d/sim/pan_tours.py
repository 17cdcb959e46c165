"""Patrol tours of panning cameras: a cycle of pans planned on the targets' expected unacquired mass (the ALUL setting).

The cameras of :mod:`ptz3d.sim.acquisition` only pan, one pan step per time
step. A patrol tour is a cycle of ``cycle`` pans per camera that the camera
runs by itself, over and over: ``pans[t] = tour[t % cycle]``, each step at
most one pan step from the last (the cycle closes: its last pan is within one
step of its first). It is designed once, before the run, from what the
simulation knows of its targets: they start on random ROI cells and walk
(:class:`~ptz3d.sim.targets.TargetWalk`), and a target is acquired the first
time it stands on a seen cell.

**Design.** The expected share of targets not yet acquired is a mass over
(cell, heading) states. It starts uniform over the ROI's cells and the
headings; each step it moves as one step of the targets' walk does
(:func:`mass_transition`: the walk itself, as a Markov chain), and the mass on
the cells seen at that step is acquired (removed). The headings matter: the
targets mostly go straight on, so they spread out faster than a diffusion
would. The mean time to acquire is the sum over the steps of the mass that has
entered the visible ROI and is not yet acquired
(:func:`expected_time_to_acquire`); its tail decides it: with hill-climb on
the campus's A,B,C,D, half the targets are acquired at once, and the targets
that take over 50 steps give 72 % of the summed steps. A look-ahead of a step
or two weighs only the mass at the edge of the view.

So each step, every camera in turn (the others as they now stand) takes the
move, left or right, whose sweep on in that direction is worth the most: the
mass it would newly see at each of the next ``n_pans`` steps (the others'
cells taken out), the k-th step's weighed by ``DISCOUNT ** k``: mass further
along still counts, nearer mass more. It always moves, as Algorithm 1's cameras do.
Mass acquired sooner saves more waiting, so the discount is what the time to
acquire asks for; the unmonitored-time utility of hill-climb weighs cells by
how long they went unseen, whatever the chance that a target is still there.

Steps near the end of the cycle allow only moves from which the camera can
still get back to its first pan in time, so the tour closes.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp

from ptz3d.grid import GroundGrid
from ptz3d.sim.acquisition import PanMasks
from ptz3d.sim.targets import MOVES_8, TargetWalk, allowed_moves

# The weight of the mass a sweep newly sees k steps on, DISCOUNT ** k. Chosen on the model's own
# expected time to acquire (expected_time_to_acquire: no seeded targets), over the four campus sets of
# two or more cameras, as a ratio to the best panning's: 0.6 gave 0.721 (mean), 0.7 0.718, 0.8 0.719,
# 0.9 0.731; 0.8 was best on the two hardest sets (A,B,C,D and A-E). The horizon-2 look-ahead of before gave 0.756.
DISCOUNT = 0.8
CYCLE_STEPS = 300    # a tour's cycle, time steps: the first sweeps, where the time to acquire is decided, then again
MOVES = (1, -1)      # left, right: tried in this order, the first of equals wins


def mass_transition(grid: GroundGrid, walk: TargetWalk = TargetWalk()) -> sp.csr_matrix:
    """The targets' walk as a Markov chain on (cell, heading) states: ``m_next = T @ m``, state ``cell * K + heading``.

    ``K = walk.neighbours`` headings (the rows of ``MOVES_8[:K]``); cells are the
    grid's sample numbers. From (cell, h), as :func:`~ptz3d.sim.targets.random_trajectories`
    walks: stand still (keeping h) with ``p_stand``; else turn with ``p_turn`` to
    one of the other allowed headings alike and take it; else go straight on
    along h; straight on not allowed, it turns; with no other heading allowed,
    it goes straight on; with no move allowed at all, it stands.
    """
    allowed = allowed_moves(grid, walk)
    k = walk.neighbours
    idx = grid.index
    r, c = np.nonzero(grid.ground)
    src = idx[r, c]
    ok = allowed[r, c]                                   # (m, K)
    stuck = ~ok.any(axis=1)
    dest = np.full(ok.shape, -1, dtype=np.int64)
    for h, (dr, dc) in enumerate(MOVES_8[:k]):
        dest[ok[:, h], h] = idx[r[ok[:, h]] + dr, c[ok[:, h]] + dc]
    go = 1.0 - walk.p_stand - walk.p_turn
    rows, cols, vals = [], [], []
    for h in range(k):
        rows.append(src * k + h)
        cols.append(src * k + h)
        vals.append(np.where(stuck, 1.0, walk.p_stand))
        straight = ok[:, h]
        turns = ok.copy()
        turns[:, h] = False
        n_turns = turns.sum(axis=1)
        # Turning takes p_turn, and going straight's share too where straight on is not allowed.
        p_turns = np.where(straight, walk.p_turn, walk.p_turn + go)
        for g in range(k):
            sel = turns[:, g]
            rows.append(src[sel] * k + h)
            cols.append(dest[sel, g] * k + g)
            vals.append(p_turns[sel] / n_turns[sel])
        sel = straight
        rows.append(src[sel] * k + h)
        cols.append(dest[sel, h] * k + h)
        vals.append(go + np.where(n_turns[sel] == 0, walk.p_turn, 0.0))    # nowhere else to turn: on it goes
    n = grid.n_samples * k
    step = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return step.T.tocsr()


def plan_pan_tour(pm: PanMasks, grid: GroundGrid, start: np.ndarray, cycle: int, discount: float = DISCOUNT,
                  walk: TargetWalk = TargetWalk(), progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """(cycle, n_cam) int64 pan indices of each camera's tour, starting at ``start`` (module header)."""
    n_cam, n_pans, n_roi = pm.masks.shape
    masks, roi = pm.masks, pm.roi_cells
    move = mass_transition(grid, walk)
    k = walk.neighbours
    weights = discount ** np.arange(1, n_pans + 1)
    ahead = np.arange(1, n_pans + 1)
    start = np.asarray(start, dtype=np.int64)
    pans = start.copy()
    tour = np.zeros((cycle, n_cam), dtype=np.int64)
    tour[0] = pans
    mass = np.zeros((grid.n_samples, k))
    mass[roi] = 1.0 / (len(roi) * k)                     # a random ROI cell, and a random first heading
    mass = mass.ravel()
    _acquire(mass, roi[masks[np.arange(n_cam), pans].any(axis=0)], k)
    for t in range(1, cycle):
        left = cycle - t                         # steps after this one to get back to the first pan
        cell_mass = (move @ mass).reshape(-1, k)[roi].sum(axis=1)      # what the next step can acquire
        for i in range(n_cam):
            others = np.zeros(n_roi, dtype=bool)
            for j in range(n_cam):
                if j != i:
                    others |= masks[j, pans[j]]
            free = np.where(others, 0.0, cell_mass)
            best, best_d = -1.0, 0
            for d in MOVES:
                new = (pans[i] + d) % n_pans
                if min((new - start[i]) % n_pans, (start[i] - new) % n_pans) > left:
                    continue                     # it could not get back to its first pan by the cycle's end
                swept = np.logical_or.accumulate(masks[i, (pans[i] + d * ahead) % n_pans], axis=0)
                value = float(np.diff(swept @ free, prepend=0.0) @ weights)
                if value > best + 1e-15:
                    best, best_d = value, d
            pans[i] = (pans[i] + best_d) % n_pans
        tour[t] = pans
        mass = move @ mass
        _acquire(mass, roi[masks[np.arange(n_cam), pans].any(axis=0)], k)
        if progress is not None:
            progress(t, cycle)
    return tour


def expected_time_to_acquire(pm: PanMasks, grid: GroundGrid, pans: np.ndarray,
                             walk: TargetWalk = TargetWalk()) -> float:
    """The model's mean steps to acquire of a run of ``pans`` (steps, n_cam): the simulation's metric in expectation.

    A target starts on a uniform ROI cell and heading and walks by
    :func:`mass_transition`; it enters on its first step on a visible ROI cell
    (seen from some camera at some pan) and is acquired on its first step on a
    seen one. The mean of (acquired - entered) over the targets acquired within
    the run is the sum over the steps of the entered, unacquired mass, over the
    mass acquired. NaN when none is.
    """
    n_cam = pm.masks.shape[0]
    move = mass_transition(grid, walk)
    k = walk.neighbours
    visible = pm.roi_cells[pm.masks.any(axis=(0, 1))]
    outside = np.zeros((grid.n_samples, k))               # not yet entered
    outside[pm.roi_cells] = 1.0 / (len(pm.roi_cells) * k)
    waiting = np.zeros_like(outside)                      # entered, not yet acquired
    waited = acquired = 0.0
    for t, row in enumerate(np.asarray(pans, dtype=np.int64)):
        if t:
            outside = (move @ outside.ravel()).reshape(-1, k)
            waiting = (move @ waiting.ravel()).reshape(-1, k)
        waiting[visible] += outside[visible]
        outside[visible] = 0.0
        acquired += _acquire(waiting.ravel(), pm.roi_cells[pm.masks[np.arange(n_cam), row].any(axis=0)], k)
        waited += float(waiting.sum())
    return waited / acquired if acquired > 0 else float("nan")


def _acquire(mass: np.ndarray, cells: np.ndarray, k: int) -> float:
    """Take the mass on ``cells`` (every heading) out of ``mass`` (in place); how much it was."""
    by_cell = mass.reshape(-1, k)
    got = float(by_cell[cells].sum())
    by_cell[cells] = 0.0
    return got


def run_tour(tour: np.ndarray, steps: int) -> np.ndarray:
    """(steps, n_cam) the pans of a run of ``steps`` steps: the tour over and over."""
    return tour[np.arange(steps) % len(tour)]
