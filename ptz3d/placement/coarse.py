"""The grid a plan chooses on: the scene's, or one of twice, four or eight times its step when the
candidates' poses would cover too many samples there (:func:`planning_interval`).

The choice is made on the coarser grid and the final pointing and score on the
scene's (:func:`~ptz3d.placement.plan.plan`). A zone narrower than the coarser
step may hold none of its samples; for the choice it is grown by the distance
to the nearest open sample there (:func:`grown_zones`), so a city's crossings a
few metres wide keep their weight, and only a zone with no open sample within a
cell of it keeps the choice on a finer grid. The coarser grid is built to know
(its ground is its own: a wider cell beside a facade may count as the building).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
import shapely

from ptz3d import defaults
from ptz3d.control.candidates import CandidateOptions
from ptz3d.errors import UsageError
from ptz3d.placement.candidates import Candidate
from ptz3d.placement.choice import prepare
from ptz3d.requirements import polygon_samples
from ptz3d.scene import Requirement
from ptz3d.site import Site

GROW_MARGIN = 0.01      # a grown zone reaches past its nearest sample by this share of the step (its arcs are chords)


def planning_interval(site: Site, candidates: Sequence[Candidate], options: CandidateOptions) -> tuple[float, int]:
    """``(interval, triples)``: the sampling step to choose on, and the (candidate, pose, sample) triples there.

    The triples are measured on :data:`~ptz3d.defaults.PLAN_SAMPLE_CANDIDATES`
    seeded candidates and scaled to all. Past :data:`~ptz3d.defaults.PLAN_MAX_NONZEROS`
    the step doubles (a quarter of the triples), at most
    :data:`~ptz3d.defaults.PLAN_MAX_COARSENING` times, and only while every
    requirement zone has an open sample there to stand for it
    (:func:`grown_zones`: the budget is then checked on the grid the choice is
    really made on); a heightmap scene and one with an ROI mask keep theirs
    (their rasters are at that step).
    """
    scene = site.scene
    rng = np.random.default_rng(options.seed)
    pick = rng.choice(len(candidates), min(len(candidates), defaults.PLAN_SAMPLE_CANDIDATES), replace=False)
    sample = [candidates[int(k)] for k in np.sort(pick)]
    _, cands = prepare(site, sample, options)
    triples = int(cands.set.incidence.nnz * len(candidates) / max(len(sample), 1))
    interval = scene.interval
    if scene.heightmap is not None or scene.roi_mask is not None:
        return interval, triples
    for _ in range(defaults.PLAN_MAX_COARSENING):
        if triples <= defaults.PLAN_MAX_NONZEROS or grown_zones(site.at_interval(2.0 * interval)) is None:
            break                         # a zone with no open sample near it at the coarser step: this grid
        interval, triples = 2.0 * interval, triples // 4
    return interval, triples


def grown_zones(site: Site) -> tuple[Requirement, ...] | None:
    """``site``'s requirements with each polygon zone that holds no open sample of its grid grown to hold one,
    or None where one cannot be.

    Such a zone is grown (a round buffer) by the distance to the nearest open
    sample within a cell of it, so that it holds that sample; None when there
    is none that near (a zone a roof's width from open ground at this step).
    """
    grid, scene = site.grid, site.scene
    step = grid.interval
    roi = np.flatnonzero(site.roi_samples)
    out = []
    for req in scene.requirements:
        if not req.polygon or len(polygon_samples(grid, req.polygon, roi)):
            out.append(req)
            continue
        poly = shapely.Polygon(req.polygon)
        x0, y0, x1, y1 = poly.bounds
        near = polygon_samples(grid, ((x0 - step, y0 - step), (x1 + step, y0 - step), (x1 + step, y1 + step),
                                      (x0 - step, y1 + step)), roi)
        if not len(near):
            return None
        reach = float(shapely.distance(poly, shapely.points(grid.points[near, :2])).min())
        if reach > step:
            return None
        grown = poly.buffer(reach + GROW_MARGIN * step, quad_segs=8)
        out.append(dataclasses.replace(req, polygon=tuple(map(tuple, np.asarray(grown.exterior.coords)[:-1]))))
    return tuple(out)


def planning_site(site: Site, interval: float, candidates: Sequence[Candidate]) -> Site:
    """The site on a grid of step ``interval`` with the candidates installed (:meth:`Site.at_interval`) and
    its zones grown to hold a sample there (:func:`grown_zones`), or ``site`` at its own step.

    Raises
    ------
    UsageError
        A zone with no open sample within a cell of it at that step (:func:`planning_interval` never
        chooses such a step).
    """
    if interval == site.scene.interval:
        return site
    coarse = site.at_interval(interval, [c.camera for c in candidates])
    zones = grown_zones(coarse)
    if zones is None:
        raise UsageError(f"plan: a requirement zone has no open ground within {interval:g} m of it on a {interval:g} m "
                         f"grid; choose on a finer interval (the scene's is {site.scene.interval:g} m)")
    return dataclasses.replace(coarse, scene=dataclasses.replace(coarse.scene, requirements=zones))
