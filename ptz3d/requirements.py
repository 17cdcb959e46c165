"""Operational requirements (EN 62676-4 DORI by zone): what must be seen where, and how well.

An integrator writes, per area, the pixel density it must get: identify at
the door, recognise at the crossing, observe on the street, detect along the
fence. A scene's ``[[requirements]]`` (:class:`~ptz3d.scene.Requirement`)
name an area (a polygon, the scene's pedestrians, or the whole ROI), a
density ``rho_r`` (a DORI level, :data:`ptz3d.defaults.DORI_LEVELS`, or a
number in px/m), a weight ``w_r`` and a ``min_share`` ``m_r``.

The rules (docs/conventions.md, "Operational requirements"):

* A **ground sample** is met at ``rho_r`` when some camera covers it under the
  coverage model (:mod:`ptz3d.coverage`: in the image, in line of sight with
  the pedestrians' shadows, within range) at density ``f_px(L) / d >= rho_r``,
  ``d`` the Euclidean distance from the camera centre (the rule of
  :mod:`ptz3d.dori`, inclusive with the model's ``BORDER_RTOL``). A polygon's
  samples are the ROI's ground samples whose centre lies in it or on its edge.
* A **pedestrian** is met at ``rho_r`` when some camera has its analytic box
  (the projected body, :func:`ptz3d.pedestrians.analytic_boxes`, unclipped)
  wholly inside the image, a clear line of sight to the middle of its body
  (the mesh, and the other bodies where the scene's pedestrians occlude), and
  the box at least ``rho_r * height`` pixels tall.
* ``share_r`` = the met weight of the area over its whole weight (every
  sample, or pedestrian, weighs the same in an explicit requirement); a
  sample in several areas counts in each. The **requirement score** is
  ``sum_r w_r min(share_r / m_r, 1) / sum_r w_r``, in [0, 1].
* Without ``[[requirements]]`` there is one **implicit** requirement, today's
  objective: detect at the coverage model's ``rho_min`` over every ground
  sample, each weighing what it weighs in rho (2026 eq. 5: ``a1 / N``, plus
  ``a2 / |targets|`` on target samples, plus ``a3 / |pedestrians|`` under each
  pedestrian). Its share is that weighted coverage.

This module is the model: pure functions over footprints and one
:class:`RequirementSet` per problem. :meth:`ptz3d.control.base.Problem.requirement_score`
is the one function that controllers, placement and tours call.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.coverage import covered_in_frames
from ptz3d.errors import SceneError
from ptz3d.grid import GroundGrid
from ptz3d.pedestrians import projected_extents
from ptz3d.scene import Pedestrian, Requirement, Scene

IMPLICIT_NAME = "roi"


def level_name(px_per_m: float) -> str | None:
    """The DORI level whose density is ``px_per_m`` exactly, else None."""
    return next((k for k, v in defaults.DORI_LEVELS.items() if v == px_per_m), None)


def implicit_requirement(rho_min: float) -> Requirement:
    """The requirement of a scene without ``[[requirements]]``: detect over the ROI at the model's ``rho_min``."""
    return Requirement(name=IMPLICIT_NAME, px_per_m=float(rho_min), level=level_name(rho_min))


@dataclasses.dataclass(frozen=True, eq=False)
class RequirementSet:
    """A scene's requirements made concrete on its grid.

    Attributes
    ----------
    requirements : tuple of Requirement
        The scene's, or the one :func:`implicit_requirement`.
    implicit : bool
        The scene has no ``[[requirements]]``.
    samples : tuple of (n_r,) int64
        Each requirement's sorted sample numbers (empty for a pedestrian requirement).
    weights : tuple of (n_r,) float
        Each sample's weight within its requirement, summing to 1.
    n_pedestrians : int
        The pedestrians a pedestrian requirement counts.
    levels : (K,) float
        The densities coverage is counted at, px/m, increasing: every ground
        requirement's, and the coverage model's ``rho_min`` (where coverage
        and overlap are reported).
    level_index : (R,) int64
        Each requirement's density in ``levels`` (-1 for a pedestrian requirement).
    """

    requirements: tuple[Requirement, ...]
    implicit: bool
    samples: tuple[np.ndarray, ...]
    weights: tuple[np.ndarray, ...]
    n_pedestrians: int
    levels: np.ndarray
    level_index: np.ndarray

    @classmethod
    def build(cls, scene: Scene, grid: GroundGrid, roi_samples: np.ndarray, rho_min: float,
              implicit_weights: np.ndarray) -> "RequirementSet":
        """The scene's requirements on ``grid``.

        ``roi_samples`` : (N,) bool, the ROI's samples (the area of a
        requirement without polygon). ``implicit_weights`` : (N,) float, each
        sample's weight in rho, for the implicit requirement.

        Raises
        ------
        SceneError
            A polygon that holds no ground sample of the grid (inside a
            building, or narrower than the sampling step).
        """
        reqs = tuple(scene.requirements)
        implicit = not reqs
        samples, weights = [], []
        if implicit:
            reqs = (implicit_requirement(rho_min),)
            w = np.asarray(implicit_weights, dtype=float)
            idx = np.flatnonzero(w > 0)
            samples.append(idx)
            weights.append(w[idx] / w[idx].sum() if len(idx) else w[idx])
        else:
            roi = np.flatnonzero(roi_samples)
            for i, r in enumerate(reqs):
                if r.pedestrians:
                    idx = np.zeros(0, dtype=np.int64)
                elif r.polygon:
                    idx = polygon_samples(grid, r.polygon, roi)
                    if not len(idx):
                        raise SceneError(scene.source, f"requirements[{i}].polygon",
                                         f"holds no ground sample of the {grid.interval:g} m grid (inside a building, "
                                         "or narrower than the sampling step); draw the zone over open ground")
                else:
                    idx = roi
                samples.append(idx.astype(np.int64))
                weights.append(np.full(len(idx), 1.0 / max(len(idx), 1)))
        ground = sorted({r.px_per_m for r in reqs if not r.pedestrians} | {float(rho_min)})
        levels = np.array(ground, dtype=float)
        index = np.array([-1 if r.pedestrians else ground.index(r.px_per_m) for r in reqs], dtype=np.int64)
        return cls(reqs, implicit, tuple(samples), tuple(weights), len(scene.pedestrians), levels, index)

    @property
    def n(self) -> int:
        return len(self.requirements)

    @property
    def sizes(self) -> tuple[int, ...]:
        """Each requirement's ground samples, or pedestrians for a pedestrian requirement."""
        return tuple(self.n_pedestrians if r.pedestrians else len(s) for r, s in zip(self.requirements, self.samples))

    @property
    def pedestrian_rows(self) -> np.ndarray:
        """Numbers of the pedestrian requirements."""
        return np.flatnonzero(self.level_index < 0)

    @property
    def ground_rows(self) -> np.ndarray:
        """Numbers of the ground requirements."""
        return np.flatnonzero(self.level_index >= 0)

    @property
    def pedestrian_densities(self) -> np.ndarray:
        """(R_p,) the densities of the pedestrian requirements, px/m."""
        return np.array([self.requirements[r].px_per_m for r in self.pedestrian_rows], dtype=float)

    def score_of(self, shares: np.ndarray) -> float:
        """The requirement score of per-requirement shares: ``sum_r w_r min(share_r / m_r, 1) / sum_r w_r``."""
        w = np.array([r.weight for r in self.requirements], dtype=float)
        m = np.array([r.min_share for r in self.requirements], dtype=float)
        return float(w @ np.minimum(np.asarray(shares, dtype=float) / m, 1.0) / w.sum())


def polygon_samples(grid: GroundGrid, polygon: Sequence[Sequence[float]], among: np.ndarray) -> np.ndarray:
    """Sorted sample numbers of ``among`` (sorted) whose (x, y) lies inside ``polygon`` or on its edge.

    Only the samples of the cells in the polygon's bounding box are tested, so a city's thousand small
    zones each cost their own size, not the grid's.
    """
    import shapely

    shape = shapely.Polygon(polygon)
    x0, y0, x1, y1 = shape.bounds
    cols = slice(int(np.searchsorted(grid.xs, x0, side="left")), int(np.searchsorted(grid.xs, x1, side="right")))
    rows = slice(int(np.searchsorted(grid.ys, y0, side="left")), int(np.searchsorted(grid.ys, y1, side="right")))
    box = grid.index[rows, cols].ravel()
    box = np.sort(box[box >= 0])
    at = np.minimum(np.searchsorted(among, box), max(len(among) - 1, 0))
    box = box[among[at] == box] if len(among) else box[:0]
    xy = grid.points[box, :2]
    return box[shapely.intersects_xy(shape, xy[:, 0], xy[:, 1])]


# --------------------------------------------------------------------------
# what one camera gives: its samples per level, the pedestrians' densities
# --------------------------------------------------------------------------

class LevelFootprint(NamedTuple):
    """The samples a camera covers at the lowest of some densities, and how many of them each reaches.

    indices : (k,) int64
        Sorted sample numbers covered at ``levels[0]``.
    level : (k,) int8
        For each, how many of ``levels`` (increasing) its density reaches, at least 1.
    """

    indices: np.ndarray
    level: np.ndarray


def level_footprints(cameras: Sequence[PTZCamera], grid: GroundGrid, visibility, levels: np.ndarray) -> list[LevelFootprint]:
    """Each camera's :class:`LevelFootprint`: covered at ``levels[0]``, then the level of every sample.

    ``visibility`` must reach ``levels[0]`` (its ``rho_min`` at most that).
    A sample reaches density ``rho`` when ``|p|^2 <= (f_px / rho)^2 (1 +
    BORDER_RTOL)^2``, ``p`` the sample in the camera frame (the rule of
    :func:`ptz3d.dori.dori_levels`).
    """
    levels = np.asarray(levels, dtype=float)
    slack = (1.0 + defaults.BORDER_RTOL) ** 2
    out = []
    for cam, cc in zip(cameras, covered_in_frames(cameras, grid, visibility, float(levels[0]))):
        d2 = np.einsum("ij,ij->i", cc.frame, cc.frame)
        limits = (cam.focal_px / levels[::-1]) ** 2 * slack               # (K,) increasing
        # The levels reached: K less the limits below d^2 (at least 1, covered at levels[0]).
        level = np.maximum(len(levels) - np.searchsorted(limits, d2, side="left"), 1).astype(np.int8)
        out.append(LevelFootprint(cc.indices, level))
    return out


def pedestrian_box_densities(cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian], ground_z: np.ndarray,
                             sight: np.ndarray) -> np.ndarray:
    """(n_cam, n_ped) the density each camera gives each pedestrian: box height over body height, px/m.

    The box is the bounding box of the body's projected corners
    (:func:`ptz3d.pedestrians.body_corners`), not clipped: 0 where it is not
    wholly inside the image (``0 <= u <= W``, ``0 <= v <= H``, every corner in
    front), or where ``sight`` ((n_cam, n_ped) bool, a clear line of sight to
    the middle of the body) is False. A pedestrian is met at ``rho`` by a
    camera whose density is at least ``rho`` (:func:`meets`).
    """
    extents = projected_extents(cameras, pedestrians, ground_z)          # NaN behind the camera
    u0, v0, u1, v1 = np.moveaxis(extents, -1, 0)
    w = np.array([c.resolution[0] for c in cameras], dtype=float)[:, None]
    h = np.array([c.resolution[1] for c in cameras], dtype=float)[:, None]
    heights = np.array([p.height for p in pedestrians], dtype=float)
    tol = defaults.BORDER_RTOL
    with np.errstate(invalid="ignore"):
        inside = (u0 >= -tol * w) & (u1 <= w * (1 + tol)) & (v0 >= -tol * h) & (v1 <= h * (1 + tol))
    return np.where(inside & np.asarray(sight, dtype=bool), (v1 - v0) / heights[None, :], 0.0)


def meets(density: np.ndarray, rho: float | np.ndarray) -> np.ndarray:
    """Whether a density (px/m) meets ``rho``, inclusive with the model's ``BORDER_RTOL``."""
    return np.asarray(density) * (1.0 + defaults.BORDER_RTOL) >= rho


# --------------------------------------------------------------------------
# the shares and the score
# --------------------------------------------------------------------------

def best_levels(footprints: Sequence[LevelFootprint], n_samples: int) -> np.ndarray:
    """(N,) int8 the highest level any footprint gives each sample (0: none)."""
    best = np.zeros(n_samples, dtype=np.int8)
    for fp in footprints:
        if len(fp.indices):
            np.maximum.at(best, fp.indices, fp.level)
    return best


def met_masks(reqs: RequirementSet, best: np.ndarray, pedestrian_best: np.ndarray) -> list[np.ndarray]:
    """Per requirement, (n_r,) bool: which of its samples (``reqs.samples[r]``), or pedestrians, are met.

    best : (N,) int, :func:`best_levels` over ``reqs.levels`` (or the levels
        some camera could reach, for the reachable shares).
    pedestrian_best : (n_ped,) float, the highest density any camera gives each pedestrian.
    """
    return [meets(pedestrian_best, req.px_per_m) if req.pedestrians else best[reqs.samples[r]] > reqs.level_index[r]
            for r, req in enumerate(reqs.requirements)]


def shares_of(reqs: RequirementSet, masks: Sequence[np.ndarray]) -> np.ndarray:
    """(R,) each requirement's share of its area met, from :func:`met_masks`.

    An explicit area's samples, or pedestrians, weigh alike: they are counted,
    so a share is exactly k / n; the implicit requirement weighs its samples as rho.
    """
    out = np.zeros(reqs.n)
    for r, (req, hit) in enumerate(zip(reqs.requirements, masks)):
        if req.pedestrians:
            out[r] = np.count_nonzero(hit) / max(reqs.n_pedestrians, 1)
        else:
            out[r] = float(reqs.weights[r] @ hit) if reqs.implicit else np.count_nonzero(hit) / max(len(hit), 1)
    return out


@dataclasses.dataclass(frozen=True)
class RequirementReport:
    """How a pointing meets every requirement (``evaluate --json``'s ``requirements`` and ``requirement_score``).

    requirements : tuple of Requirement
    samples : (R,) int
        Ground samples (or pedestrians) in each area.
    shares : (R,) float
        The share met (:func:`shares_of`).
    reachable : (R,) float or None
        The share some camera could meet at some pose (:func:`reachable_shares`); None when not asked.
    score : float
        The requirement score.
    implicit : bool
    """

    requirements: tuple[Requirement, ...]
    samples: tuple[int, ...]
    shares: tuple[float, ...]
    reachable: tuple[float, ...] | None
    score: float
    implicit: bool

    @property
    def met(self) -> tuple[bool, ...]:
        """Each requirement's share reaches its ``min_share`` (with float slack)."""
        return tuple(s + 1e-12 >= r.min_share for s, r in zip(self.shares, self.requirements))

    def rows(self) -> list[dict[str, Any]]:
        """One dict per requirement: name, level, px_per_m, weight, min_share, samples, share, met, reachable."""
        out = []
        for k, r in enumerate(self.requirements):
            out.append({"name": r.name, "level": r.level, "px_per_m": r.px_per_m, "weight": r.weight,
                        "min_share": r.min_share, "area": r.area, "samples": int(self.samples[k]),
                        "share": float(self.shares[k]), "met": bool(self.met[k]),
                        "reachable": None if self.reachable is None else float(self.reachable[k])})
        return out

    def to_dict(self) -> dict[str, Any]:
        """The keys ``evaluate --json`` and ``result.json`` carry: ``requirements``, ``requirement_score``."""
        return {"requirements": self.rows(), "requirement_score": self.score, "requirements_implicit": self.implicit}


def reachable_shares(reqs: RequirementSet, reachable_at: dict[float, np.ndarray], pedestrian_reach: np.ndarray) -> np.ndarray:
    """(R,) the share of each requirement some camera could meet at some pose.

    reachable_at : {density: (N,) bool} the reachable samples at each ground
        requirement's density (:func:`ptz3d.reachable.reachable_samples` on a
        site at that density).
    pedestrian_reach : (n_ped,) float, the highest density at which some
        camera reaches each pedestrian's body centre (0: none).
    """
    masks = [meets(pedestrian_reach, req.px_per_m) if req.pedestrians else reachable_at[req.px_per_m][reqs.samples[r]]
             for r, req in enumerate(reqs.requirements)]
    return shares_of(reqs, masks)


def pedestrian_reach_density(cameras: Sequence[PTZCamera], centres: np.ndarray, sight: np.ndarray) -> np.ndarray:
    """(n_ped,) the highest density at which some camera reaches each body centre, px/m (0: none).

    The reachable rule (:func:`ptz3d.reachable.in_reach`) at a density ``rho``
    holds for a centre at distance ``d`` when some zoom's range ``f_px(L) /
    rho`` reaches it and some tilt brings its depression into the image: the
    highest such ``rho`` is ``f_px(L_max) / d`` once the depression is in reach
    (zoom changes the depressions in view only a little; checked at L_max).
    """
    from ptz3d.reachable import in_reach

    best = np.zeros(len(centres))
    for i, cam in enumerate(cameras):
        d = np.linalg.norm(centres - cam.center, axis=1)
        with np.errstate(divide="ignore"):
            rho = np.where(d > 0, cam.range(1.0, zoom=cam.zoom_range[1]) / np.where(d > 0, d, 1.0), 0.0)
        ok = np.asarray(sight[i], dtype=bool).copy()
        ok[ok] = in_reach(cam, centres[ok], rho_min=1.0)
        best = np.maximum(best, np.where(ok, rho, 0.0))
    return best

