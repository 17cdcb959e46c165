"""Each camera's candidate grid, built when a search first asks for it and kept within a byte budget.

``local-search`` re-aims a camera at the best of its candidate poses (the grid
of :mod:`ptz3d.control.candidates`) given where the others look. It needs one
camera's candidates at a time, so they are never built as one incidence of
every camera x every pose: :class:`CandidateStore` builds a camera's grid from
its own footprint windows when it is first asked for (all its poses in one
array pass, :func:`~ptz3d.control.candidates.camera_candidates`) and keeps it
as :class:`CameraCandidates`: the camera's *domain* (every sample any of its
candidates covers, sorted) and each candidate's samples as 2- or 4-byte
positions in that domain. Past the byte budget the least recently used
cameras' grids are dropped and built again when asked for (the line of sight
they need stays cached in the site).

A gain over every candidate of a camera is then one gather of the samples'
values over its domain and one ``bincount``, summed in the same order as a
sparse row product over the candidates' samples would be.
"""

from __future__ import annotations

import collections
import dataclasses
import heapq

import numpy as np

from ptz3d import kernels
from ptz3d.budget import RAISE, human, memory_budget
from ptz3d.camera import footprint_polygon
from ptz3d.control.base import Problem
from ptz3d.control.candidates import CandidateOptions, camera_candidates, candidate_poses, pose_rows
from ptz3d.errors import BudgetError
from ptz3d.site import estimate_bytes

# Bytes per (candidate, sample) pair that a local position costs beside its share of the domain.
STORE_BYTES_PER_NONZERO = 4


@dataclasses.dataclass(frozen=True, eq=False)
class CameraCandidates:
    """One camera's candidate poses and the samples each covers.

    Attributes
    ----------
    poses : (k, 3) float
        ``(pan, tilt, zoom)`` of each candidate, radians for the angles.
    domain : (U,) int64
        Every sample a candidate covers, sorted.
    indptr : (k + 1,) int64
        Candidate ``c`` covers ``domain[local[indptr[c]:indptr[c + 1]]]``.
    local : (nnz,) uint16 or uint32
        Positions in ``domain``, increasing within each candidate.
    tried : int
        Poses of the grid before empty and duplicate ones were dropped.
    """

    poses: np.ndarray
    domain: np.ndarray
    indptr: np.ndarray
    local: np.ndarray
    tried: int

    @classmethod
    def from_rows(cls, poses: np.ndarray, rows: list[np.ndarray], tried: int) -> "CameraCandidates":
        """From each candidate's sorted sample numbers."""
        lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
        indptr = np.concatenate([[0], np.cumsum(lengths)])
        flat = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        if not len(flat):
            return cls(np.asarray(poses, dtype=float), flat, indptr, np.zeros(0, np.uint16), tried)
        # The union by marks over the span of sample numbers (a camera's samples lie in a
        # few rows of the grid): linear, where a sort would not be.
        lo = int(flat.min())
        mark = np.zeros(int(flat.max()) - lo + 1, dtype=bool)
        mark[flat - lo] = True
        domain = np.flatnonzero(mark) + lo
        dtype = np.uint16 if len(domain) <= np.iinfo(np.uint16).max + 1 else np.uint32
        position = (np.cumsum(mark) - 1).astype(dtype)
        return cls(np.asarray(poses, dtype=float), domain, indptr, position[flat - lo], tried)

    def __len__(self) -> int:
        return len(self.poses)

    @property
    def nbytes(self) -> int:
        return self.poses.nbytes + self.domain.nbytes + self.indptr.nbytes + self.local.nbytes

    def footprint(self, c: int) -> np.ndarray:
        """(m,) int64, the sorted samples candidate ``c`` covers."""
        return self.domain[self.local[self.indptr[c]:self.indptr[c + 1]]]

    def row_gains(self, value: np.ndarray) -> np.ndarray:
        """(k,) each candidate's sum of ``value`` ((U,), one number per domain sample) over its samples.

        A ``bincount`` over the rows: each row summed in sample order, the same
        bits as the sparse rows of :func:`ptz3d.control.candidates.build_candidates` give.
        """
        return kernels.row_sums(self.indptr, self.local, value)

    def reach(self, xy: np.ndarray, points: np.ndarray) -> float:
        """Horizontal distance from ``xy`` to the farthest sample of the domain, metres (0 when empty)."""
        if not len(self.domain):
            return 0.0
        p = points[self.domain]
        return float(np.sqrt(np.max((p[:, 0] - xy[0]) ** 2 + (p[:, 1] - xy[1]) ** 2)))


class CandidateStore:
    """The candidate grid of every camera of a problem, each built on first use (see the module header).

    Parameters
    ----------
    problem : Problem
    options : CandidateOptions
        The grid: ``pan_step_deg``, ``tilt_values_deg``, ``zooms``.
    budget_bytes : int
        Most bytes the kept grids hold together; the least recently used go first
        (one camera's grid is always kept, however large).
    held : (n,) bool, optional
        Cameras that keep their pose: their one candidate is where they point now.

    Attributes
    ----------
    sizes : (n,) int
        Candidates per camera, -1 until the camera's grid is first built.
    reach : (n,) float
        Horizontal distance from each camera to the farthest sample of its
        candidates, metres, a hair out (NaN until built).
    builds : int
        Grids built so far, rebuilds after an eviction included.
    """

    def __init__(self, problem: Problem, options: CandidateOptions, budget_bytes: int, held: np.ndarray | None = None):
        self.problem, self.options, self.budget_bytes = problem, options, int(budget_bytes)
        n = len(problem.cameras)
        self.held = np.zeros(n, dtype=bool) if held is None else np.asarray(held, dtype=bool)
        self.sizes = np.full(n, -1, dtype=np.int64)
        self.reach = np.full(n, np.nan)
        self.tried = np.zeros(n, dtype=np.int64)
        self.nonzeros = np.zeros(n, dtype=np.int64)
        self.builds = 0
        self.bytes = 0
        self.peak_bytes = 0
        self._kept: collections.OrderedDict[int, CameraCandidates] = collections.OrderedDict()

    def __len__(self) -> int:
        return len(self.sizes)

    def __getitem__(self, i: int) -> CameraCandidates:
        found = self._kept.get(i)
        if found is not None:
            self._kept.move_to_end(i)
            return found
        cam = self.problem.cameras[i]
        o = self.options
        if self.held[i]:
            here = np.array([[cam.pan, cam.tilt, cam.zoom]])
            found = CameraCandidates.from_rows(here, pose_rows(self.problem, cam, here), 1)
        else:
            found = CameraCandidates.from_rows(*camera_candidates(self.problem, cam, o.pan_step_deg,
                                                                  o.tilt_values_deg, o.zooms))
        self.builds += 1
        if self.sizes[i] < 0:
            self.sizes[i], self.tried[i], self.nonzeros[i] = len(found), found.tried, len(found.local)
            # A hair out, as the range tests are inclusive.
            self.reach[i] = found.reach(cam.position, self.problem.grid.points) * (1.0 + 1e-9)
        self._kept[i] = found
        self.bytes += found.nbytes
        while self.bytes > self.budget_bytes and len(self._kept) > 1:
            _, dropped = self._kept.popitem(last=False)
            self.bytes -= dropped.nbytes
        self.peak_bytes = max(self.peak_bytes, self.bytes)
        return found

    def build_all(self) -> None:
        """Build every camera's grid once (what a greedy start needs to begin)."""
        for i in range(len(self)):
            if self.sizes[i] < 0:
                self[i]

    def cameras(self, cameras: tuple, chosen: np.ndarray) -> tuple:
        """The cameras posed at the chosen candidates (one candidate number per camera, its own numbering)."""
        return tuple(cam.with_ptz(*self[i].poses[c]) for i, (cam, c) in enumerate(zip(cameras, np.asarray(chosen))))


def store_greedy(store: CandidateStore, weights: np.ndarray, overlap_weight: float) -> np.ndarray:
    """Greedy over the store: each step the camera whose best candidate adds the most; (n,) its candidate numbers.

    The gain of a candidate given the cameras assigned so far is the weight of
    the samples it newly covers minus ``lambda`` times the weight of those it
    covers again (the rule of :func:`ptz3d.control.milp.greedy_select`). A
    gain only falls as cameras are added, so a camera's best gain computed
    earlier bounds its current one: the lazy evaluation recomputes only the
    camera at the top of the queue. Ties go to the lower camera, then the
    lower candidate, as in ``greedy_select``.
    """
    n = len(store)
    counts = np.zeros(store.problem.grid.n_samples, dtype=np.int32)
    chosen = np.full(n, -1, dtype=np.int64)

    def best(i: int) -> tuple[float, int]:
        cc = store[i]
        w = weights[cc.domain]
        g = cc.row_gains(np.where(counts[cc.domain] == 0, w, -overlap_weight * w))
        k = int(np.argmax(g))
        return float(g[k]), k

    heap = []
    for i in range(n):
        g, k = best(i)
        heap.append((-g, i, 0, k))
    heapq.heapify(heap)
    step = 0
    while heap:
        neg, i, at, k = heapq.heappop(heap)
        if at < step:
            g, k = best(i)
            heapq.heappush(heap, (-g, i, step, k))   # stale: refresh and look again
            continue
        chosen[i] = k
        counts[store[i].footprint(k)] += 1
        step += 1
    return chosen


def grid_bytes_estimate(cam, options: CandidateOptions, interval: float, ground_z: float, rho_min: float) -> int:
    """Bytes of one camera's grid in the store, from its footprints on flat ground (occlusion only removes samples)."""
    poses = candidate_poses(cam, options.pan_step_deg, options.tilt_values_deg, options.zooms)
    area = sum(footprint_polygon(cam.with_ptz(*pose), rho_min, ground_z, arc_segments=64).area for pose in poses)
    return int(area / (interval * interval) * STORE_BYTES_PER_NONZERO) + 64 * len(poses)


def store_estimate(problem: Problem, options: CandidateOptions) -> tuple[int, int]:
    """``(all, largest)``: bytes of every camera's grid in the store, and of the largest one.

    Cameras alike (intrinsics, ranges, height above the ground under them to
    the metre) are estimated once.
    """
    grid = problem.grid
    if not problem.cameras:
        return 0, 0
    r, c = grid.cell_under(np.array([cam.position[:2] for cam in problem.cameras]))
    ground = grid.height[r, c]
    cache: dict[tuple, int] = {}
    total = largest = 0
    for cam, z in zip(problem.cameras, ground.tolist()):
        key = (cam.hfov, cam.resolution, cam.zoom_range, cam.tilt_range, round(cam.position[2] - z))
        if key not in cache:
            base = cam.with_ptz(zoom=float(np.clip(1.0, *cam.zoom_range)))
            probe = dataclasses.replace(base, position=(0.0, 0.0, float(key[-1])))
            cache[key] = grid_bytes_estimate(probe, options, grid.interval, 0.0, problem.rho_min)
        total += cache[key]
        largest = max(largest, cache[key])
    return total, largest


def store_budget(problem: Problem, options: CandidateOptions, budget_bytes: int | None = None) -> int:
    """Bytes the store may keep: half of what the budget leaves beside the site (the rest is the search's).

    Raises
    ------
    BudgetError
        Before anything is built, when even the largest camera's grid does not fit beside the site.
    """
    budget = memory_budget() if budget_bytes is None else budget_bytes
    site = problem.site
    faces = len(site.mesh.faces) if site.mesh is not None else 0
    free = (budget - estimate_bytes(site.scene, faces, problem.rho_min)) // 2
    need, largest = store_estimate(problem, options)
    if largest > free:
        raise BudgetError(f"local-search: one camera's candidate grid needs about {human(largest)}, and "
                          f"{human(max(free, 0))} is left beside the site in the {human(budget)} budget; use a "
                          f"coarser candidate grid (pan_step_deg, tilt_values_deg, zooms), a coarser interval, {RAISE}")
    return int(free)
