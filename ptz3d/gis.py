"""A design as a GIS opens it: the cameras, their footprints, the covered ground and the requirements as
GeoJSON layers, and the coverage and DORI levels as a GeoTIFF (``ptz3d export --format geojson|geotiff``).

Every layer is of one pointing of the scene's cameras on its site, in the
scene's frame (:class:`~ptz3d.geo.frame.GeoFrame`), written by
:mod:`ptz3d.geo.gis_files`:

* ``cameras.geojson``: a point per camera at its mount, with ``name``,
  ``pan_deg`` (the scene's: counter-clockwise from grid east), ``bearing_deg``
  (a compass bearing, clockwise from true north, as a map shows it),
  ``tilt_deg``, ``zoom``, ``height_m``, ``fixed`` and the DORI distances
  ``detect_m`` ... ``identify_m`` (:func:`ptz3d.dori.dori_distances`);
* ``footprints.geojson``: each camera's ground footprint at ``rho_min``,
  occlusion ignored (:func:`ptz3d.camera.footprint_polygon`), with its area;
* ``coverage.geojson``: per DORI level, the union of the ground cells that
  get it or better, occlusion counted (:func:`ptz3d.dori.site_dori_levels`),
  with its area and its share of the ground;
* ``requirements.geojson``: each requirement's area (its polygon; the ROI for
  one over the whole ROI; the pedestrians as points) with its level, share
  and whether it is met (:meth:`Problem.requirement_score`);
* ``coverage.tif``: band ``cameras`` (how many cameras cover each cell) and
  band ``dori`` (the best level: 0 none, 1 detect ... 4 identify), 255 off
  the ground.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPoint, MultiPolygon, Point, box

from ptz3d.camera import PTZCamera, footprint_polygon
from ptz3d.control import Problem
from ptz3d.dori import DORI_LEVELS, DORI_NAMES, dori_distances, site_dori_levels
from ptz3d.errors import UsageError
from ptz3d.geo.frame import GeoFrame
from ptz3d.geo.gis_files import cells_polygon, feature_collection, write_geotiff

NODATA = 255
LAYERS = ("cameras", "footprints", "coverage", "requirements")


def scene_frame(scene, flag: str) -> GeoFrame:
    """The scene's frame, or a UsageError saying how to give the scene one."""
    if scene.crs is None:
        raise UsageError(f"{scene.source}: scene.crs: the scene is not placed on the Earth, so {flag} cannot place it; "
                         "add crs = \"EPSG:...\" (a projected CRS in metres) and geo_origin = [lon, lat] of its (0, 0) "
                         "to [scene], or build the scene with ptz3d scene from-osm")
    return GeoFrame(scene.crs, tuple(scene.geo_origin))


def _levels_raster(problem: Problem, cameras: Sequence[PTZCamera]) -> np.ndarray:
    """(ny, nx) uint8 best DORI level of each cell, NODATA off the ground (:func:`site_dori_levels`: at 25 px/m,
    on the site's own grid, which its detection site shares)."""
    return problem.site.grid.to_raster(site_dori_levels(problem.site, cameras).astype(np.uint8), NODATA).astype(np.uint8)


def geojson_layers(problem: Problem, cameras: Sequence[PTZCamera], frame: GeoFrame) -> dict[str, str]:
    """The text of each GeoJSON layer (module header), by file name."""
    site, scene = problem.site, problem.site.scene
    cams = []
    for cam in cameras:
        x, y, z = cam.position
        dori = {f"{k}_m": round(v, 3) for k, v in dori_distances(cam).items()}
        props = {"name": cam.name, "pan_deg": round(math.degrees(cam.pan), 6),
                 "bearing_deg": round(frame.bearing_of_pan(x, y, cam.pan), 6) % 360.0, "tilt_deg": round(math.degrees(cam.tilt), 6),
                 "zoom": cam.zoom, "height_m": z, "fixed": cam.fixed} | dori
        cams.append((Point(x, y), props))
    prints = []
    for cam in cameras:
        poly = footprint_polygon(cam, problem.rho_min)
        if not poly.is_empty:
            prints.append((poly, {"name": cam.name, "area_m2": round(poly.area, 3), "rho_min": problem.rho_min}))
    levels = _levels_raster(problem, cameras)
    ground = levels != NODATA
    cell = site.grid.interval
    cover = []
    for k, name in enumerate(DORI_NAMES[1:], start=1):
        mask = ground & (levels >= k)
        if mask.any():
            area = float(mask.sum()) * cell ** 2
            poly = cells_polygon(mask, cell)       # one geometry type per layer, as GIS layers want
            cover.append((poly if poly.geom_type == "MultiPolygon" else MultiPolygon([poly]),
                          {"level": name, "px_per_m": DORI_LEVELS[name], "area_m2": area,
                           "share_of_ground": float(mask.sum() / ground.sum())}))
    report = problem.requirement_score(cameras)
    reqs = []
    for r, share, met, n in zip(report.requirements, report.shares, report.met, report.samples):
        geom = (shapely.Polygon(r.polygon) if r.polygon else
                MultiPoint([p.position for p in scene.pedestrians]) if r.pedestrians else box(0.0, 0.0, *scene.size))
        reqs.append((geom, {"name": r.name, "level": r.level, "px_per_m": r.px_per_m, "weight": r.weight,
                            "min_share": r.min_share, "samples": int(n), "share": float(share), "met": bool(met),
                            "area": r.area}))
    return {f"{name}.geojson": feature_collection(features, frame, f"{scene.name} {name}")
            for name, features in zip(LAYERS, (cams, prints, cover, reqs))}


def write_coverage_tiff(path, problem: Problem, cameras: Sequence[PTZCamera], frame: GeoFrame) -> None:
    """``coverage.tif`` (module header) at ``path``."""
    grid = problem.site.grid
    counts = grid.to_raster(np.minimum(problem.coverage(cameras).counts, NODATA - 1).astype(np.uint8), NODATA)
    write_geotiff(path, {"cameras": counts.astype(np.uint8), "dori": _levels_raster(problem, cameras)},
                  frame, grid.interval, NODATA)
