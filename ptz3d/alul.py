"""ALUL, Max-ALUL and the unmonitored-time utility (Veluchamy & Anderson; DESIGN.md section 4).

Everything here works on boolean rasters ``(ny, nx)`` of square cells of side
``cell_size`` (lengths come out in the units of ``cell_size``; pass 1 for cells).

* An *uncovered region* is a 4-connected component of uncovered cells of the
  region of interest: unmonitored now, or occluded for good.
* ALUL of a region = pi * Area / Perimeter (eq. 3): by the Cauchy-Crofton
  formula, the mean length of the chords of a convex region, so a disk of
  radius r has pi r / 2 and a square of side a has pi a / 4.
* Max-ALUL is the largest ALUL over the regions at one instant; S-ALUL the
  largest Max-ALUL over the time steps of a run.

The perimeter is measured on the region's outline along cell edges, corrected
for staircases. A digitised boundary at angle theta to the grid is
(|cos theta| + |sin theta|) times longer along cell edges than it is, 4/pi on
average over directions, and it has min(|cos|, |sin|) concave corners per
unit length, (4/pi)(1 - 1/sqrt 2) on average. Subtracting

    c = (4 - pi) / (4 - 2 sqrt 2) = 0.733

per concave corner therefore makes the estimate unbiased over directions and
leaves axis-aligned edges exact, because they have no concave corners: a
square comes out exact, a digitised disk of radius >= 10 cells within about 3 %.

The utility of eq. 1 sums 2^u_z over the cells z seen at this step, u_z the
steps since z was last seen. After a long unseen stretch 2^u_z overflows a
float (u > 1023), so :func:`log2_utility` returns log2 of the sum, computed
as a log-sum-exp: comparisons between candidate moves are unchanged.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import ndimage

# Length removed per concave corner of a staircase outline (see the module header).
CONCAVE_CORRECTION = (4.0 - math.pi) / (4.0 - 2.0 * math.sqrt(2.0))
FOUR_CONNECTED = ndimage.generate_binary_structure(2, 1)


class Regions(NamedTuple):
    """The uncovered regions of a raster.

    labels : (ny, nx) int
        0 outside every region, k for region k (1-based).
    area, perimeter, alul : (n,) float
        Per region, in units of the cell size (area in its square).
    """

    labels: np.ndarray
    area: np.ndarray
    perimeter: np.ndarray
    alul: np.ndarray

    @property
    def max_alul(self) -> float:
        """Max-ALUL: the largest region's ALUL (0 when nothing is uncovered)."""
        return float(self.alul.max(initial=0.0))


def _per_region_edges(labels: np.ndarray, n: int) -> np.ndarray:
    """(n,) outline length along cell edges of each region, in cells (edges to anything else count)."""
    p = np.pad(labels, 1)
    counts = np.zeros(n + 1)
    for a, b in ((p[1:, :], p[:-1, :]), (p[:, 1:], p[:, :-1])):
        diff = a != b
        counts += np.bincount(a[diff], minlength=n + 1) + np.bincount(b[diff], minlength=n + 1)
    return counts[1:]


def _per_region_concave(labels: np.ndarray, n: int) -> np.ndarray:
    """(n,) concave corners of each region: 2 x 2 windows holding three of its cells."""
    p = np.pad(labels, 1)
    w = (p[:-1, :-1], p[:-1, 1:], p[1:, :-1], p[1:, 1:])
    counts = np.zeros(n + 1)
    for i, a in enumerate(w):
        k = sum((a == b).astype(np.int8) for b in w)  # how many of the window's cells share a's label
        three = (k == 3) & (a > 0)
        # Each of the three cells adds a third, so each concave window counts once.
        counts += np.bincount(a[three], minlength=n + 1) / 3.0
    return counts[1:]


def uncovered_regions(uncovered: np.ndarray, cell_size: float = 1.0) -> Regions:
    """The 4-connected uncovered regions of a boolean raster, with area, perimeter and ALUL.

    Parameters
    ----------
    uncovered : (ny, nx) bool
        True on cells of the region of interest that are not seen.
    cell_size : float
        Side of a cell; lengths are returned in its units.
    """
    uncovered = np.asarray(uncovered, dtype=bool)
    if uncovered.ndim != 2:
        raise ValueError(f"uncovered must be a 2-D raster, got shape {uncovered.shape}")
    if not cell_size > 0:
        raise ValueError(f"cell_size must be > 0, got {cell_size}")
    labels, n = ndimage.label(uncovered, structure=FOUR_CONNECTED)
    if n == 0:
        empty = np.zeros(0)
        return Regions(labels, empty, empty, empty)
    area = np.bincount(labels.ravel(), minlength=n + 1)[1:].astype(float)
    perimeter = _per_region_edges(labels, n) - CONCAVE_CORRECTION * _per_region_concave(labels, n)
    alul = math.pi * area / perimeter
    return Regions(labels, area * cell_size**2, perimeter * cell_size, alul * cell_size)


def max_alul(uncovered: np.ndarray, cell_size: float = 1.0) -> float:
    """Max-ALUL of a raster (0 when nothing is uncovered)."""
    return uncovered_regions(uncovered, cell_size).max_alul


def log2_utility(seen: np.ndarray, unseen_steps: np.ndarray) -> float:
    """log2 of eq. 1's utility, sum over the seen cells of 2^u (-inf when no cell is seen).

    Parameters
    ----------
    seen : (N,) bool
        Cells seen at this step.
    unseen_steps : (N,) int or float
        u_z, the steps since each cell was last seen.
    """
    u = np.asarray(unseen_steps, dtype=float)[np.asarray(seen, dtype=bool)]
    if u.size == 0:
        return -math.inf
    top = float(u.max())
    return top + math.log2(float(np.exp2(u - top).sum()))


class UnmonitoredTime:
    """The u_z counters of eq. 1: steps since each cell was last seen.

    ``step(seen)`` first counts one more unseen step for every cell (Algorithm
    1: "unseen cells have count incremented by 1"), then the cells seen now
    go back to 0. Integers, so nothing overflows however long the run.
    """

    def __init__(self, n_cells: int):
        self.u = np.zeros(n_cells, dtype=np.int64)

    def step(self, seen: np.ndarray) -> None:
        self.u += 1
        self.u[np.asarray(seen, dtype=bool)] = 0

    def log2_utility(self, seen: np.ndarray) -> float:
        """log2 of eq. 1 for the cells ``seen`` under the current counters."""
        return log2_utility(seen, self.u)
