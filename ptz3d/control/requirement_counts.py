"""The requirement objective for search: ``F = score - lambda * overlap``, kept up to date move by move.

``score`` is the requirement score (:mod:`ptz3d.requirements`,
:meth:`Problem.requirement_score`): ``sum_r w_r min(share_r / m_r, 1) / sum_r
w_r``; ``overlap`` is the share of ground samples two or more cameras cover
under the coverage model at ``rho_min`` (``evaluate``'s overlap). Coverage is
counted per requirement density, so a camera earns only what its density
really gives: a sample 40 m away counts for a detect zone and not for an
identify zone.

:class:`RequirementCounts` has the interface of local-search's
``CoverageCounts`` (``cover``, ``cover_many``, ``gain``, ``pair_gain``,
``lift``, ``place``, ``objective``, ``coverage``, ``row_gains``,
``candidate_footprint``, ``seen_pedestrians``, ``share_snapshot``), so the
one search runs on either objective. It holds, per density level ``k`` and
sample ``j``, how many cameras reach ``j`` at that density, per pedestrian
requirement and pedestrian how many cameras meet it, and each requirement's
share met. A camera's :class:`Footprint` is its samples with the level each
reaches, and the density it gives each pedestrian.

:func:`level_candidates` is the candidate grid of ``greedy`` with those
levels; :func:`requirement_greedy` is lazy greedy on this objective. The
cap ``min(share / m, 1)`` is concave and a count only grows, so a gain
computed earlier bounds the current one: the lazy evaluation is exact.
"""

from __future__ import annotations

import heapq
from typing import NamedTuple, Sequence

import numpy as np
import scipy.sparse as sp

from ptz3d.budget import human, memory_budget
from ptz3d.camera import PTZCamera, look_at
from ptz3d.control.base import Problem
from ptz3d.control.candidates import (
    CANDIDATE_BYTES_PER_NONZERO, CandidateOptions, CandidateSet, candidate_poses, identical_rows,
)
from ptz3d.coverage import Coverage
from ptz3d.errors import BudgetError
from ptz3d.requirements import meets


# Bytes a layer of requirements takes per grid sample: owner (int32), weights and open (float64).
LAYER_BYTES_PER_SAMPLE = 20


class Footprint(NamedTuple):
    """What one camera pose gives the requirements.

    indices : (k,) int64
        Sorted sample numbers covered at the lowest density level.
    level : (k,) int8
        How many of the levels (increasing) each reaches, at least 1.
    pedestrians : (n_ped,) float
        The density it gives each pedestrian's box, px/m (0: none).
    by_level : tuple of (k_l,) int64
        Per level, the samples that reach it (:meth:`make` splits them once;
        the counts and gains read them many times).
    """

    indices: np.ndarray
    level: np.ndarray
    pedestrians: np.ndarray
    by_level: tuple[np.ndarray, ...] = ()

    @classmethod
    def make(cls, indices: np.ndarray, level: np.ndarray, pedestrians: np.ndarray, n_levels: int) -> "Footprint":
        """A footprint with ``by_level[k]``, the samples that reach level ``k + 1`` (``indices`` for k = 0), split once."""
        return cls(indices, level, pedestrians, (indices,) + tuple(indices[level > k] for k in range(1, n_levels)))


class RequirementCounts:
    """Counts of the cameras' footprints per density level, and F of them (module header).

    ``footprints`` : one :class:`Footprint` per camera, or None for a camera
    not placed yet (greedy starts with none). ``lift(i)`` takes camera ``i``
    out, ``gain(fp)`` is what ``fp`` would add to F with it out, ``place(i, fp)``
    puts it back.

    Dense vectors over the grid make every gain a gather. The ground
    requirements are packed into **layers**: the requirements of one density
    level whose areas share no sample share one layer, whose ``owner`` says
    which requirement each sample belongs to (-1: none), ``weights`` its
    weight there and ``open`` that weight while the sample is not met yet at
    the level. A city's hundreds of crossings and footways take a few layers,
    not a row each. ``once`` is 1 where exactly one camera covers the sample at
    ``rho_min`` (one more makes it overlapped). They change only where a
    footprint is counted in or out. The score is a sum over requirements, so
    a gain is summed requirement by requirement, never as a (rows x
    requirements) matrix.
    """

    def __init__(self, problem: Problem, footprints: Sequence[Footprint | None], overlap_weight: float,
                 whole: bool = False):
        reqs = problem.requirements
        self.problem, self.overlap_weight = problem, float(overlap_weight)
        n = problem.grid.n_samples
        self.levels = reqs.levels
        self.k_overlap = int(np.searchsorted(self.levels, problem.rho_min))
        self.n_samples = n
        self.ground = reqs.ground_rows
        self.peds = reqs.pedestrian_rows
        self.ped_rho = reqs.pedestrian_densities
        self.n_pedestrians = max(reqs.n_pedestrians, 1)
        self.level_of = reqs.level_index[self.ground]
        self._pack_layers(reqs, n)
        self.layers_at = [(k, [int(l) for l in np.flatnonzero(self.layer_level == k)]) for k in range(len(self.levels))]
        w = np.array([r.weight for r in reqs.requirements], dtype=float)
        self.coef = w / w.sum()
        # ``whole``: every requirement asks for all of its area (min_share 1), so that a gain counts
        # everything newly met, past each requirement's own min_share (a tour's stops, ptz3d.patrol).
        self.min_share = np.array([1.0 if whole else r.min_share for r in reqs.requirements], dtype=float)
        self._coef, self._min_share = self.coef.tolist(), self.min_share.tolist()   # for the scalar gain
        self.counts = np.zeros((len(self.levels), n), dtype=np.int32)
        self.open = self.weights.copy()
        self.n_ground = len(self.ground)
        self.once = np.zeros(n)
        self.ped_counts = np.zeros((len(self.peds), len(problem.pedestrians)), dtype=np.int32)
        self.met = np.zeros(reqs.n)
        self.overlapped = 0
        self.footprints: list[Footprint | None] = list(footprints)
        for fp in self.footprints:
            if fp is not None:
                self._add(fp, +1)

    def _pack_layers(self, reqs, n: int) -> None:
        """Pack the ground requirements into layers (class docstring), first fit in their order.

        Each layer costs ``owner``, ``weights`` and ``open`` over the grid (20 bytes a sample):
        refused before it is made when the layers, the counts and ``once`` would pass the budget.
        """
        fixed = len(self.levels) * n * 4 + n * 8
        owners: list[np.ndarray] = []
        levels: list[int] = []
        self.layer_of = np.zeros(len(self.ground), dtype=np.int64)
        for g, r in enumerate(self.ground):
            s, k = reqs.samples[r], int(self.level_of[g])
            fit = next((l for l, (own, lk) in enumerate(zip(owners, levels)) if lk == k and not (own[s] >= 0).any()), None)
            if fit is None:
                need = (len(owners) + 1) * n * LAYER_BYTES_PER_SAMPLE + fixed
                if need > memory_budget():
                    raise BudgetError(f"requirements: {len(self.ground)} ground requirements over {n:,} samples need "
                                      f"{len(owners) + 1} or more layers of overlapping zones, {human(need)}, over the "
                                      f"{human(memory_budget())} budget; use fewer or less overlapping requirements, "
                                      "a coarser interval, or raise --max-memory")
                fit = len(owners)
                owners.append(np.full(n, -1, dtype=np.int32))
                levels.append(k)
            owners[fit][s] = g
            self.layer_of[g] = fit
        self.owner = np.stack(owners) if owners else np.zeros((0, n), dtype=np.int32)
        self.layer_level = np.array(levels, dtype=np.int64)
        self.members = [np.flatnonzero(self.layer_of == l) for l in range(len(owners))]
        self.weights = np.zeros((len(owners), n))
        for g, r in enumerate(self.ground):
            self.weights[self.layer_of[g], reqs.samples[r]] = reqs.weights[r]

    def most_per_row(self, incidence: sp.csr_matrix) -> np.ndarray:
        """(R,) the most one row of ``incidence`` (candidate x sample) could add to each ground requirement's share."""
        owner_row = np.repeat(np.arange(incidence.shape[0]), np.diff(incidence.indptr))
        most = np.zeros(len(self.met))
        for l, members in enumerate(self.members):
            w = self.weights[l, incidence.indices]
            if len(members) == 1:
                most[self.ground[members[0]]] = np.bincount(owner_row, weights=w, minlength=incidence.shape[0]).max(initial=0.0)
                continue
            o = self.owner[l, incidence.indices]
            sel = o >= 0
            keys, inv = np.unique(owner_row[sel] * self.n_ground + o[sel], return_inverse=True)
            np.maximum.at(most, self.ground[keys % self.n_ground], np.bincount(inv, weights=w[sel]))
        return most

    # ------------------------------------------------------------------
    # footprints
    # ------------------------------------------------------------------

    def cover(self, cam: PTZCamera) -> Footprint:
        return self.cover_many([cam])[0]

    def cover_poses(self, cam: PTZCamera, poses: np.ndarray) -> list[Footprint]:
        """The footprints of ``cam`` at each ``(pan, tilt, zoom)`` of ``poses``."""
        return self.cover_many([cam.with_ptz(*pose) for pose in poses])

    def cover_many(self, cams: Sequence[PTZCamera]) -> list[Footprint]:
        """The footprints of several poses, their line of sight asked in one batch."""
        fps = self.problem.level_footprints(cams)
        if len(self.peds):
            dens = self.problem.pedestrian_densities(cams)
        else:
            dens = np.zeros((len(cams), len(self.problem.pedestrians)))
        k = len(self.levels)
        return [Footprint.make(fp.indices, fp.level, d, k) for fp, d in zip(fps, dens)]

    def candidate_footprint(self, cands: "LevelCandidates", c: int) -> Footprint:
        return cands.footprint(c)

    def seen_pedestrians(self, i: int) -> bytes | None:
        """Which pedestrian requirements camera ``i`` meets for which pedestrians (compared before and after a move)."""
        if not len(self.peds):
            return None
        return meets(self.footprints[i].pedestrians[None, :], self.ped_rho[:, None]).tobytes()

    # ------------------------------------------------------------------
    # the counts
    # ------------------------------------------------------------------

    def _add(self, fp: Footprint, sign: int) -> None:
        """Count ``fp`` in (+1) or out (-1), updating the shares met, ``open``, ``once`` and the overlapped samples."""
        for k, layers in self.layers_at:
            s = fp.by_level[k]
            if not len(s):
                continue
            if sign > 0:
                fresh = s[self.counts[k, s] == 0]
                if k == self.k_overlap:
                    self.overlapped += int(np.count_nonzero(self.counts[k, s] == 1))
                self.counts[k, s] += 1
            else:
                self.counts[k, s] -= 1
                fresh = s[self.counts[k, s] == 0]
                if k == self.k_overlap:
                    self.overlapped -= int(np.count_nonzero(self.counts[k, s] == 1))
            if k == self.k_overlap:
                self.once[s] = self.counts[k, s] == 1
            for l in layers:
                members = self.members[l]
                if len(members) == 1:
                    self.met[self.ground[members[0]]] += sign * float(self.weights[l, fresh].sum())
                else:
                    o = self.owner[l, fresh]
                    sel = o >= 0
                    if sel.any():
                        self.met[self.ground] += sign * np.bincount(o[sel], weights=self.weights[l, fresh[sel]],
                                                                    minlength=self.n_ground)
                self.open[l, fresh] = 0.0 if sign > 0 else self.weights[l, fresh]
        for p, r in enumerate(self.peds):
            hit = meets(fp.pedestrians, self.ped_rho[p])
            if sign > 0:
                self.met[r] += np.count_nonzero(hit & (self.ped_counts[p] == 0)) / self.n_pedestrians
                self.ped_counts[p, hit] += 1
            else:
                self.ped_counts[p, hit] -= 1
                self.met[r] -= np.count_nonzero(hit & (self.ped_counts[p] == 0)) / self.n_pedestrians

    def share_snapshot(self) -> np.ndarray:
        """(R,) a copy of the shares met now (local-search compares them before and after a move)."""
        return self.met.copy()

    def share_reach(self, cameras: Sequence[PTZCamera]) -> np.ndarray:
        """(n_cam, R) an upper bound on the share of each ground requirement one camera can add at any pose.

        Its zone's samples within the box of the camera's range at that
        density and full zoom (a sample it meets lies within it), over the
        zone's samples: counted on a summed-area table of the zone. 0 for
        pedestrian requirements (their shares change only with the
        pedestrians a camera meets, which marks every camera stale).
        """
        grid = self.problem.grid
        reqs = self.problem.requirements
        rows, cols = np.nonzero(grid.ground)               # row-major: position k holds sample number k
        out = np.zeros((len(cameras), reqs.n))
        for g, r in enumerate(self.ground):
            member = np.zeros((grid.shape[0] + 1, grid.shape[1] + 1), dtype=np.int64)
            s = reqs.samples[r]
            np.add.at(member, (rows[s] + 1, cols[s] + 1), 1)
            table = member.cumsum(axis=0).cumsum(axis=1)      # table[i, j] = zone samples in rows < i, cols < j
            rho = reqs.requirements[r].px_per_m
            for i, cam in enumerate(cameras):
                reach = cam.range(rho, zoom=cam.zoom_range[1])
                c = cam.center
                wr, wc = grid.window(c[0] - reach, c[0] + reach, c[1] - reach, c[1] + reach)
                count = (table[wr.stop, wc.stop] - table[wr.start, wc.stop] - table[wr.stop, wc.start]
                         + table[wr.start, wc.start])
                out[i, r] = count / max(len(s), 1)
        return out

    def lift(self, i: int) -> None:
        self._add(self.footprints[i], -1)

    def place(self, i: int, fp: Footprint) -> None:
        self.footprints[i] = fp
        self._add(fp, +1)

    def add(self, fp: Footprint) -> int:
        """Count ``fp`` in, in a slot of its own after the others (a tour's next stop); the slot's number."""
        self.footprints.append(None)
        self.place(len(self.footprints) - 1, fp)
        return len(self.footprints) - 1

    @property
    def indices(self) -> list:
        """The footprint of each camera (what ``CoverageCounts.indices`` holds there)."""
        return self.footprints

    # ------------------------------------------------------------------
    # F and its gains
    # ------------------------------------------------------------------

    def _score(self, met: np.ndarray) -> np.ndarray:
        """The requirement score of shares ``met`` ((..., R) float)."""
        return np.minimum(met / self.min_share, 1.0) @ self.coef

    def objective(self) -> float:
        """F of the current counts."""
        return float(self._score(self.met)) - self.overlap_weight * self.overlapped / max(self.n_samples, 1)

    def gain(self, fp: Footprint) -> float:
        """What ``fp`` would add to F given the counts (in plain floats for a layer of one requirement)."""
        delta = 0.0
        coef, shares = self._coef, self._min_share
        for k, layers in self.layers_at:
            s = fp.by_level[k]
            for l in layers:
                members = self.members[l]
                if len(members) == 1:
                    r = int(self.ground[members[0]])
                    m, have = shares[r], float(self.met[r])
                    if have >= m:
                        continue                      # capped: more of it adds nothing to the score
                    more = float(self.open[l, s].sum())
                    if more > 0.0:
                        delta += coef[r] * (min((have + more) / m, 1.0) - have / m)
                    continue
                o = self.owner[l, s]
                sel = o >= 0
                if not sel.any():
                    continue
                more = np.bincount(o[sel], weights=self.open[l, s[sel]], minlength=self.n_ground)
                gs = np.flatnonzero(more > 0.0)
                if len(gs):
                    delta += float(self._capped_gain(self.ground[gs], more[gs]).sum())
        for p, r in enumerate(self.peds):
            m, have = shares[r], float(self.met[r])
            if have < m:
                more = np.count_nonzero(meets(fp.pedestrians, self.ped_rho[p]) & (self.ped_counts[p] == 0)) / self.n_pedestrians
                delta += coef[r] * (min((have + more) / m, 1.0) - have / m)
        twice = float(self.once[fp.by_level[self.k_overlap]].sum())
        return float(delta - self.overlap_weight * twice / max(self.n_samples, 1))

    def pair_gain(self, first: Footprint, second: Footprint) -> float:
        """What two lifted cameras with footprints ``first`` and ``second`` would add to F together."""
        g = self.gain(first)
        self._add(first, +1)
        g += self.gain(second)
        self._add(first, -1)
        return g

    def row_gains(self, cands: "LevelCandidates", lo: int, hi: int) -> np.ndarray:
        """(hi - lo,) the gain of candidates ``lo..hi-1`` at once (their entries split by layer, :meth:`LevelCandidates.parts`)."""
        entries = []
        for indptr, indices, owner, members in cands.parts(self):
            a, b = indptr[lo], indptr[hi]
            entries.append((members, owner[a:b] - lo, indices[a:b]))
        return self._rows_value(entries, cands.pedestrians[lo:hi], hi - lo)

    def gains_of_rows(self, cands: "LevelCandidates", rows: np.ndarray) -> np.ndarray:
        """(len(rows),) the gain of any candidates ``rows`` (int, any order), as :meth:`row_gains` gives a range's.

        Placement re-scores only the candidates near a camera that moved
        (:func:`ptz3d.placement.relocate`); their entries are gathered from
        each part's CSR pattern.
        """
        rows = np.asarray(rows, dtype=np.int64)
        m = len(rows)
        entries = []
        for indptr, indices, owner, members in cands.parts(self):
            if not m:
                continue
            starts, lengths = indptr[rows], indptr[rows + 1] - indptr[rows]
            which = np.repeat(np.arange(m), lengths)
            at = np.repeat(starts - np.concatenate([[0], np.cumsum(lengths)[:-1]]), lengths) + np.arange(int(lengths.sum()))
            entries.append((members, which, indices[at]))
        return self._rows_value(entries, cands.pedestrians[rows], m)

    def _capped_gain(self, r, more):
        """The score's change when requirements ``r`` (numbers, or one) gain shares ``more``: their capped
        terms ``coef_r (min((met_r + more) / m_r, 1) - min(met_r / m_r, 1))``, element by element."""
        met, m = self.met[r], self.min_share[r]
        return self.coef[r] * (np.minimum((met + more) / m, 1.0) - np.minimum(met / m, 1.0))

    def _rows_value(self, entries, pedestrians: np.ndarray, m: int) -> np.ndarray:
        """(m,) F's change for m candidate rows: ``entries`` holds, per part, its members (layers, -1 the overlap)
        and its entries' (row, sample); ``pedestrians`` (m, n_ped) their densities. Summed requirement by
        requirement (the score is a sum of capped terms), so no (rows x requirements) matrix is made."""
        delta = np.zeros(m)
        twice = np.zeros(m)
        full = self.met >= self.min_share            # capped: more of it adds nothing to the score
        for members, rows, cols in entries:
            for l in members:
                if l < 0:
                    twice = np.bincount(rows, weights=self.once[cols], minlength=m)
                    continue
                group = self.members[l]
                if len(group) == 1:
                    r = int(self.ground[group[0]])
                    if full[r]:
                        continue
                    more = np.bincount(rows, weights=self.open[l, cols], minlength=m)
                    delta += self._capped_gain(r, more)
                    continue
                o = self.owner[l, cols]
                sel = o >= 0
                sel[sel] = ~full[self.ground[o[sel]]]
                if not sel.any():
                    continue
                keys, inv = np.unique(rows[sel] * self.n_ground + o[sel], return_inverse=True)
                more = np.bincount(inv, weights=self.open[l, cols[sel]])
                r = self.ground[keys % self.n_ground]
                delta += np.bincount(keys // self.n_ground, weights=self._capped_gain(r, more), minlength=m)
        for p, r in enumerate(self.peds):
            if full[r]:
                continue
            hit = meets(pedestrians, self.ped_rho[p]) & (self.ped_counts[p] == 0)
            more = hit.sum(axis=1) / self.n_pedestrians
            delta += self._capped_gain(r, more)
        return delta - self.overlap_weight * twice / max(self.n_samples, 1)

    def coverage(self) -> Coverage:
        """The coverage model's X_ci at ``rho_min`` (what is reported as coverage and overlap)."""
        k = self.k_overlap
        indices = tuple(fp.indices[fp.level > k] for fp in self.footprints)
        return Coverage(indices, self.counts[k].astype(np.int64))


class LevelCandidates:
    """The candidate grid with what each pose gives the requirements.

    set : CandidateSet
        Its incidence holds each covered sample's level (1, 2, ...) as the value.
    pedestrians : (K, n_ped) float
        The density each candidate gives each pedestrian, px/m.
    """

    def __init__(self, cands: CandidateSet, pedestrians: np.ndarray, n_levels: int = 1):
        self.set = cands
        self.pedestrians = pedestrians
        self.n_levels = n_levels
        self._parts: list | None = None

    def footprint(self, c: int) -> Footprint:
        a = self.set.incidence
        lo, hi = a.indptr[c], a.indptr[c + 1]
        return Footprint.make(a.indices[lo:hi].astype(np.int64), a.data[lo:hi].astype(np.int8), self.pedestrians[c],
                              self.n_levels)

    def parts(self, state: RequirementCounts) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]]:
        """The incidence split by what an entry counts for: CSR patterns ``(indptr, indices, row, members)``.

        An entry counts for layer ``l`` of ``state`` when it lies in the area
        of one of its requirements at the layer's density or more, and for the
        overlap (member -1) when it is at ``rho_min`` or more; layers whose
        entries are the same share one pattern. The same for every state of
        one problem, so made once.
        """
        if self._parts is None:
            a = self.set.incidence
            # One entry mask per layer while the patterns are compared: refused before when over the budget.
            need = (1 + len(state.members)) * a.nnz
            if need > memory_budget():
                raise BudgetError(f"candidates: {len(state.members)} layers of requirements over {a.nnz:,} (pose, sample) "
                                  f"entries need {human(need)}, over the {human(memory_budget())} budget; use fewer "
                                  "requirements, a coarser interval, or raise --max-memory")
            owner = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr))
            keeps = [(a.data > state.k_overlap, -1)]
            keeps += [((a.data > state.layer_level[l]) & (state.owner[l, a.indices] >= 0), l)
                      for l in range(len(state.members))]
            groups: list[tuple[np.ndarray, list[int]]] = []
            for keep, member in keeps:
                same = next((grp for grp in groups if np.array_equal(grp[0], keep)), None)
                if same is None:
                    groups.append((keep, [member]))
                else:
                    same[1].append(member)
            self._parts = []
            for keep, members in groups:
                indptr = np.concatenate([[0], np.cumsum(np.bincount(owner[keep], minlength=a.shape[0]))])
                self._parts.append((indptr, a.indices[keep].astype(np.int64), owner[keep], members))
        return self._parts


# Aimed candidates: at most about this many aim points per zone, and the density
# margin of their zoom (the aim point gets ``margin x rho``, so the footprint around it meets rho too).
AIM_POINTS_PER_ZONE = 9
AIM_MARGIN = 1.5


def aim_points(grid, samples: np.ndarray, per_zone: int = AIM_POINTS_PER_ZONE) -> np.ndarray:
    """(m, 3) a thinning of a zone's samples: one per cell of a lattice sized for about ``per_zone`` points."""
    xy = grid.points[samples, :2]
    h = max(grid.interval, float(np.sqrt(len(samples) * grid.interval ** 2 / per_zone)))
    _, first = np.unique(np.floor(xy / h).astype(np.int64), axis=0, return_index=True)
    return grid.points[samples[np.sort(first)]]


def aimed_poses(problem: Problem, cam: PTZCamera, zone_points: dict[int, np.ndarray]) -> np.ndarray:
    """(m, 3) poses ``(pan, tilt, zoom)`` of one camera aimed at what asks more than the lowest density.

    For every zone whose density ``rho`` is above the lowest level, the
    camera looks at each of the zone's :func:`aim_points` it can see and
    reach at ``rho``, zoomed so the point gets ``AIM_MARGIN x rho``; for
    every pedestrian requirement, at each pedestrian it sees, zoomed so
    its box is ``AIM_MARGIN x rho x height`` tall (about ``f_px height / d``).
    The candidate grid alone has one zoom: these give each level poses
    sized for it (zoom steps of x 1.41 seldom climb to an identify zone).
    ``zone_points`` : {requirement number: (m, 3)} the zones' aim points.
    """
    reqs = problem.requirements
    grid = problem.grid
    f1 = cam.focal_px / cam.zoom
    targets, densities = [], []
    for r, req in enumerate(reqs.requirements):
        if req.pedestrians:
            sight = problem.pedestrian_sight([cam])[0]
            targets.append(problem.pedestrian_centres[sight])
            densities.append(np.full(int(sight.sum()), req.px_per_m))
        elif r in zone_points:
            pts = zone_points[r]
            rows, cols = grid.cell_of(pts[:, :2])
            pts = pts[problem.visibility.visible_cells(cam, rows, cols)]
            targets.append(pts)
            densities.append(np.full(len(pts), req.px_per_m))
    if not targets or not sum(len(t) for t in targets):
        return np.zeros((0, 3))
    pts, rho = np.concatenate(targets), np.concatenate(densities)
    d = np.linalg.norm(pts - cam.center, axis=1)
    zoom = AIM_MARGIN * rho * d / f1
    ok = (d > 0) & (zoom <= cam.zoom_range[1] * AIM_MARGIN)
    out = []
    for p, z in zip(pts[ok], np.clip(zoom[ok], *cam.zoom_range)):
        pan, tilt = look_at(cam.center, p)
        out.append((pan, float(np.clip(tilt, *cam.tilt_range)), float(z)))
    return np.array(out, dtype=float).reshape(-1, 3)


def level_candidates(problem: Problem, state: RequirementCounts, options: CandidateOptions) -> LevelCandidates:
    """Every camera's candidate poses and their footprints at the requirements' levels.

    The poses are the grid of ``greedy`` and the :func:`aimed_poses`.
    A pose that covers nothing and meets no pedestrian is dropped (a camera
    with nothing left keeps its starting pose as its one candidate), and so
    is a copy of another (:func:`_distinct`), as ``greedy``'s grid drops them.
    """
    n = problem.grid.n_samples
    reqs = problem.requirements
    zone_points = {r: aim_points(problem.grid, reqs.samples[r]) for r, req in enumerate(reqs.requirements)
                   if not req.pedestrians and req.px_per_m > reqs.levels[0]}
    camera, poses, rows = [], [], []
    nonzeros = 0
    for i, cam in enumerate(problem.cameras):
        cam_poses = np.concatenate([candidate_poses(cam, options.pan_step_deg, options.tilt_values_deg, options.zooms),
                                    aimed_poses(problem, cam, zone_points)])
        fps = state.cover_many([cam.with_ptz(*p) for p in cam_poses])
        keep = [k for k, fp in enumerate(fps) if len(fp.indices) or fp.pedestrians.any()]
        if not keep:
            cam_poses, fps, keep = np.array([[cam.pan, cam.tilt, cam.zoom]]), state.cover_many([cam]), [0]
        camera.append(np.full(len(keep), i, dtype=np.int64))
        poses.append(cam_poses[keep])
        rows.extend(fps[k] for k in keep)
        nonzeros += sum(len(fps[k].indices) for k in keep)
        if nonzeros * CANDIDATE_BYTES_PER_NONZERO > memory_budget():
            raise BudgetError(f"candidates: the first {i + 1} of {len(problem.cameras)} cameras already cover {nonzeros:,} "
                              f"(pose, sample) pairs, over the {human(memory_budget())} budget; use fewer cameras, "
                              "a coarser interval or candidate grid (pan_step_deg, tilt_values_deg), or raise --max-memory")
    lengths = np.array([len(fp.indices) for fp in rows], dtype=np.int64)
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    indices = np.concatenate([fp.indices for fp in rows]) if rows else np.zeros(0, np.int64)
    data = np.concatenate([fp.level for fp in rows]).astype(float) if rows else np.zeros(0)
    incidence = sp.csr_matrix((data, indices, indptr), shape=(len(rows), n))
    dens = np.array([fp.pedestrians for fp in rows]).reshape(len(rows), len(problem.pedestrians))
    camera, poses = np.concatenate(camera), np.concatenate(poses)
    keep = _distinct(incidence, camera, poses[:, 2], dens)
    cands = CandidateSet(camera[keep], poses[keep], incidence[keep], len(poses))
    return LevelCandidates(cands, dens[keep], len(state.levels))


def _distinct(incidence: sp.csr_matrix, camera: np.ndarray, zoom: np.ndarray, pedestrians: np.ndarray) -> np.ndarray:
    """(m,) the candidates to keep: of two of one camera at one zoom that cover the same samples and give
    the pedestrians the same densities, the first (the levels follow: a sample's depends on its distance
    and the zoom only)."""
    _, zoom_class = np.unique(zoom, return_inverse=True)
    first, label = identical_rows(incidence, group=camera * (zoom_class.max() + 1 if len(zoom) else 1) + zoom_class)
    same = np.all(pedestrians == pedestrians[first[label]], axis=1)
    return np.flatnonzero((np.arange(len(label)) == first[label]) | ~same)


def requirement_greedy(problem: Problem, cands: LevelCandidates, overlap_weight: float) -> tuple[np.ndarray, list, list]:
    """Lazy greedy on F: one pose per camera, each step the candidate of largest gain.

    Returns the chosen candidate of every camera, the cameras in the order
    they were placed, and each placement's gain. Ties go to the lower candidate.
    """
    n_cam = len(problem.cameras)
    state = RequirementCounts(problem, [None] * n_cam, overlap_weight)
    a, camera = cands.set.incidence, cands.set.camera
    gains = state.row_gains(cands, 0, a.shape[0])
    heap = [(-float(g), c, 0) for c, g in enumerate(gains)]
    heapq.heapify(heap)
    chosen = np.full(n_cam, -1, dtype=np.int64)
    order, placed_gains = [], []
    step = 0
    while heap and step < n_cam:
        neg, c, at = heapq.heappop(heap)
        if chosen[camera[c]] >= 0:
            continue
        if at < step:
            heapq.heappush(heap, (-state.gain(cands.footprint(c)), c, step))
            continue
        chosen[camera[c]] = c
        state.place(int(camera[c]), cands.footprint(c))
        order.append(int(camera[c]))
        placed_gains.append(-neg)
        step += 1
    return chosen, order, placed_gains
