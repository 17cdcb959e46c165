"""A scene's place on the Earth: its projected CRS and the geographic position of its origin.

A scene from a map (``ptz3d scene from-osm``) keeps ``[scene] crs`` (a
projected CRS in metres, the site's UTM zone by default) and ``geo_origin``
(the longitude and latitude of the scene's (0, 0), the ROI's south-west
corner). The scene's x and y are then that CRS's easting and northing less
the origin's: x east and y north along the CRS's grid, metres, as DESIGN.md
section 3 has them. Grid north is not true north away from the zone's
central meridian (by 1.3 degrees in Helsinki), so a compass bearing becomes
a pan through :meth:`GeoFrame.pan_of_bearing`, not 90 degrees less it.

pyproj does the projections (``always_xy``: longitude first, as GeoJSON).
"""

from __future__ import annotations

import dataclasses
import math
from functools import cached_property

import numpy as np

from ptz3d.errors import UsageError

BEARING_STEP_M = 10.0     # how far along a bearing the pan is measured: short, so grid and true lines agree


def _pyproj():
    try:
        import pyproj
    except ImportError:
        raise UsageError("a scene with a crs needs pyproj; install ptz3d with its geodata extra: "
                         "pip install 'ptz3d[geo]'") from None
    return pyproj


def projected_crs(text: str):
    """The pyproj CRS of ``text`` ("EPSG:32635", a WKT or PROJ string); ValueError naming why when it is not a
    projected CRS in metres."""
    pyproj = _pyproj()
    try:
        crs = pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError:
        raise ValueError(f"{text!r} is not a CRS that pyproj knows; give one like \"EPSG:32635\"") from None
    if not crs.is_projected:
        raise ValueError(f"{text!r} is not a projected CRS; give one in metres, for example the site's UTM zone")
    unit = crs.axis_info[0].unit_name if crs.axis_info else ""
    if unit not in ("metre", "meter"):
        raise ValueError(f"{text!r} has its axes in {unit or 'no unit'}, not metres; give a CRS in metres")
    return crs


def utm_crs(lon: float, lat: float) -> str:
    """The EPSG code of the WGS 84 UTM zone of a point, as "EPSG:326zz" (north) or "EPSG:327zz" (south)."""
    zone = min(int((lon + 180.0) // 6.0) + 1, 60)
    return f"EPSG:{(32600 if lat >= 0 else 32700) + zone}"


@dataclasses.dataclass(frozen=True)
class GeoFrame:
    """The scene's frame on the Earth: ``crs`` and ``origin`` = (longitude, latitude) of its (0, 0), degrees."""

    crs: str
    origin: tuple[float, float]

    @cached_property
    def _to_crs(self):
        pyproj = _pyproj()
        return pyproj.Transformer.from_crs("EPSG:4326", projected_crs(self.crs), always_xy=True)

    @cached_property
    def _from_crs(self):
        pyproj = _pyproj()
        return pyproj.Transformer.from_crs(projected_crs(self.crs), "EPSG:4326", always_xy=True)

    @cached_property
    def origin_crs(self) -> tuple[float, float]:
        """The origin's easting and northing in ``crs``, metres."""
        e, n = self._to_crs.transform(*self.origin)
        return float(e), float(n)

    def to_local(self, lon, lat) -> tuple[np.ndarray, np.ndarray]:
        """Scene x, y (metres) of longitudes and latitudes (degrees)."""
        e, n = self._to_crs.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        e0, n0 = self.origin_crs
        return np.asarray(e) - e0, np.asarray(n) - n0

    def to_lonlat(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Longitudes and latitudes (degrees) of scene x, y (metres)."""
        e0, n0 = self.origin_crs
        lon, lat = self._from_crs.transform(np.asarray(x, dtype=float) + e0, np.asarray(y, dtype=float) + n0)
        return np.asarray(lon), np.asarray(lat)

    def to_crs(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Eastings and northings in ``crs`` of scene x, y."""
        e0, n0 = self.origin_crs
        return np.asarray(x, dtype=float) + e0, np.asarray(y, dtype=float) + n0

    def bearing_of_pan(self, x: float, y: float, pan: float) -> float:
        """The compass bearing (degrees clockwise from true north, in [0, 360)) of a pan (radians) seen from scene
        (x, y): the inverse of :meth:`pan_of_bearing`."""
        lon, lat = self.to_lonlat([x, x + BEARING_STEP_M * math.cos(pan)], [y, y + BEARING_STEP_M * math.sin(pan)])
        azimuth, _, _ = _pyproj().Geod(ellps="WGS84").inv(lon[0], lat[0], lon[1], lat[1])
        bearing = float(azimuth) % 360.0
        return 0.0 if bearing > 360.0 - 1e-9 else bearing       # north is 0, not 359.9999999999

    def pan_of_bearing(self, lon: float, lat: float, bearing_deg: float) -> float:
        """The pan (radians, counter-clockwise from scene +x) of a compass bearing (degrees clockwise from true
        north) seen from (lon, lat): the scene direction to a point ``BEARING_STEP_M`` along the geodesic."""
        lon2, lat2, _ = _pyproj().Geod(ellps="WGS84").fwd(lon, lat, bearing_deg, BEARING_STEP_M)
        x, y = self.to_local([lon, lon2], [lat, lat2])
        return math.atan2(float(y[1] - y[0]), float(x[1] - x[0])) % (2.0 * math.pi)
