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
would (on seeds 100-104, a diffusion model's tours took 0.74-1.36 times the
best panning's steps to acquire; this one's, 0.58-0.93). Each step, every camera in turn (the others as they stand)
takes the move (left or right: it always moves, as Algorithm 1's cameras do)
whose next ``horizon`` steps in that direction acquire the most mass. Mass acquired sooner is worth more time to
acquire saved, so greedy on it is what the time to acquire asks for; the
unmonitored-time utility of hill-climb weighs cells by how long they went
unseen, whatever the chance that a target is still there.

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

HORIZON = 2          # steps each move looks ahead (chosen on seeds 100-104, disjoint from the reported 0-4)
CYCLE_STEPS = 300    # a tour's cycle, time steps: the first sweeps, where the time to acquire is decided, then again
# left, right: tried in this order, the first of equals wins. A camera always moves, as Algorithm 1's
# do: on seeds 100-109 allowing it to stay gave 0.801 (mean) and 1.044 (largest) times the best
# panning's steps to acquire, always moving 0.796 and 0.982.
MOVES = (1, -1)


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


def plan_pan_tour(pm: PanMasks, grid: GroundGrid, start: np.ndarray, cycle: int, horizon: int = HORIZON,
                  walk: TargetWalk = TargetWalk(), progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """(cycle, n_cam) int64 pan indices of each camera's tour, starting at ``start`` (module header)."""
    n_cam, n_pans, n_roi = pm.masks.shape
    masks, roi = pm.masks, pm.roi_cells
    move = mass_transition(grid, walk)
    k = walk.neighbours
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
        for i in range(n_cam):
            others = np.zeros(n_roi, dtype=bool)
            for j in range(n_cam):
                if j != i:
                    others |= masks[j, pans[j]]
            best, best_d = -1.0, 0
            for d in MOVES:
                new = (pans[i] + d) % n_pans
                if min((new - start[i]) % n_pans, (start[i] - new) % n_pans) > left:
                    continue                     # it could not get back to its first pan by the cycle's end
                got, m, p = 0.0, mass, pans[i]
                for _ in range(horizon):
                    p = (p + d) % n_pans
                    m = move @ m
                    got += _acquire(m, roi[others | masks[i, p]], k)
                if got > best + 1e-15:
                    best, best_d = got, d
            pans[i] = (pans[i] + best_d) % n_pans
        tour[t] = pans
        mass = move @ mass
        _acquire(mass, roi[masks[np.arange(n_cam), pans].any(axis=0)], k)
        if progress is not None:
            progress(t, cycle)
    return tour


def _acquire(mass: np.ndarray, cells: np.ndarray, k: int) -> float:
    """Take the mass on ``cells`` (every heading) out of ``mass`` (in place); how much it was."""
    by_cell = mass.reshape(-1, k)
    got = float(by_cell[cells].sum())
    by_cell[cells] = 0.0
    return got


def run_tour(tour: np.ndarray, steps: int) -> np.ndarray:
    """(steps, n_cam) the pans of a run of ``steps`` steps: the tour over and over."""
    return tour[np.arange(steps) % len(tour)]
