"""Which camera holds which group of pedestrians: the assignment of the pedestrian stage.

A camera may hold several pedestrians in one view. For each camera this module
proposes groups (:func:`group_anchors`: the pedestrians it can reach within a
radius of an anchor pedestrian, aimed at their centroid); ``pq-vpf``'s
pedestrian stage turns each into a view (zoomed by eq. 32 no further than
keeps the group in the image) and :func:`greedy_cover` then picks at most one
view per camera, a greedy maximum coverage over the candidate x pedestrian
matrices: pedestrians seen first, then pedestrians seen at Q_p > eps_p. A
camera given no view keeps its current pose. :func:`followers` names the
camera that follows each pedestrian. Pure functions on arrays; the
interpretation of the 2026 paper's Algorithm 2 is in docs/controllers.md
("Pedestrians").
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np


class Groups(NamedTuple):
    """Candidate groups, one row per (camera, group); rows are unique and sorted.

    owner : (m,) int
        The camera of each candidate.
    members : (m, n_ped) bool
        The pedestrians it is aimed at.
    aims : (m, 2) float
        Their centroid on the ground, world metres.
    """

    owner: np.ndarray
    members: np.ndarray
    aims: np.ndarray


def group_anchors(ped_xy: np.ndarray, cam_xy: np.ndarray, reachable: np.ndarray, seen: np.ndarray,
                  previous: np.ndarray, radii: tuple[float, ...], per_anchor: int) -> Groups:
    """Candidate groups worth a view: around every pedestrian (the anchor), the pedestrians a camera can
    reach within each radius of it, for its ``per_anchor`` nearest cameras that can reach it, the
    cameras that see it now and its previous camera.

    Only groups that :func:`greedy_cover` could take are kept: those with a
    member that no camera sees now (a view that covers more), those holding
    every pedestrian their camera sees now (a view that sees the same ones
    better), and those with a member their camera followed before (a view
    that keeps it).

    Parameters
    ----------
    ped_xy : (n_ped, 2) float
        Pedestrian positions, world metres.
    cam_xy : (n_cam, 2) float
        Camera positions (horizontal), world metres.
    reachable : (n_cam, n_ped) bool
        Some pan, tilt and zoom could show the pedestrian (:meth:`Problem.pedestrian_reachable`).
    seen : (n_cam, n_ped) bool
        What the cameras see now.
    previous : (n_ped,) int
        Each pedestrian's previous camera, -1 for none.
    radii : tuple of float
        Group radii around the anchor, metres (0: the anchor alone).
    per_anchor : int
        How many of the nearest reaching cameras propose groups for each anchor.
    """
    n_cam, n_ped = reachable.shape
    empty = Groups(np.zeros(0, dtype=int), np.zeros((0, n_ped), dtype=bool), np.zeros((0, 2)))
    if n_cam == 0 or n_ped == 0 or not len(radii):
        return empty
    d_cam = np.where(reachable, np.hypot(*(cam_xy[:, None, :] - ped_xy[None, :, :]).transpose(2, 0, 1)), np.inf)
    near = np.argsort(d_cam, axis=0, kind="stable")[:max(per_anchor, 0)]           # (k, n_ped)
    watch_cam, watch_ped = np.nonzero(seen)
    cams = np.concatenate([near.ravel(), previous, watch_cam])
    anchors = np.concatenate([np.tile(np.arange(n_ped), len(near)), np.arange(n_ped), watch_ped])
    ok = (cams >= 0) & reachable[np.maximum(cams, 0), anchors]
    cams, anchors = cams[ok], anchors[ok]
    if not len(cams):
        return empty
    d_ped = np.hypot(*(ped_xy[:, None, :] - ped_xy[None, :, :]).transpose(2, 0, 1))
    owner = np.tile(cams, len(radii))
    members = np.concatenate([reachable[cams] & (d_ped[anchors] <= r) for r in radii])
    uncovered = ~seen.any(axis=0)
    holds = seen[owner].any(axis=1) & ~(seen[owner] & ~members).any(axis=1)
    followed = (members & (previous[None, :] == owner[:, None])).any(axis=1)
    useful = (members & uncovered).any(axis=1) | holds | followed
    if not useful.any():
        return empty
    rows = np.unique(np.column_stack([owner[useful], members[useful]]), axis=0)   # sorted: deterministic
    owner, members = rows[:, 0].astype(int), rows[:, 1:].astype(bool)
    aims = (members.astype(float) @ ped_xy) / members.sum(axis=1, keepdims=True)
    return Groups(owner, members, aims)


def greedy_cover(stay_seen: np.ndarray, stay_quality: np.ndarray, owner: np.ndarray, seen: np.ndarray,
                 quality: np.ndarray, members: np.ndarray, previous: np.ndarray, eps_p: float,
                 stay_samples: Sequence[np.ndarray] | None = None, samples: Sequence[np.ndarray] | None = None,
                 n_samples: int = 0) -> np.ndarray:
    """(n_cam,) the candidate each camera takes, -1 where it keeps its current view.

    A configuration is valued, in this order, by (1) the number of
    pedestrians some camera sees, (2) the number seen by the camera that
    followed them before (``previous``: a pedestrian keeps its camera), and
    (3) the share of the pedestrians seen at Q_p > ``eps_p`` plus, when
    ``samples`` are given, the share of the ground samples covered (a view
    that makes k of n pedestrians well seen may give up less than k / n of
    the scene); then (4) the sum of every pedestrian's best Q_p and (5) the
    lowest row break ties. Every camera starts with its current view
    (``stay_*``). Each round, over the cameras not yet moved, the candidate
    that most improves the value replaces its camera's view. A candidate
    that sees no more pedestrians counts only if it keeps more pedestrians
    with their previous camera (and loses none well seen), or if it makes
    more pedestrians well seen and either its camera sees someone now and
    the candidate still sees all of them (Algorithm 2 pulls only a camera
    that sees an under-served pedestrian, toward it) or its camera followed
    one of the group before: a camera that watches the scene and nobody
    stays on the scene. The rounds stop when no candidate counts; then each
    moved camera in turn takes whichever of its views (its current one
    included) is best given the others, until none changes, so that a camera
    a later move made redundant goes back to its view of the scene.

    Parameters
    ----------
    stay_seen, stay_quality : (n_cam, n_ped) bool, float
        What each camera's current view sees, and Q_p there (0 where unseen).
    owner : (m,) int
        The camera of each candidate.
    seen, quality : (m, n_ped) bool, float
        What each candidate view would see, and Q_p there.
    members : (m, n_ped) bool
        The group each candidate is aimed at.
    previous : (n_ped,) int
        Each pedestrian's previous camera, -1 for none.
    stay_samples, samples : sequence of (k,) int, optional
        The ground samples each current view (n_cam of them) and each candidate (m) covers.
    n_samples : int
        How many ground samples there are (the scene share's denominator).
    """
    n_cam, n_ped = stay_seen.shape
    m = len(owner)
    if n_cam == 0 or n_ped == 0 or not m:
        return np.full(n_cam, -1)
    cover = _Cover(stay_seen, stay_quality, owner, seen, quality, previous, eps_p, stay_samples, samples, n_samples)
    served = np.concatenate([(members & (previous[None, :] == owner[:, None])).sum(axis=1), np.zeros(n_cam, dtype=int)])
    # May move for Q_p alone: its camera sees someone now and the candidate keeps them all, or its
    # camera followed one of the candidate's group before (the pedestrian keeps its camera).
    refine = (stay_seen[owner].any(axis=1) & ~(stay_seen[owner] & ~seen).any(axis=1)) | (served[:m] > 0)
    moved = np.zeros(n_cam, dtype=bool)

    def best_move(rows: np.ndarray) -> int | None:
        """The best of these rows that counts as a move (see above), None if none does."""
        if not len(rows):
            return None
        d_seen, d_kept, d_good, gain, d_q = cover.gains(rows)
        level = d_seen == 0
        by_value = moved[cover.owner[rows]] | (rows >= m)   # a moved camera, or back to its current view
        ok = ((d_seen > 0) | (level & (d_kept > 0) & (d_good >= 0))
              | (level & (d_kept == 0) & (gain > _TOL) & (by_value | ((d_good > 0) & refine_all[rows]))))
        if not ok.any():
            return None
        return _best(rows[ok], d_seen[ok], d_kept[ok], gain[ok], d_q[ok])

    refine_all = np.concatenate([refine, np.zeros(n_cam, dtype=bool)])
    for _ in range(n_cam):   # greedy: the best move over the cameras not moved yet
        k = best_move(np.flatnonzero(~moved[owner]))
        if k is None:
            break
        cover.take(k)
        moved[owner[k]] = True
    for _ in range(4 * n_cam):   # then each camera its best view given the others, until none changes
        changed = False
        for i in range(n_cam):
            rows = np.concatenate([np.flatnonzero(owner == i), [m + i]])
            k = best_move(rows[rows != cover.choice[i]])
            if k is not None:
                cover.take(k)
                moved[i] = k < m
                changed = True
        if not changed:
            break
    return np.where(cover.choice < m, cover.choice, -1)


_TOL = 1e-12


def _best(rows: np.ndarray, d_seen: np.ndarray, d_kept: np.ndarray, gain: np.ndarray, d_q: np.ndarray) -> int:
    """The row with the lexicographically best (d_seen, d_kept, gain, d_q), the lowest row on ties."""
    # np.lexsort: the last key is the primary one; -rows makes the lowest row win ties.
    return int(rows[np.lexsort((-rows, d_q, gain, d_kept, d_seen))[-1]])


class _Cover:
    """The state of :func:`greedy_cover`: which view (row) each camera has; rows m + i are the current views."""

    def __init__(self, stay_seen, stay_quality, owner, seen, quality, previous, eps_p, stay_samples, samples,
                 n_samples):
        n_cam, n_ped = stay_seen.shape
        self.m, self.n_ped, self.eps_p, self.previous = len(owner), n_ped, eps_p, np.asarray(previous)
        self.owner = np.concatenate([owner, np.arange(n_cam)])
        self.seen = np.concatenate([seen, stay_seen]).astype(bool)
        self.quality = np.concatenate([np.where(seen, quality, 0.0), np.where(stay_seen, stay_quality, 0.0)])
        self.choice = self.m + np.arange(n_cam)
        self.scene = samples is not None and stay_samples is not None and n_samples > 0
        if self.scene:
            self.samples = [np.asarray(x, dtype=np.int64) for x in list(samples) + list(stay_samples)]
            self.n_samples = n_samples
            self.flat = np.concatenate(self.samples)
            self.flat_row = np.repeat(np.arange(len(self.samples)), [len(x) for x in self.samples])
            entry_cam = self.owner[self.flat_row]
            self.entries = [np.flatnonzero(entry_cam == i) for i in range(n_cam)]
            self.own = np.zeros(len(self.flat), dtype=bool)   # the sample is in its camera's current view
            for i in range(n_cam):
                self._update_own(i)

    def _update_own(self, cam: int) -> None:
        idx = self.entries[cam]
        self.own[idx] = np.isin(self.flat[idx], self.samples[self.choice[cam]])

    def take(self, row: int) -> None:
        self.choice[self.owner[row]] = row
        if self.scene:
            self._update_own(int(self.owner[row]))

    def gains(self, rows: np.ndarray):
        """For each row, what giving its camera that view changes: pedestrians seen, seen by their previous
        camera, seen at Q_p > eps_p (ints), the value (shares) and the sum of best Q_p."""
        n_cam, n_ped = len(self.choice), self.n_ped
        cols = np.arange(n_ped)
        o = self.owner[rows]
        cur_seen = self.seen[self.choice].astype(np.int64)
        cur_q = self.quality[self.choice]
        count = cur_seen.sum(axis=0)
        d_seen = ((count[None, :] - cur_seen[o] + self.seen[rows]) > 0).sum(axis=1) - int((count > 0).sum())
        # Pedestrians seen by the camera that followed them before.
        mine = self.previous[None, :] == o[:, None]
        d_kept = (mine & self.seen[rows]).sum(axis=1) - (mine & (cur_seen[o] > 0)).sum(axis=1)
        # Best Q_p of each pedestrian without the row's camera: the top two over the cameras.
        order = np.argsort(-cur_q, axis=0, kind="stable")
        top = cur_q[order[0], cols]
        second = cur_q[order[1], cols] if n_cam > 1 else np.zeros(n_ped)
        without = np.where(order[0][None, :] == o[:, None], second[None, :], top[None, :])
        best = np.maximum(without, self.quality[rows])
        d_good = (best > self.eps_p).sum(axis=1) - int((top > self.eps_p).sum())
        gain = d_good / n_ped
        if self.scene:
            gain = gain + self._scene_gain(rows) / self.n_samples
        return d_seen, d_kept, d_good, gain, best.sum(axis=1) - top.sum()

    def _scene_gain(self, rows: np.ndarray) -> np.ndarray:
        """Samples each row's view would cover alone, less those its camera's current view covers alone."""
        current = [self.samples[r] for r in self.choice]
        counts = np.bincount(np.concatenate(current), minlength=self.n_samples)
        alone = np.array([np.count_nonzero(counts[x] == 1) for x in current])
        fresh = np.bincount(self.flat_row, weights=(counts[self.flat] - self.own) == 0, minlength=len(self.samples))
        return fresh[rows] - alone[self.owner[rows]]


def followers(seen: np.ndarray, quality: np.ndarray, previous: np.ndarray, members: np.ndarray) -> np.ndarray:
    """(n_ped,) the camera that follows each pedestrian, -1 where none sees it.

    A pedestrian keeps its previous camera while that camera sees it;
    otherwise it goes to the camera whose group it is a member of (the best
    Q_p among those that see it), else to the camera that sees it best.

    Parameters
    ----------
    seen, quality : (n_cam, n_ped) bool, float
        What the cameras see now, and Q_p there.
    previous : (n_ped,) int
        Each pedestrian's previous camera, -1 for none.
    members : (n_cam, n_ped) bool
        The group each camera was aimed at (all False for a camera that kept its view).
    """
    n_cam, n_ped = seen.shape
    if n_cam == 0:
        return np.full(n_ped, -1)
    cols = np.arange(n_ped)
    q = np.where(seen, quality, -1.0)
    grouped = np.where(members & seen, q, -1.0)
    out = np.where(grouped.max(axis=0) >= 0.0, grouped.argmax(axis=0), q.argmax(axis=0))
    out = np.where(seen.any(axis=0), out, -1)
    keep = (previous >= 0) & (previous < n_cam) & seen[np.clip(previous, 0, n_cam - 1), cols]
    return np.where(keep, previous, out)
