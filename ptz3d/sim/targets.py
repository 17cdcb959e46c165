"""Random target trajectories on the ground grid (ALUL paper, section IV).

Targets walk from cell to cell of a :class:`~ptz3d.grid.GroundGrid`, one move
per time step, "with a bias for moving straight; for a small percentage of
the time, targets will choose to stand still or turn", and never step onto a
cell whose ground is more than ``max_climb`` metres (5 m, the paper's rule)
above or below their own, nor onto a building or other non-ground cell, nor
off the grid. They start on a random ROI cell and may then leave the ROI:
the acquisition metrics count only the steps they spend inside it.

The walk, per target and step, with a heading kept between steps:

* with probability ``p_stand`` it stands still (and keeps its heading);
* else with probability ``p_turn`` it turns: a new heading drawn uniformly
  from the *other* allowed moves (reversing included);
* else it goes straight on; when straight on is not allowed (a wall, a
  climb, the grid's edge) it turns as above;
* a target with no allowed move stands still.

Moves are to the 8 neighbours (king moves, diagonals included) by default,
or to the 4 edge neighbours with ``neighbours=4``; a diagonal move is
allowed when its end cell is, corners are not checked.

Every trajectory is drawn up front, seeded, as an ``(n_targets, n_steps)``
array of sample numbers (the grid's numbering, ``grid.index``), so that every
algorithm of a comparison meets exactly the same targets (paired runs).
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

from ptz3d.grid import GroundGrid

# (row, column) offsets of the moves; the first four are the edge neighbours.
MOVES_8 = np.array([(0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, -1), (-1, 1)], dtype=np.int64)


@dataclasses.dataclass(frozen=True)
class TargetWalk:
    """How targets move (documented defaults).

    p_stand : float
        Probability per step of standing still.
    p_turn : float
        Probability per step of turning to another allowed heading.
    max_climb : float
        Largest ground height difference between two successive cells, metres
        (the paper's 5 m); a larger step up or down is never taken.
    neighbours : 4 or 8
        Edge neighbours only, or edge and diagonal neighbours.
    """

    p_stand: float = 0.05
    p_turn: float = 0.10
    max_climb: float = 5.0
    neighbours: Literal[4, 8] = 8

    def __post_init__(self) -> None:
        if not (0.0 <= self.p_stand <= 1.0 and 0.0 <= self.p_turn <= 1.0 and self.p_stand + self.p_turn <= 1.0):
            raise ValueError(f"p_stand and p_turn must lie in [0, 1] with a sum <= 1 (got {self.p_stand}, {self.p_turn})")
        if not self.max_climb >= 0.0:
            raise ValueError(f"max_climb must be >= 0 metres (got {self.max_climb})")
        if self.neighbours not in (4, 8):
            raise ValueError(f"neighbours must be 4 or 8 (got {self.neighbours})")


def allowed_moves(grid: GroundGrid, walk: TargetWalk = TargetWalk()) -> np.ndarray:
    """(ny, nx, k) bool: from each cell, which of the k moves (rows of ``MOVES_8[:k]``) a target may take.

    A move is allowed when it stays on the grid, ends on a ground cell, and
    changes the ground height by at most ``walk.max_climb`` metres (inclusive).
    Moves from non-ground cells are all False.
    """
    moves = MOVES_8[: walk.neighbours]
    ground = grid.ground
    h = np.asarray(grid.height, dtype=float)
    ny, nx = ground.shape
    pg = np.pad(ground, 1, constant_values=False)
    ph = np.pad(h, 1, constant_values=np.nan)
    out = np.zeros((ny, nx, len(moves)), dtype=bool)
    for k, (dr, dc) in enumerate(moves):
        g = pg[1 + dr:1 + dr + ny, 1 + dc:1 + dc + nx]
        hh = ph[1 + dr:1 + dr + ny, 1 + dc:1 + dc + nx]
        with np.errstate(invalid="ignore"):
            out[..., k] = ground & g & (np.abs(hh - h) <= walk.max_climb)
    return out


def _pick(rng: np.random.Generator, allowed: np.ndarray) -> np.ndarray:
    """(n,) index of a uniformly random True entry of each row of ``allowed`` (n, k); -1 for an all-False row."""
    keys = np.where(allowed, rng.random(allowed.shape), -1.0)
    choice = np.argmax(keys, axis=1)
    return np.where(allowed.any(axis=1), choice, -1)


def random_trajectories(
    grid: GroundGrid,
    n_targets: int,
    n_steps: int,
    roi: np.ndarray | None = None,
    seed: int = 0,
    walk: TargetWalk = TargetWalk(),
) -> np.ndarray:
    """Seeded random walks of ``n_targets`` targets for ``n_steps`` steps.

    Parameters
    ----------
    grid : GroundGrid
        Where they walk; ``grid.height`` (metres) decides the climbs.
    n_targets, n_steps : int
        How many targets, and the length of each trajectory (step 0 is the start).
    roi : (ny, nx) bool, optional
        Cells a target may start on (its ground cells); all ground cells by default.
    seed : int
        Seed of ``numpy.random.default_rng``: the same seed gives the same trajectories.
    walk : TargetWalk
        The movement model (see the module header).

    Returns
    -------
    (n_targets, n_steps) int64
        Sample number of each target's cell at each step (always a ground cell).
    """
    if n_targets < 0 or n_steps < 1:
        raise ValueError(f"n_targets must be >= 0 and n_steps >= 1 (got {n_targets}, {n_steps})")
    start_cells = grid.ground if roi is None else np.asarray(roi, dtype=bool) & grid.ground
    if start_cells.shape != grid.shape:
        raise ValueError(f"roi must have the grid's shape {grid.shape}, got {start_cells.shape}")
    rows0, cols0 = np.nonzero(start_cells)
    if n_targets and not len(rows0):
        raise ValueError("roi holds no ground cell for the targets to start on")
    rng = np.random.default_rng(seed)
    moves = MOVES_8[: walk.neighbours]
    allowed = allowed_moves(grid, walk)
    out = np.empty((n_targets, n_steps), dtype=np.int64)
    if n_targets == 0:
        return out
    pick = rng.integers(0, len(rows0), size=n_targets)
    r, c = rows0[pick], cols0[pick]
    heading = rng.integers(0, len(moves), size=n_targets)
    out[:, 0] = grid.index[r, c]
    everyone = np.arange(n_targets)
    for t in range(1, n_steps):
        a = allowed[r, c]                                        # (n, k)
        roll = rng.random(n_targets)
        stand = roll < walk.p_stand
        turn = (roll >= walk.p_stand) & (roll < walk.p_stand + walk.p_turn)
        straight_ok = a[everyone, heading]
        turn |= ~stand & ~straight_ok
        others = a.copy()
        others[everyone, heading] = False
        new = _pick(rng, others)
        turned = turn & (new >= 0)
        heading = np.where(turned, new, heading)
        go = ~stand & (turned | straight_ok)
        r = np.where(go, r + moves[heading, 0], r)
        c = np.where(go, c + moves[heading, 1], c)
        out[:, t] = grid.index[r, c]
    return out
