"""The discretised (pan, tilt, zoom) candidates of the ``milp`` and ``greedy`` controllers.

Each camera may take one of a grid of poses: pan every ``pan_step_deg``
degrees, tilt from ``tilt_values_deg`` (those inside the camera's
``tilt_range``) and zoom from ``zooms`` (those inside its ``zoom_range``). The
samples every pose covers come from the one coverage function,
:func:`ptz3d.coverage.covered_by_camera`, and form a sparse incidence matrix
``A`` (candidates x samples), ``A[c, j] = 1`` when candidate ``c`` covers
sample ``j``.

Two reductions keep the optimisation small; both are exact (lossless) for
every objective that depends on a configuration only through how many chosen
candidates cover each sample, which is the case of the MILP and greedy
objective (weighted coverage minus weighted excess coverage):

* candidates that cover nothing are dropped (a camera with nothing left keeps
  its starting pose as its one candidate), and of two candidates of one
  camera with the same covered set only the first is kept;
* samples that the same set of candidates covers are merged into one *sample
  class* whose weight is the sum of theirs (every configuration covers all of
  a class's samples the same number of times); samples that no candidate
  covers, or that weigh nothing, are dropped.

Identical rows are found by hashing each row's column set with two
independent 64-bit random sums, then checked exactly against the first row of
their group; a row that fails the check (a hash collision, odds about 2^-128)
stays a class of its own, so the result is exact whatever the hashes do.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ptz3d.camera import PTZCamera
from ptz3d.control.base import CommonOptions, Problem
from ptz3d.coverage import PoseArrays, covered_poses
from ptz3d.budget import human, memory_budget
from ptz3d.errors import BudgetError

# Defaults of the candidate grid (DESIGN.md section 5: 24 pans x 9 tilts = 216 per camera).
PAN_STEP_DEG = 15.0
TILT_VALUES_DEG = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0)
ZOOMS = (1.0,)
# The CSR incidence keeps an int64 column and a float64 value per (pose, sample)
# pair, and the merge of identical columns about as much again.
CANDIDATE_BYTES_PER_NONZERO = 32
# Angles (radians) within this of a range's end count as inside it (degree-to-radian rounding).
ANGLE_TOL = 1e-12
# Fixed seed of the row hashes, so that the reductions are deterministic.
HASH_SEED = 0x5EED


@dataclasses.dataclass(frozen=True)
class CandidateOptions(CommonOptions):
    """Options of the candidate grid, shared by ``milp`` and ``greedy``.

    pan_step_deg : float
        Pan spacing, degrees; pans ``0, step, 2 step, ...`` below 360 (default 15: 24 pans).
    tilt_values_deg : tuple of float
        Tilts to try, degrees below the horizon (default 10, 20, ..., 90); tilts
        outside a camera's ``tilt_range`` are skipped for that camera.
    zooms : tuple of float
        Zoom factors to try (default ``(1.0,)``); zooms outside a camera's
        ``zoom_range`` are skipped for that camera.
    """

    pan_step_deg: float = PAN_STEP_DEG
    tilt_values_deg: tuple[float, ...] = TILT_VALUES_DEG
    zooms: tuple[float, ...] = ZOOMS

    def __post_init__(self) -> None:
        # Lists (from JSON or the CLI) become tuples, so that the options stay hashable.
        object.__setattr__(self, "tilt_values_deg", tuple(float(t) for t in self.tilt_values_deg))
        object.__setattr__(self, "zooms", tuple(float(z) for z in self.zooms))
        if not 0.0 < self.pan_step_deg <= 360.0:
            raise ValueError(f"pan_step_deg must lie in (0, 360], got {self.pan_step_deg}")
        if not self.tilt_values_deg:
            raise ValueError("tilt_values_deg must name at least one tilt, for example (30.0, 60.0, 90.0)")
        if not self.zooms or min(self.zooms) <= 0.0:
            raise ValueError(f"zooms must be positive zoom factors, at least one, got {self.zooms}")


def candidate_poses(cam: PTZCamera, pan_step_deg: float = PAN_STEP_DEG,
                    tilt_values_deg: tuple[float, ...] = TILT_VALUES_DEG,
                    zooms: tuple[float, ...] = ZOOMS) -> np.ndarray:
    """The candidate poses of one camera, in the order zoom, tilt, pan (pan fastest).

    Returns
    -------
    (m, 3) float
        ``(pan, tilt, zoom)`` per pose; pan and tilt in radians. ``m = 0`` when
        no tilt or zoom of the grid is inside the camera's ranges.
    """
    pans = np.radians(np.arange(0.0, 360.0 - 1e-9, pan_step_deg))
    lo, hi = cam.tilt_range
    tilts = np.radians(np.asarray(tilt_values_deg, dtype=float))
    tilts = np.clip(tilts[(tilts >= lo - ANGLE_TOL) & (tilts <= hi + ANGLE_TOL)], lo, hi)
    zs = np.asarray(zooms, dtype=float)
    zs = zs[(zs >= cam.zoom_range[0]) & (zs <= cam.zoom_range[1])]
    z, t, p = np.meshgrid(zs, tilts, pans, indexing="ij")
    return np.column_stack([p.ravel(), t.ravel(), z.ravel()])


@dataclasses.dataclass(frozen=True, eq=False)
class CandidateSet:
    """The candidates of every camera and the samples each covers.

    Attributes
    ----------
    camera : (K,) int64
        Camera number of each candidate, non-decreasing (a camera's candidates are contiguous).
    poses : (K, 3) float
        ``(pan, tilt, zoom)`` of each candidate, radians for the angles.
    incidence : (K, N) scipy.sparse.csr_matrix of float64
        1 where the candidate covers the sample (N = the grid's samples); sorted indices.
    n_poses : int
        Poses tried before dropping empty and duplicate candidates.
    """

    camera: np.ndarray
    poses: np.ndarray
    incidence: sp.csr_matrix
    n_poses: int

    @property
    def n_cameras(self) -> int:
        return int(self.camera[-1]) + 1 if len(self.camera) else 0

    def cameras(self, cameras: tuple[PTZCamera, ...], chosen: np.ndarray) -> tuple[PTZCamera, ...]:
        """The cameras posed at the chosen candidates.

        cameras : the problem's cameras (their positions and intrinsics).
        chosen : (n_cameras,) int, one candidate number per camera.
        """
        return tuple(cam.with_ptz(*self.poses[c]) for cam, c in zip(cameras, np.asarray(chosen)))


def pose_rows(problem: Problem, cam: PTZCamera, poses: np.ndarray) -> list[np.ndarray]:
    """The samples each of one camera's poses covers (``cam.with_ptz(*pose)``), all poses in one array pass."""
    return covered_poses(PoseArrays.of_poses(cam, poses), [cam], np.zeros(len(poses), dtype=np.int64),
                         problem.grid, problem.visibility, problem.rho_min)


def camera_candidates(problem: Problem, cam: PTZCamera, pan_step_deg: float = PAN_STEP_DEG,
                      tilt_values_deg: tuple[float, ...] = TILT_VALUES_DEG,
                      zooms: tuple[float, ...] = ZOOMS) -> tuple[np.ndarray, list[np.ndarray], int]:
    """One camera's candidates: ``(poses, rows, poses tried)``, empty and duplicate poses dropped.

    Of two poses that cover the same samples the first is kept. When no pose
    of the grid covers a sample, the camera keeps its starting pose (with what
    it covers), so that "one candidate per camera" stays feasible.
    """
    cam_poses = candidate_poses(cam, pan_step_deg, tilt_values_deg, zooms)
    rows = pose_rows(problem, cam, cam_poses) if len(cam_poses) else []
    seen: set[bytes] = set()
    keep = []
    for k, r in enumerate(rows):
        if len(r):
            key = r.tobytes()
            if key not in seen:
                seen.add(key)
                keep.append(k)
    if not keep:
        here = np.array([[cam.pan, cam.tilt, cam.zoom]])
        return here, pose_rows(problem, cam, here), len(cam_poses)
    return cam_poses[keep], [rows[k] for k in keep], len(cam_poses)


def build_candidates(problem: Problem, pan_step_deg: float = PAN_STEP_DEG,
                     tilt_values_deg: tuple[float, ...] = TILT_VALUES_DEG,
                     zooms: tuple[float, ...] = ZOOMS) -> CandidateSet:
    """Every camera's candidates (:func:`camera_candidates`) and their covered samples, as one incidence.

    The covered samples of a pose are what
    ``covered_by_camera(cam.with_ptz(*pose), grid, problem.visibility, problem.rho_min)``
    gives, the one coverage model, computed for all of a camera's poses in one pass.
    """
    cams = problem.cameras
    if not cams:
        return CandidateSet(np.zeros(0, np.int64), np.zeros((0, 3)), sp.csr_matrix((0, problem.grid.n_samples)), 0)
    camera, poses, rows = [], [], []
    n_poses = nonzeros = 0
    for i, cam in enumerate(cams):
        cam_poses, cam_rows, tried = camera_candidates(problem, cam, pan_step_deg, tilt_values_deg, zooms)
        n_poses += tried
        camera.append(np.full(len(cam_poses), i, dtype=np.int64))
        poses.append(cam_poses)
        rows.extend(cam_rows)
        nonzeros += sum(len(r) for r in cam_rows)
        if nonzeros * CANDIDATE_BYTES_PER_NONZERO > memory_budget():
            raise BudgetError(f"candidates: the first {i + 1} of {len(cams)} cameras already cover {nonzeros:,} "
                              f"(pose, sample) pairs, over the {human(memory_budget())} budget; "
                              f"use fewer cameras, a coarser interval or candidate grid (pan_step_deg, tilt_values_deg), or raise --max-memory")
    return CandidateSet(np.concatenate(camera), np.concatenate(poses), rows_to_csr(rows, problem.grid.n_samples),
                        n_poses)


def rows_to_csr(rows: list[np.ndarray], n_cols: int) -> sp.csr_matrix:
    """CSR matrix of 1.0 from sorted column-index arrays, one per row."""
    lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    indices = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, np.int64)
    return sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(len(rows), n_cols))


class RowClasses(NamedTuple):
    """Groups of identical rows of a sparse matrix (see :func:`identical_rows`).

    first : (G,) int64
        The first row of each group, increasing.
    label : (n,) int64
        Group of each row, in ``0..G-1``; ``first[label[r]]`` has the same columns as row ``r``.
    """

    first: np.ndarray
    label: np.ndarray


def identical_rows(matrix: sp.csr_matrix, group: np.ndarray | None = None) -> RowClasses:
    """Group the rows of a 0/1 matrix that have the same set of columns.

    Parameters
    ----------
    matrix : (n, m) scipy.sparse.csr_matrix
        Only the sparsity pattern counts (the values are ignored).
    group : (n,) int, optional
        Rows of different groups are never merged (the candidates' cameras).

    Returns
    -------
    RowClasses
        Groups numbered in the order of their first row. Exact: every row's
        columns are compared with its group's first row (see the module header).
    """
    matrix = sp.csr_matrix(matrix)
    matrix.sort_indices()
    n = matrix.shape[0]
    if n == 0:
        return RowClasses(np.zeros(0, np.int64), np.zeros(0, np.int64))
    indptr, indices = matrix.indptr.astype(np.int64), matrix.indices.astype(np.int64)
    nnz = np.diff(indptr)
    rng = np.random.default_rng(HASH_SEED)
    keys = [nnz.astype(np.uint64), np.zeros(n, np.uint64) if group is None else np.asarray(group).astype(np.uint64)]
    for _ in range(2):
        # Sum of a random 64-bit number per column, modulo 2^64 (numpy integer arithmetic wraps).
        r = _column_hashes(rng, matrix.shape[1])
        cum = np.concatenate([np.zeros(1, np.uint64), np.cumsum(r[indices], dtype=np.uint64)])
        keys.append(cum[indptr[1:]] - cum[indptr[:-1]])
    _, first, label = np.unique(np.column_stack(keys), axis=0, return_index=True, return_inverse=True)
    label = label.ravel()
    # Exact check: the k-th column of every row equals the k-th column of its group's first row.
    row_of = np.repeat(np.arange(n), nnz)
    offset = np.arange(len(indices)) - indptr[row_of]
    rep = first[label]
    same = indices == indices[indptr[rep[row_of]] + offset]
    bad = np.bincount(row_of[~same], minlength=n) > 0
    if bad.any():
        label = label.copy()
        label[bad] = len(first) + np.arange(int(bad.sum()))
        first = np.concatenate([first, np.flatnonzero(bad)])
    # Number the groups by their first row, so the result does not depend on the hashes' order.
    order = np.argsort(first, kind="stable")
    renumber = np.empty_like(order)
    renumber[order] = np.arange(len(order))
    return RowClasses(first[order].astype(np.int64), renumber[label].astype(np.int64))


def _column_hashes(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) uint64, one uniform random 64-bit number per column."""
    return rng.integers(0, np.iinfo(np.uint64).max, size=n, dtype=np.uint64, endpoint=True)


class SampleClasses(NamedTuple):
    """Samples merged by the set of candidates that cover them (see :func:`merge_samples`).

    incidence : (K, J) scipy.sparse.csr_matrix of float64
        1 where candidate c covers the samples of class j.
    weights : (J,) float
        Sum of the weights of each class's samples.
    of_sample : (N,) int64
        Class of each sample, -1 for the dropped ones (covered by no candidate, or weight 0).
    """

    incidence: sp.csr_matrix
    weights: np.ndarray
    of_sample: np.ndarray


def merge_samples(incidence: sp.csr_matrix, weights: np.ndarray) -> SampleClasses:
    """Merge samples with identical candidate sets, summing their weights.

    Lossless for any objective of the form ``sum_j w_j g(count_j)`` with
    ``count_j`` the number of chosen candidates covering sample j: all samples
    of a class have the same count in every configuration.

    Parameters
    ----------
    incidence : (K, N) scipy.sparse matrix
        Candidates x samples, 0/1.
    weights : (N,) float
        Weight of each sample.
    """
    weights = np.asarray(weights, dtype=float)
    columns = sp.csr_matrix(incidence.T)           # samples x candidates: a sample's candidate set is a row
    keep = (np.diff(columns.indptr) > 0) & (weights != 0.0)
    kept = np.flatnonzero(keep)
    classes = identical_rows(columns[kept])
    of_sample = np.full(len(weights), -1, dtype=np.int64)
    of_sample[kept] = classes.label
    class_weights = np.bincount(classes.label, weights=weights[kept], minlength=len(classes.first))
    reduced = sp.csr_matrix(incidence)[:, kept[classes.first]]
    reduced.sort_indices()
    return SampleClasses(reduced, class_weights, of_sample)

