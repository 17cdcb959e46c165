"""Files a GIS opens: GeoJSON layers (RFC 7946) and GeoTIFF rasters, placed by the scene's frame.

* **GeoJSON** is WGS 84 longitude and latitude (RFC 7946 has no other CRS),
  with 8 decimals (about 1 mm), polygons wound by the right-hand rule
  (exteriors counter-clockwise). :func:`feature_collection` takes shapely
  geometries in the scene frame (metres) and projects them.
* **GeoTIFF** is in the scene's own CRS, north up: pixel (0, 0) is the ROI's
  north-west cell, each pixel one grid cell (``interval`` metres), so a cell
  of the raster overlays the same ground as the grid's cell. Rasters here are
  given as the grid holds them, row 0 at the south, and flipped on writing.

rasterio writes the GeoTIFF (GDAL inside); the JSON is written as text.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import shapely
from shapely.geometry import mapping

from ptz3d.errors import UsageError
from ptz3d.geo.frame import GeoFrame

DECIMALS = 8


def _rasterio():
    try:
        import rasterio
    except ImportError:
        raise UsageError("--format geotiff needs rasterio; install ptz3d with its geodata extra: "
                         "pip install 'ptz3d[geo]'") from None
    return rasterio


def to_lonlat(geom, frame: GeoFrame):
    """``geom`` (scene metres) in longitude and latitude, polygons wound as RFC 7946 asks."""
    out = shapely.transform(geom, lambda xy: np.column_stack(frame.to_lonlat(xy[:, 0], xy[:, 1])))
    return shapely.orient_polygons(out) if out.geom_type in ("Polygon", "MultiPolygon") else out


def _rounded(obj):
    if isinstance(obj, float):
        return round(obj, DECIMALS)
    if isinstance(obj, (list, tuple)):
        return [_rounded(v) for v in obj]
    return obj


def feature_collection(features: Iterable[tuple[Any, dict]], frame: GeoFrame, name: str) -> str:
    """The text of a GeoJSON FeatureCollection of (geometry in scene metres, properties) pairs."""
    out = []
    for geom, props in features:
        g = mapping(to_lonlat(geom, frame))
        out.append({"type": "Feature", "geometry": {"type": g["type"], "coordinates": _rounded(g["coordinates"])},
                    "properties": props})
    return json.dumps({"type": "FeatureCollection", "name": name, "features": out}, allow_nan=False) + "\n"


def write_geotiff(path: Path, bands: dict[str, np.ndarray], frame: GeoFrame, interval: float, nodata: int) -> None:
    """Bands of (ny, nx) integer rasters (row 0 south, as the grid holds them) as one GeoTIFF in ``frame.crs``.

    Each band is named (its description) by its key; cells equal to ``nodata`` are no data.
    """
    rasterio = _rasterio()
    from rasterio.transform import from_origin

    arrays = [np.asarray(a) for a in bands.values()]
    ny, nx = arrays[0].shape
    e0, n0 = frame.origin_crs
    profile = dict(driver="GTiff", width=nx, height=ny, count=len(arrays), dtype=arrays[0].dtype.name,
                   crs=frame.crs, transform=from_origin(e0, n0 + ny * interval, interval, interval), nodata=nodata,
                   compress="deflate")
    with rasterio.open(path, "w", **profile) as dst:
        for k, (name, a) in enumerate(zip(bands, arrays), start=1):
            dst.write(a[::-1], k)
            dst.set_band_description(k, name)


def cells_polygon(mask: np.ndarray, interval: float):
    """The union of the cells of ``mask`` (ny, nx; row 0 south) as a shapely (Multi)Polygon in scene metres."""
    _rasterio()
    from rasterio.features import shapes
    from rasterio.transform import from_origin

    mask = np.asarray(mask, dtype=bool)
    ny = mask.shape[0]
    polys = [shapely.geometry.shape(g) for g, v in shapes(mask[::-1].astype(np.uint8), mask=mask[::-1],
                                                            transform=from_origin(0.0, ny * interval, interval, interval))
             if v == 1]
    return shapely.union_all(polys) if polys else shapely.Polygon()
