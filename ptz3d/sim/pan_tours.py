"""Patrol tours of panning cameras: a cycle of pans planned on the targets' expected unacquired mass (the ALUL setting).

The cameras of :mod:`ptz3d.sim.acquisition` only pan, one pan step per time
step. A patrol tour is a cycle of ``cycle`` pans per camera that the camera
runs by itself, over and over: ``pans[t] = tour[t % cycle]``, each step at
most one pan step from the last (the cycle closes: its last pan is within one
step of its first). It is designed once, before the run, from what the
simulation knows of its targets: they start on random ROI cells and walk
(:class:`~ptz3d.sim.targets.TargetWalk`), and a target is acquired the first
time it stands on a seen cell.

**Design.** The expected share of targets not yet acquired is a mass over the
grid's cells. It starts uniform over the ROI; each step it moves as one step
of the targets' walk does (a Markov chain on the allowed moves: stand still
with ``p_stand``, else any allowed move alike, the walk's preference for going
straight left out), and the mass on the cells seen at that step is acquired
(removed). Each step, every camera in turn (the others as they stand)
takes the move (left, right, or stay) whose next ``horizon`` steps in that
direction acquire the most mass. Mass acquired sooner is worth more time to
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

HORIZON = 4          # steps each move looks ahead (chosen on seeds 100-104, disjoint from the reported 0-4)
MOVES = (1, -1, 0)   # left, right, stay: tried in this order, the first of equals wins


def mass_transition(grid: GroundGrid, walk: TargetWalk = TargetWalk()) -> sp.csr_matrix:
    """(N, N) the one-step transition of the targets' mass, as ``m_next = T @ m`` over the grid's samples.

    From each ground cell: stay with ``walk.p_stand`` (always, with no allowed
    move), else each allowed move (:func:`~ptz3d.sim.targets.allowed_moves`) alike.
    """
    allowed = allowed_moves(grid, walk)
    idx = grid.index
    r, c = np.nonzero(grid.ground)
    n_allowed = allowed[r, c].sum(axis=1)
    src = idx[r, c]
    rows, cols, vals = [src], [src], [np.where(n_allowed > 0, walk.p_stand, 1.0)]
    for k, (dr, dc) in enumerate(MOVES_8[: walk.neighbours]):
        ok = allowed[r, c, k]
        rows.append(src[ok])
        cols.append(idx[r[ok] + dr, c[ok] + dc])
        vals.append((1.0 - walk.p_stand) / n_allowed[ok])
    n = grid.n_samples
    step = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return step.T.tocsr()


def plan_pan_tour(pm: PanMasks, grid: GroundGrid, start: np.ndarray, cycle: int, horizon: int = HORIZON,
                  walk: TargetWalk = TargetWalk(), progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """(cycle, n_cam) int64 pan indices of each camera's tour, starting at ``start`` (module header)."""
    n_cam, n_pans, n_roi = pm.masks.shape
    masks, roi = pm.masks, pm.roi_cells
    move = mass_transition(grid, walk)
    start = np.asarray(start, dtype=np.int64)
    pans = start.copy()
    tour = np.zeros((cycle, n_cam), dtype=np.int64)
    tour[0] = pans
    mass = np.zeros(grid.n_samples)
    mass[roi] = 1.0 / len(roi)
    mass[roi[masks[np.arange(n_cam), pans].any(axis=0)]] = 0.0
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
                    seen = roi[others | masks[i, p]]
                    got += float(m[seen].sum())
                    m = m.copy()
                    m[seen] = 0.0
                if got > best + 1e-15:
                    best, best_d = got, d
            pans[i] = (pans[i] + best_d) % n_pans
        tour[t] = pans
        mass = move @ mass
        mass[roi[masks[np.arange(n_cam), pans].any(axis=0)]] = 0.0
        if progress is not None:
            progress(t, cycle)
    return tour


def run_tour(tour: np.ndarray, steps: int) -> np.ndarray:
    """(steps, n_cam) the pans of a run of ``steps`` steps: the tour over and over."""
    return tour[np.arange(steps) % len(tour)]
