"""Geodata: a scene's place on the Earth (:mod:`~ptz3d.geo.frame`), OpenStreetMap tags read as numbers
(:mod:`~ptz3d.geo.tags`), OSM extracts and GeoJSON footprints read (:mod:`~ptz3d.geo.osm`), and a scene built
from them (:mod:`~ptz3d.geo.from_osm`, ``ptz3d scene from-osm``).

The files layer of DESIGN.md: pyosmium, pyproj and shapely are imported where they are used, so that a
scene without a ``crs`` needs none of the ``ptz3d[geo]`` extra.
"""
