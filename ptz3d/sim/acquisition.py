"""Target acquisition with panning cameras (Veluchamy & Anderson, the ALUL paper).

The cameras stand still and only pan; tilt and zoom stay as the scene sets
them. Pans are discrete: ``n_pans = 360 / pan_step`` angles ``2 pi k / n_pans``
(radians, counter-clockwise from +x), and everything works on pan *indices*
k. A camera's move to the *left* is ``k + 1`` (counter-clockwise seen from
above, which is to the camera's left), to the *right* ``k - 1``, both modulo
``n_pans``.

Precompute once (:func:`pan_masks`): for every camera and every pan, the
boolean mask over the region of interest (ROI) of the cells the coverage
model sees (:func:`ptz3d.coverage.covered_by_camera`). A simulation step is
then mask ORs, the utility of eq. 1 and, for ``s-alul`` and the per-step
series, Max-ALUL on the ROI's bounding-box raster (:mod:`ptz3d.alul`).

* *Visible* cells of the ROI: some camera sees them at some pan; *occluded*:
  no camera at any pan (:func:`visible_cells`).
* *Uncovered* at a step: ROI cells that no camera sees now (unmonitored or
  occluded). Max-ALUL of a step is the largest ALUL of the 4-connected
  uncovered regions, in metres (cells of side ``interval``); S-ALUL is the
  largest Max-ALUL over the steps of a run.
* TVA (total viewing area) of a step: the ROI cells seen now.

Time: steps ``t = 0 .. steps - 1``. At ``t = 0`` the cameras hold their
start pans; at every later step each camera moves once (Algorithm 1), and the
cells seen at step t are those the cameras see at their step-t pans.

Algorithm 1 as built (the PDF's text of it is garbled; the choices are ours):

1. Unseen counters u_z (:class:`ptz3d.alul.UnmonitoredTime`) start at 0 and
   are updated after every step's moves: +1 everywhere, 0 where seen. The
   paper increments before the camera loop; adding 1 to every u_z doubles
   every utility and changes no comparison, so the order does not matter.
2. The cameras move one after another in index order (Gauss-Seidel): camera
   i evaluates its candidates with cameras ``< i`` at their new pans of this
   step and cameras ``> i`` at their current ones.
3. ``hill-climb``: the utility (eq. 1) of a candidate is the sum of 2^u_z
   over the cells the whole network would see with camera i at the
   candidate pan (:func:`ptz3d.alul.log2_utility`, in log2). The camera
   takes the better of left and right; a tie (within ``UTILITY_RTOL``) goes
   left, the first argument of the paper's ``max(Utility(leftpan),
   Utility(rightpan))``. It always moves: Algorithm 1 has no "stay" in it.
4. ``s-alul``: the printed test reads "if ALUL(p) < ALUL_max (proposed pan
   violates ...)"; the comment says what is meant: a proposed pan violates
   the constraint when it *makes* the network's Max-ALUL exceed the
   threshold (strictly; equal is allowed). Then the opposite pan is tried
   against the same test, and if it violates too the camera keeps its pan.
   When the network is already above the threshold (a start above it, or a
   threshold below what the occluded regions impose), "makes it exceed" is
   read as "raises it further": a move is accepted when its Max-ALUL is no
   higher than max(threshold, the current Max-ALUL). Reading it as "lands
   above the threshold" instead would freeze every camera for good in that
   case, and the paper's Table III (camera A alone: threshold 5 behaves like
   hill-climb) shows its cameras still moved. From a start within the
   threshold, every step at which some camera moved ends with Max-ALUL <=
   threshold, and with a threshold above every reachable Max-ALUL it is
   ``hill-climb`` exactly.
5. ``static``: the cameras keep their start pans (for :func:`best_static`'s
   configurations, the paper's Table II).

Acquisition metrics (:func:`acquisition_metrics`), per target: it *enters*
the visible ROI at the first step it stands on a visible ROI cell, and is
*acquired* at the first step it stands on a cell seen at that step (always
at or after entering). Time to acquire = acquired - entered, averaged over
the acquired targets; targets that entered but were never seen, and those
that never entered, are counted apart. Tracking: the mean length, pooled
over every target, of the runs of consecutive steps at which a target is
seen (all of them start at or after its acquisition); a run cut by the end
of the simulation counts as long as it got. Targets outside the ROI are not
monitored: they are never seen there.

The paper's thresholds (5, 10, 15) and Table I Max-ALULs are most likely in
its 5 m cells; here Max-ALUL and thresholds are in metres (divide by
``interval`` for cells).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Literal, NamedTuple, Sequence

import numpy as np

from ptz3d.alul import UnmonitoredTime, uncovered_regions
from ptz3d.camera import PTZCamera
from ptz3d.coverage import covered_by_camera
from ptz3d.budget import human, memory_budget
from ptz3d.errors import BudgetError

if TYPE_CHECKING:
    from ptz3d.control.base import Problem

Algorithm = Literal["hill-climb", "s-alul", "static", "patrol"]
Objective = Literal["tva", "max-alul"]
ALGORITHMS: tuple[str, ...] = ("hill-climb", "s-alul", "static", "patrol")
OBJECTIVES: tuple[str, ...] = ("tva", "max-alul")

# Defaults and tolerances of this module (beside their only user).
PAN_STEP_DEG = 10.0          # the incremental pan of Algorithm 1, degrees
EXHAUSTIVE_LIMIT = 200_000   # best_static searches every combination up to this many
GREEDY_SWEEPS = 5            # coordinate-descent sweeps of best_static's greedy search
UTILITY_RTOL = 1e-12         # relative tie band of two log2 utilities (float summation order)
ALUL_RTOL = 1e-12            # relative tie band of two Max-ALULs in best_static
BATCH_RASTERS = 64           # rasters labelled together by _RoiBox.max_alul
BATCH_COMBOS = 4096          # combinations evaluated together by best_static


class PanMasks(NamedTuple):
    """What every camera sees at every discrete pan, over the ROI.

    pans : (n_pans,) float
        The pan angles ``2 pi k / n_pans``, radians.
    masks : (n_cam, n_pans, n_roi) bool
        ``masks[i, k]``: ROI cells camera i sees at pan k.
    roi_cells : (n_roi,) int64
        Sample number (``grid.index``) of each ROI cell, increasing (row-major).
    roi : (ny, nx) bool
        The ROI's ground cells as a raster of the grid; ``roi.sum() == n_roi``.
    interval : float
        Cell side, metres (the ALUL's unit).
    n_samples : int
        Samples of the grid (the range of the sample numbers of targets).
    """

    pans: np.ndarray
    masks: np.ndarray
    roi_cells: np.ndarray
    roi: np.ndarray
    interval: float
    n_samples: int

    @property
    def n_pans(self) -> int:
        return len(self.pans)

    @property
    def pan_step(self) -> float:
        """The incremental pan, radians."""
        return 2.0 * math.pi / len(self.pans)


def _n_pans(pan_step_deg: float) -> int:
    n = 360.0 / pan_step_deg if pan_step_deg > 0 else float("nan")
    if not (n >= 1 and abs(n - round(n)) < 1e-9):
        raise ValueError(f"pan_step_deg must divide 360 degrees (got {pan_step_deg})")
    return int(round(n))


def pan_masks(problem: Problem, cameras: Sequence[PTZCamera], roi: np.ndarray | None = None,
              pan_step_deg: float = PAN_STEP_DEG) -> PanMasks:
    """Precompute every camera's seen-mask over the ROI at every discrete pan.

    Parameters
    ----------
    problem : Problem
        Grid, line of sight and rho_min (the coverage model of DESIGN.md section 3).
    cameras : sequence of PTZCamera
        Positions, tilts and zooms; their pans are replaced by the discrete ones.
    roi : (ny, nx) bool, optional
        Region of interest on the grid; non-ground cells in it are dropped.
        Default: every ground cell.
    pan_step_deg : float
        Pan increment, degrees; must divide 360.
    """
    grid = problem.grid
    n_pans = _n_pans(pan_step_deg)
    roi = grid.ground.copy() if roi is None else np.asarray(roi, dtype=bool)
    if roi.shape != grid.shape:
        raise ValueError(f"roi must be a (ny, nx) = {grid.shape} bool raster of the grid, got shape {roi.shape}")
    roi = roi & grid.ground
    if not roi.any():
        raise ValueError("roi holds no ground cell")
    roi_cells = grid.index[roi]
    need = len(cameras) * n_pans * len(roi_cells)
    if need > memory_budget():
        raise BudgetError(f"pan masks: {len(cameras)} cameras x {n_pans} pans x {len(roi_cells)} ROI cells need "
                          f"{need / 2**30:.1f} GiB, over the {human(memory_budget())} budget; "
                          f"use fewer cameras, a larger pan step, a smaller ROI or a coarser interval, or raise --max-memory")
    lookup = np.full(grid.n_samples, -1, dtype=np.int64)
    lookup[roi_cells] = np.arange(len(roi_cells))
    pans = 2.0 * np.pi * np.arange(n_pans) / n_pans
    masks = np.zeros((len(cameras), n_pans, len(roi_cells)), dtype=bool)
    for i, cam in enumerate(cameras):
        vis = problem.visibility
        for k, pan in enumerate(pans):
            pos = lookup[covered_by_camera(cam.with_ptz(pan=float(pan)), grid, vis, problem.rho_min)]
            masks[i, k, pos[pos >= 0]] = True
    return PanMasks(pans, masks, roi_cells, roi, float(grid.interval), int(grid.n_samples))


def pan_indices(pm: PanMasks, cameras: Sequence[PTZCamera]) -> np.ndarray:
    """(n_cam,) int: the discrete pan nearest each camera's own pan (a start for :func:`simulate`)."""
    k = np.rint(np.array([c.pan for c in cameras], dtype=float) / pm.pan_step).astype(np.int64)
    return k % pm.n_pans


def visible_cells(pm: PanMasks) -> np.ndarray:
    """(n_roi,) bool: ROI cells some camera sees at some pan (the rest are occluded)."""
    return pm.masks.any(axis=(0, 1))



# --------------------------------------------------------------------------
# Max-ALUL of many rasters at once
# --------------------------------------------------------------------------

class _RoiBox:
    """The ROI's bounding box and where each ROI cell falls in it (flattened)."""

    def __init__(self, pm: PanMasks):
        if pm.roi.sum() != len(pm.roi_cells):
            raise ValueError(f"pm.roi has {int(pm.roi.sum())} cells but pm.roi_cells {len(pm.roi_cells)}")
        rows, cols = np.nonzero(pm.roi)
        r0, c0 = rows.min(), cols.min()
        self.shape = (int(rows.max() - r0 + 1), int(cols.max() - c0 + 1))
        self.flat = (rows - r0) * self.shape[1] + (cols - c0)
        self.cell = pm.interval

    def max_alul(self, seen: np.ndarray) -> np.ndarray:
        """(k,) Max-ALUL, metres, of the ROI minus each row of ``seen`` (k, n_roi) bool."""
        seen = np.atleast_2d(seen)
        out = np.empty(len(seen))
        for s in range(0, len(seen), BATCH_RASTERS):
            out[s:s + BATCH_RASTERS] = self._batch(seen[s:s + BATCH_RASTERS])
        return out

    def _batch(self, seen: np.ndarray) -> np.ndarray:
        # The rasters side by side, one False column apart: 4-connected regions never
        # cross a gap, and a gap reads like the zero padding of uncovered_regions, so
        # every region has the area, perimeter and ALUL it has alone.
        k, (h, w) = len(seen), self.shape
        tiles = np.zeros((k, h * w), dtype=bool)
        tiles[:, self.flat] = ~seen
        strip = np.zeros((h, k, w + 1), dtype=bool)
        strip[:, :, :w] = tiles.reshape(k, h, w).transpose(1, 0, 2)
        regions = uncovered_regions(strip.reshape(h, k * (w + 1)), self.cell)
        out = np.zeros(k)
        lab = regions.labels
        inside = lab > 0
        tile = np.broadcast_to(np.arange(k * (w + 1)) // (w + 1), lab.shape)
        tile_of = np.zeros(len(regions.alul), dtype=np.int64)
        tile_of[lab[inside] - 1] = tile[inside]
        np.maximum.at(out, tile_of, regions.alul)
        return out


def max_alul_of(pm: PanMasks, seen: np.ndarray) -> np.ndarray:
    """(k,) Max-ALUL, metres, of the ROI's uncovered cells for each row of ``seen`` (k, n_roi) bool."""
    return _RoiBox(pm).max_alul(seen)


# --------------------------------------------------------------------------
# acquisition metrics
# --------------------------------------------------------------------------

class Acquisition(NamedTuple):
    """How the targets were acquired and tracked (see the module header).

    entered : (n_t,) int
        First step on a visible ROI cell, -1 if never.
    acquired : (n_t,) int
        First step seen, -1 if never.
    run_lengths : (n_runs,) int
        Lengths of the runs of consecutive seen steps, every target pooled.
    """

    entered: np.ndarray
    acquired: np.ndarray
    run_lengths: np.ndarray

    @property
    def time_to_acquire(self) -> np.ndarray:
        """(n_acquired,) int: acquired - entered of each acquired target."""
        ok = self.acquired >= 0
        return self.acquired[ok] - self.entered[ok]

    @property
    def mean_time_to_acquire(self) -> float:
        """Mean steps from entering the visible ROI to first being seen (NaN when none was acquired)."""
        t = self.time_to_acquire
        return float(t.mean()) if len(t) else float("nan")

    @property
    def mean_tracked(self) -> float:
        """Mean length of the seen runs, steps (NaN when no target was ever seen)."""
        return float(self.run_lengths.mean()) if len(self.run_lengths) else float("nan")

    @property
    def n_acquired(self) -> int:
        return int((self.acquired >= 0).sum())

    @property
    def n_unacquired(self) -> int:
        """Targets that entered the visible ROI but were never seen."""
        return int(((self.entered >= 0) & (self.acquired < 0)).sum())

    @property
    def n_never_visible(self) -> int:
        """Targets that never stood on a visible ROI cell (not counted in the means)."""
        return int((self.entered < 0).sum())

    def to_dict(self) -> dict:
        return {"targets": len(self.entered), "mean_time_to_acquire": self.mean_time_to_acquire,
                "mean_tracked": self.mean_tracked, "acquired": self.n_acquired, "unacquired": self.n_unacquired,
                "never_visible": self.n_never_visible}


def _first(mask: np.ndarray) -> np.ndarray:
    """(n,) first True column of each row of ``mask`` (n, m), -1 for none."""
    return np.where(mask.any(axis=1), np.argmax(mask, axis=1), -1)


def acquisition_metrics(in_visible: np.ndarray, seen: np.ndarray) -> Acquisition:
    """Acquisition and tracking of targets from where they stood.

    Parameters
    ----------
    in_visible : (n_t, steps) bool
        The target stands on a visible ROI cell at the step.
    seen : (n_t, steps) bool
        The target stands on a cell seen at the step (implies ``in_visible``).
    """
    in_visible, seen = np.asarray(in_visible, dtype=bool), np.asarray(seen, dtype=bool)
    if in_visible.shape != seen.shape or in_visible.ndim != 2:
        raise ValueError(f"in_visible and seen must be (n_t, steps) arrays of one shape, "
                         f"got {in_visible.shape} and {seen.shape}")
    if (seen & ~in_visible).any():
        raise ValueError("a target is seen on a cell that is not in the visible ROI")
    d = np.diff(np.pad(seen.astype(np.int8), ((0, 0), (1, 1))), axis=1)
    starts, ends = np.nonzero(d == 1)[1], np.nonzero(d == -1)[1]   # row-major: pairs line up
    return Acquisition(_first(in_visible), _first(seen), (ends - starts).astype(np.int64))


# --------------------------------------------------------------------------
# the simulation
# --------------------------------------------------------------------------

class SimResult(NamedTuple):
    """One run of :func:`simulate`.

    algorithm : str
    threshold : float or None
        The S-ALUL threshold, metres (``s-alul`` only).
    pans : (steps, n_cam) int64
        Every camera's pan index at each step.
    tva : (steps,) int64
        ROI cells seen at each step.
    max_alul : (steps,) float
        Max-ALUL of each step, metres (the paper's Figures 2-5).
    s_alul : float
        The largest Max-ALUL of the run, metres.
    visible_fraction, occluded_fraction : float
        Fractions of the ROI that some camera sees at some pan, and that none ever does.
    acquisition : Acquisition
        Of the targets (empty arrays when there were none).
    """

    algorithm: str
    threshold: float | None
    pans: np.ndarray
    tva: np.ndarray
    max_alul: np.ndarray
    s_alul: float
    visible_fraction: float
    occluded_fraction: float
    acquisition: Acquisition

    def summary(self) -> dict:
        """JSON-ready totals: mean TVA (cells), S-ALUL, fractions, and the acquisition numbers."""
        return {"algorithm": self.algorithm, "threshold": self.threshold, "steps": len(self.tva),
                "mean_tva": float(self.tva.mean()), "mean_max_alul": float(self.max_alul.mean()),
                "s_alul": self.s_alul, "visible_fraction": self.visible_fraction,
                "occluded_fraction": self.occluded_fraction} | self.acquisition.to_dict()


def _better_left(ul: float, ur: float) -> bool:
    """Left wins ties (within UTILITY_RTOL of the larger magnitude)."""
    if ul == ur:
        return True
    return ul >= ur - UTILITY_RTOL * max(1.0, abs(ul), abs(ur))


def simulate(pm: PanMasks, start_pans: np.ndarray, steps: int, algorithm: Algorithm = "hill-climb",
             threshold: float | None = None, targets: np.ndarray | None = None,
             tour: np.ndarray | None = None) -> SimResult:
    """Run Algorithm 1 (or hold the pans) for ``steps`` steps and measure the run.

    Parameters
    ----------
    pm : PanMasks
        From :func:`pan_masks`.
    start_pans : (n_cam,) int
        Pan index of each camera at step 0 (e.g. :func:`pan_indices` or :func:`best_static`).
    steps : int
        Steps simulated, step 0 included.
    algorithm : {"hill-climb", "s-alul", "static"}
        See the module header.
    threshold : float, optional
        The S-ALUL threshold, metres; required by ``s-alul``.
    targets : (n_t, >= steps) int, optional
        Sample number of each target's cell at each step (:func:`ptz3d.sim.targets.random_trajectories`);
        the first ``steps`` columns are used.
    tour : (cycle, n_cam) int, optional
        ``patrol``'s tour (:func:`ptz3d.sim.pan_tours.plan_pan_tour`): the pans at step t are
        ``tour[t % cycle]``, each at most one pan step from the last; its first row is ``start_pans``.
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; use one of {', '.join(ALGORITHMS)}")
    if algorithm == "s-alul" and (threshold is None or not threshold >= 0):
        raise ValueError(f"s-alul needs a threshold >= 0 metres (got {threshold})")
    if steps < 1:
        raise ValueError(f"steps must be >= 1 (got {steps})")
    n_cam, n_pans, n_roi = pm.masks.shape
    if algorithm == "patrol":
        tour = np.asarray(tour if tour is not None else np.zeros((0, n_cam)), dtype=np.int64)
        jump = np.abs((np.roll(tour, -1, axis=0) - tour + n_pans // 2) % n_pans - n_pans // 2) if len(tour) else None
        if tour.ndim != 2 or tour.shape[1] != n_cam or not len(tour) or (jump > 1).any():
            raise ValueError(f"patrol needs a tour of (cycle, {n_cam}) pan indices, one pan step apart at most, cycle closed")
        start_pans = tour[0]
    pans = np.asarray(start_pans, dtype=np.int64).copy()
    if pans.shape != (n_cam,) or (pans < 0).any() or (pans >= n_pans).any():
        raise ValueError(f"start_pans must be {n_cam} pan indices in [0, {n_pans}), got {start_pans!r}")
    box = _RoiBox(pm)
    masks = pm.masks
    counts = masks[np.arange(n_cam), pans].sum(axis=0, dtype=np.int16)   # cameras seeing each cell
    seen_log = np.zeros((steps, n_roi), dtype=bool)
    pan_log = np.zeros((steps, n_cam), dtype=np.int64)
    unseen = UnmonitoredTime(n_roi)
    seen_log[0], pan_log[0] = counts > 0, pans
    unseen.step(seen_log[0])
    for t in range(1, steps):
        if algorithm == "patrol":
            new = tour[t % len(tour)]
            for i in np.flatnonzero(new != pans):
                counts -= masks[i, pans[i]]
                counts += masks[i, new[i]]
            pans = new.copy()
        elif algorithm != "static":
            for i in range(n_cam):
                cur = masks[i, pans[i]]
                others = counts > cur                 # seen by a camera other than i
                left, right = (pans[i] + 1) % n_pans, (pans[i] - 1) % n_pans
                seen_l, seen_r = others | masks[i, left], others | masks[i, right]
                go_left = _better_left(unseen.log2_utility(seen_l), unseen.log2_utility(seen_r))
                new = left if go_left else right
                if algorithm == "s-alul":
                    # A move may not push Max-ALUL above the threshold, nor, when the
                    # network is already above it, any higher than it is now.
                    limit = max(threshold, float(box.max_alul(counts > 0)[0]))
                    if box.max_alul(seen_l if go_left else seen_r)[0] > limit:
                        new, seen_opp = (right, seen_r) if go_left else (left, seen_l)
                        if box.max_alul(seen_opp)[0] > limit:
                            new = pans[i]
                if new != pans[i]:
                    counts -= cur
                    counts += masks[i, new]
                    pans[i] = new
        seen_log[t], pan_log[t] = counts > 0, pans
        unseen.step(seen_log[t])
    series = box.max_alul(seen_log)
    visible = visible_cells(pm)
    acq = _targets_metrics(pm, visible, seen_log, targets, steps)
    return SimResult(algorithm, None if threshold is None else float(threshold), pan_log,
                     seen_log.sum(axis=1).astype(np.int64), series, float(series.max()),
                     float(visible.mean()), float(1.0 - visible.mean()), acq)


def _targets_metrics(pm: PanMasks, visible: np.ndarray, seen_log: np.ndarray, targets: np.ndarray | None,
                     steps: int) -> Acquisition:
    if targets is None:
        empty = np.zeros(0, dtype=np.int64)
        return Acquisition(empty, empty, empty)
    targets = np.asarray(targets, dtype=np.int64)
    if targets.ndim != 2 or targets.shape[1] < steps:
        raise ValueError(f"targets must be (n_targets, >= {steps}) sample numbers, got shape {targets.shape}")
    targets = targets[:, :steps]
    if ((targets < 0) | (targets >= pm.n_samples)).any():
        raise ValueError(f"targets must hold sample numbers in [0, {pm.n_samples})")
    lookup = np.full(pm.n_samples, -1, dtype=np.int64)
    lookup[pm.roi_cells] = np.arange(len(pm.roi_cells))
    pos = lookup[targets]                                         # (n_t, steps) ROI cell, -1 outside
    inside = pos >= 0
    safe = np.maximum(pos, 0)
    in_visible = inside & visible[safe]
    seen = inside & seen_log[np.arange(steps)[None, :], safe]
    return acquisition_metrics(in_visible, seen)


# --------------------------------------------------------------------------
# static configurations
# --------------------------------------------------------------------------

class StaticChoice(NamedTuple):
    """The pans :func:`best_static` chose.

    pans : (n_cam,) int64
        Pan index of every camera.
    tva : int
        ROI cells seen.
    max_alul : float
        Max-ALUL, metres.
    search : str
        ``"exhaustive"`` or ``"greedy"``.
    evaluations : int
        Configurations evaluated.
    """

    pans: np.ndarray
    tva: int
    max_alul: float
    search: str
    evaluations: int


def _union(pm: PanMasks, combos: np.ndarray) -> np.ndarray:
    """(k, n_roi) bool: what each configuration (row of pan indices, (k, n_cam)) sees."""
    seen = pm.masks[0, combos[:, 0]].copy()
    for i in range(1, combos.shape[1]):
        seen |= pm.masks[i, combos[:, i]]
    return seen


def _scores(pm: PanMasks, box: _RoiBox, combos: np.ndarray, objective: str) -> tuple[np.ndarray, np.ndarray]:
    """(tva, max_alul) of each configuration; max_alul is NaN for the "tva" objective (not needed)."""
    seen = _union(pm, combos)
    tva = seen.sum(axis=1)
    alul = box.max_alul(seen) if objective == "max-alul" else np.full(len(combos), np.nan)
    return tva, alul


def _best(tva: np.ndarray, alul: np.ndarray, objective: str) -> int:
    """Index of the best configuration: most TVA, or least Max-ALUL then most TVA; the first on ties."""
    if objective == "tva":
        return int(np.argmax(tva))
    low = alul.min()
    near = alul <= low + ALUL_RTOL * max(1.0, abs(low))
    return int(np.argmax(np.where(near, tva, -1)))


def _improves(tva: float, alul: float, best_tva: float, best_alul: float, objective: str) -> bool:
    if objective == "tva":
        return tva > best_tva
    tol = ALUL_RTOL * max(1.0, abs(best_alul))
    return alul < best_alul - tol or (alul <= best_alul + tol and tva > best_tva)


def best_static(pm: PanMasks, objective: Objective = "tva", limit: int = EXHAUSTIVE_LIMIT,
                start: np.ndarray | None = None, sweeps: int = GREEDY_SWEEPS) -> StaticChoice:
    """The fixed pans that maximise TVA or minimise Max-ALUL.

    Exhaustive over every combination of pans (in ``itertools.product`` order)
    when there are at most ``limit``; otherwise greedy coordinate descent:
    from ``start`` (default: each camera's best pan on its own), each sweep
    tries every pan of each camera in turn with the others held, and takes a
    strictly better one, until a sweep changes nothing or ``sweeps`` sweeps.
    Ties go to the first combination met; under ``"max-alul"`` an equal
    Max-ALUL is broken by the larger TVA. Exhaustive ``"max-alul"`` costs
    roughly 0.2 ms per combination (one ALUL each).

    Parameters
    ----------
    pm : PanMasks
    objective : {"tva", "max-alul"}
    limit : int
        Largest number of combinations searched exhaustively.
    start : (n_cam,) int, optional
        Start of the greedy search.
    sweeps : int
        Most sweeps of the greedy search.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; use one of {', '.join(OBJECTIVES)}")
    n_cam, n_pans, _ = pm.masks.shape
    box = _RoiBox(pm)
    total = n_pans ** n_cam
    if total <= limit:
        best = (None, -1, math.inf)
        for s in range(0, total, BATCH_COMBOS):
            combos = np.stack(np.unravel_index(np.arange(s, min(s + BATCH_COMBOS, total)), (n_pans,) * n_cam), axis=1)
            tva, alul = _scores(pm, box, combos, objective)
            j = _best(tva, alul, objective)
            if best[0] is None or _improves(tva[j], alul[j], best[1], best[2], objective):
                best = (combos[j], int(tva[j]), float(alul[j]))
        pans, tva_b, alul_b = best
        return StaticChoice(pans.astype(np.int64), tva_b, _final_alul(pm, box, pans), "exhaustive", total)
    if start is None:
        pans = np.zeros(n_cam, dtype=np.int64)
        for i in range(n_cam):
            seen = pm.masks[i]
            tva = seen.sum(axis=1)
            alul = box.max_alul(seen) if objective == "max-alul" else np.full(n_pans, np.nan)
            pans[i] = _best(tva, alul, objective)
        evaluations = n_cam * n_pans
    else:
        pans = np.asarray(start, dtype=np.int64).copy()
        if pans.shape != (n_cam,) or (pans < 0).any() or (pans >= n_pans).any():
            raise ValueError(f"start must be {n_cam} pan indices in [0, {n_pans}), got {start!r}")
        evaluations = 0
    tva0, alul0 = _scores(pm, box, pans[None], objective)
    cur = (int(tva0[0]), float(alul0[0]))
    evaluations += 1
    for _ in range(sweeps):
        changed = False
        for i in range(n_cam):
            combos = np.repeat(pans[None], n_pans, axis=0)
            combos[:, i] = np.arange(n_pans)
            tva, alul = _scores(pm, box, combos, objective)
            evaluations += n_pans
            j = _best(tva, alul, objective)
            if _improves(tva[j], alul[j], cur[0], cur[1], objective):
                pans, cur, changed = combos[j].copy(), (int(tva[j]), float(alul[j])), True
        if not changed:
            break
    return StaticChoice(pans, cur[0], _final_alul(pm, box, pans), "greedy", evaluations)


def _final_alul(pm: PanMasks, box: _RoiBox, pans: np.ndarray) -> float:
    return float(box.max_alul(_union(pm, np.asarray(pans)[None]))[0])


# --------------------------------------------------------------------------
# benchmark
# --------------------------------------------------------------------------

def run_benchmark(problem: Problem, cameras: Sequence[PTZCamera], roi: np.ndarray | None = None, steps: int = 1000,
                  n_targets: int = 100, pan_step_deg: float = PAN_STEP_DEG, seed: int = 0) -> dict:
    """Time the precompute and a ``hill-climb`` run (with targets and the Max-ALUL series).

    Returns
    -------
    dict
        ``precompute_ms`` (:func:`pan_masks`), ``targets_ms`` (the trajectories),
        ``run_ms`` and ``ms_per_step`` (:func:`simulate`), and the sizes:
        ``steps``, ``n_cameras``, ``n_pans``, ``n_roi``, ``n_targets``.
    """
    from ptz3d.sim.targets import random_trajectories

    t0 = time.perf_counter()
    pm = pan_masks(problem, cameras, roi, pan_step_deg)
    t1 = time.perf_counter()
    targets = random_trajectories(problem.grid, n_targets, steps, pm.roi, seed=seed)
    t2 = time.perf_counter()
    simulate(pm, pan_indices(pm, cameras), steps, "hill-climb", targets=targets)
    t3 = time.perf_counter()
    return {"precompute_ms": 1e3 * (t1 - t0), "targets_ms": 1e3 * (t2 - t1), "run_ms": 1e3 * (t3 - t2),
            "ms_per_step": 1e3 * (t3 - t2) / steps, "steps": steps, "n_cameras": len(cameras),
            "n_pans": pm.n_pans, "n_roi": len(pm.roi_cells), "n_targets": n_targets}
