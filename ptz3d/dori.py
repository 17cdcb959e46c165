"""DORI: the EN 62676-4 pixel-density levels each camera reaches, and how much ground gets each.

A sample covered by a camera (the coverage model of :mod:`ptz3d.coverage`, at
``rho_min`` = 25 px/m) reaches level ``k`` when its pixel density
``f_px(L) / d`` is at least that level's density, ``d`` the Euclidean distance
from the camera centre to the sample (the same measure, and the same
inclusive border, as the coverage model's range test). So a camera reaches
level ``k`` out to ``f_px(L) / rho_k`` metres. ``detect`` at 25 px/m is the
coverage model itself: its share equals ``rho_coverage`` at the default
``rho_min``. See docs/conventions.md, "DORI".
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.coverage import covered_in_frames
from ptz3d.grid import GroundGrid
from ptz3d.occlusion import pedestrian_visibility
from ptz3d.site import Site
from ptz3d.visibility import Visibility

# EN 62676-4 levels, px/m, lowest first; a sample's level is its index + 1 (0: none).
DORI_LEVELS: dict[str, float] = dict(defaults.DORI_LEVELS)
DORI_NAMES: tuple[str, ...] = ("none",) + tuple(DORI_LEVELS)
_DENSITIES = np.array(list(DORI_LEVELS.values()))


def dori_distances(cam: PTZCamera) -> dict[str, float]:
    """Distance in metres out to which ``cam`` at its zoom reaches each level: ``f_px(L) / rho_k``."""
    return {name: cam.range(rho) for name, rho in DORI_LEVELS.items()}


def detection_site(site: Site) -> Site:
    """``site`` itself when its ``rho_min`` is at most 25 px/m; else the same place casting out to the detection range.

    Shares the mesh, raycaster and grid; only the line-of-sight cache is new
    (a site built for ``--rho-min 50`` has never cast rays as far as 25 px/m
    reaches). Build the :class:`~ptz3d.control.base.Problem` of :func:`dori_levels`
    on it, so that the levels do not depend on the command's ``rho_min``.
    """
    rho = DORI_LEVELS["detect"]
    return site if site.rho_min <= rho else site.at_density(rho)


def dori_levels(cameras: Sequence[PTZCamera], grid: GroundGrid, visibility: Visibility) -> np.ndarray:
    """The best DORI level any camera gives each ground sample.

    Parameters
    ----------
    cameras : sequence of PTZCamera
    grid : GroundGrid
    visibility : Visibility or OccludedVisibility
        The line of sight of the coverage model (pass ``Problem.visibility`` so
        that pedestrians' shadows count as they do in the reported coverage).

    Returns
    -------
    (N,) int8
        Per ground sample: 0 not covered, 1 detect, 2 observe, 3 recognise,
        4 identify (the index into :data:`DORI_NAMES`).

    A sample counts at level ``k`` for a camera that covers it (at 25 px/m)
    when ``|p|^2 <= (f_px / rho_k)^2 (1 + BORDER_RTOL)^2``, ``p`` the sample in
    the camera frame: the Euclidean distance, with the coverage model's slack.
    A visibility built for a ``rho_min`` above 25 px/m cannot answer for
    the ground between its range and the detection range: the covered samples
    start at its ``rho_min`` there, and ``detect`` is a lower bound (take the
    visibility of a :func:`detection_site` instead).
    """
    base = max(DORI_LEVELS["detect"], visibility.rho_min)
    best = np.zeros(grid.n_samples, dtype=np.int8)
    slack = (1.0 + defaults.BORDER_RTOL) ** 2
    for cam, cc in zip(cameras, covered_in_frames(cameras, grid, visibility, base)):
        if len(cc.indices) == 0:
            continue
        d2 = np.einsum("ij,ij->i", cc.frame, cc.frame)
        limits = (cam.focal_px / _DENSITIES) ** 2 * slack                 # (4,) decreasing
        # Level = how many of the limits the squared distance stays within (at least 1: covered).
        level = np.maximum((d2[:, None] <= limits[None, :]).sum(axis=1), 1).astype(np.int8)
        np.maximum.at(best, cc.indices, level)
    return best


def site_dori_levels(site: Site, cameras: Sequence[PTZCamera]) -> np.ndarray:
    """:func:`dori_levels` of the cameras on ``site``, as ``ptz3d evaluate`` and the report give them.

    At 25 px/m whatever the site's ``rho_min`` (:func:`detection_site`), and
    with the scene's pedestrians shadowing the ground where its
    ``pedestrians_occlude`` says so (the line of sight of a
    :class:`~ptz3d.control.base.Problem` of the site).
    """
    at = detection_site(site)
    scene = at.scene
    return dori_levels(cameras, at.grid, pedestrian_visibility(at.visibility, scene.pedestrians, scene.pedestrians_occlude))


def dori_coverage(levels: np.ndarray) -> dict[str, float]:
    """Share of ground samples at each level or better, keys as :data:`DORI_LEVELS` (non-increasing).

    ``levels`` : (N,) int, as :func:`dori_levels` returns; 0.0 for every key when N is 0.
    """
    levels = np.asarray(levels)
    n = max(levels.size, 1)
    return {name: float(np.count_nonzero(levels >= k) / n) for k, name in enumerate(DORI_LEVELS, start=1)}
