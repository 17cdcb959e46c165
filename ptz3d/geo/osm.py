"""Read what ``scene from-osm`` needs from an OpenStreetMap extract or a GeoJSON file of building footprints.

OSM XML (``.osm``, ``.osm.bz2``) and PBF (``.osm.pbf``) are read by pyosmium:
it places every node, and assembles areas from closed ways and multipolygon
relations, holes included (libosmium's area assembler). Kept, with their tags,
in longitude and latitude (degrees, WGS 84):

* buildings: areas tagged ``building`` (``building=no`` aside);
* street lamps: nodes ``highway=street_lamp``;
* cameras: nodes ``man_made=surveillance`` (``surveillance=indoor`` aside);
* crossings: nodes ``highway=crossing``, ways ``footway=crossing`` or ``highway=crossing``;
* footways: ways ``highway=footway`` or ``highway=pedestrian`` (not crossings), and pedestrian areas:
  areas ``highway=pedestrian`` (a closed way with ``area=yes``, or a multipolygon);
* the count of other ``highway`` ways (an extract with neither buildings nor highways is refused).

A GeoJSON file (RFC 7946: longitude, latitude) gives buildings only: its
Polygon and MultiPolygon features, with their properties as tags
(``height``, ``levels`` or ``building:levels``, ``roof:levels``).

:meth:`MapData.within` keeps the elements that meet a box: a building that
crosses the box's edge is kept whole.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import box, shape
from shapely.geometry.base import BaseGeometry

from ptz3d.errors import UsageError

OSM_SUFFIXES = (".osm", ".osm.bz2", ".osm.gz", ".osm.pbf", ".pbf", ".osc")
GEOJSON_SUFFIXES = (".geojson", ".json")


@dataclasses.dataclass(frozen=True)
class Element:
    """One map element: ``id`` ("n123", "w45", "r6": node, way, relation), ``geometry`` (lon, lat), ``tags``."""

    id: str
    geometry: BaseGeometry
    tags: dict[str, str]


@dataclasses.dataclass
class MapData:
    """What an extract holds for ``scene from-osm`` (module header), and what could not be read.

    extent : (west, south, east, north) degrees: the extract's own box (its header), None where it gives none.
    repaired : polygons that were invalid and were mended (``shapely.make_valid``).
    broken : elements whose geometry could not be built (a node missing from the extract, an open ring).
    """

    source: Path
    buildings: list[Element] = dataclasses.field(default_factory=list)
    lamps: list[Element] = dataclasses.field(default_factory=list)
    cameras: list[Element] = dataclasses.field(default_factory=list)
    crossings: list[Element] = dataclasses.field(default_factory=list)
    footways: list[Element] = dataclasses.field(default_factory=list)
    highways: list[Element] = dataclasses.field(default_factory=list)    # every other highway way
    other_highways: int = 0
    extent: tuple[float, float, float, float] | None = None
    repaired: int = 0
    broken: int = 0

    def within(self, bbox: tuple[float, float, float, float]) -> "MapData":
        """The elements that meet ``bbox`` = (south, west, north, east) degrees; the counts of the whole file."""
        area = box(bbox[1], bbox[0], bbox[3], bbox[2])

        def meeting(group: list[Element]) -> list[Element]:
            return [e for e in group if e.geometry.intersects(area)]

        return dataclasses.replace(self, extent=(bbox[1], bbox[0], bbox[3], bbox[2]), buildings=meeting(self.buildings), lamps=meeting(self.lamps),
                                   cameras=meeting(self.cameras), crossings=meeting(self.crossings),
                                   footways=meeting(self.footways), other_highways=len(meeting(self.highways)),
                                   highways=meeting(self.highways))

    def bounds(self) -> tuple[float, float, float, float]:
        """(west, south, east, north) degrees: the extract's box, else that of every element kept."""
        if self.extent is not None:
            return self.extent
        geoms = [e.geometry for group in (self.buildings, self.lamps, self.cameras, self.crossings, self.footways, self.highways)
                 for e in group]
        return tuple(float(v) for v in shapely.total_bounds(geoms)) if geoms else (0.0, 0.0, 0.0, 0.0)


def kind_of(path: Path) -> str:
    """``"osm"`` or ``"geojson"`` by the file's name, else a UsageError naming the kinds it may be."""
    name = path.name.lower()
    if name.endswith(OSM_SUFFIXES):
        return "osm"
    if name.endswith(GEOJSON_SUFFIXES):
        return "geojson"
    raise UsageError(f"{path}: not an OSM extract (.osm, .osm.bz2, .osm.pbf) or a GeoJSON file (.geojson); "
                     "give one of those")


def read_map(path: str | Path) -> MapData:
    """The elements of the extract at ``path`` (module header)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such file; give an OSM extract or a GeoJSON file")
    data = MapData(path)
    if kind_of(path) == "osm":
        _read_osm(path, data)
    else:
        _read_geojson(path, data)
    data.other_highways = len(data.highways)
    return data


def _polygon(geom: BaseGeometry, data: MapData) -> BaseGeometry | None:
    """``geom`` as a valid (multi)polygon, mended if it must be (counted), or None if nothing of an area is left."""
    if not geom.is_valid:
        geom = shapely.make_valid(geom)
        data.repaired += 1
        if geom.geom_type == "GeometryCollection":
            polys = [g for g in geom.geoms if g.geom_type in ("Polygon", "MultiPolygon")]
            geom = shapely.union_all(polys) if polys else None
    if geom is None or geom.is_empty or geom.geom_type not in ("Polygon", "MultiPolygon") or geom.area <= 0:
        return None
    return geom


def _read_osm(path: Path, data: MapData) -> None:
    try:
        import osmium
    except ImportError:
        raise UsageError("scene from-osm needs pyosmium; install ptz3d with its geodata extra: "
                         "pip install 'ptz3d[geo]'") from None
    from shapely import wkb
    from shapely.geometry import LineString, Point

    factory = osmium.geom.WKBFactory()
    try:
        reader = osmium.io.Reader(str(path), osmium.osm.osm_entity_bits.NOTHING)
        head = reader.header().box()
        reader.close()
        if head.valid():
            data.extent = (head.bottom_left.lon, head.bottom_left.lat, head.top_right.lon, head.top_right.lat)
        for o in osmium.FileProcessor(str(path)).with_locations().with_areas():
            tags = {t.k: t.v for t in o.tags}
            if not tags:
                continue
            if o.is_area():
                is_building = tags.get("building", "no") != "no"
                # A closed highway=pedestrian way is a loop of street unless area=yes (OSM's rule).
                is_pedestrian = tags.get("highway") == "pedestrian" and (not o.from_way() or tags.get("area") == "yes")
                if not (is_building or is_pedestrian):
                    continue
                ident = ("w" if o.from_way() else "r") + str(o.orig_id())
                try:
                    geom = _polygon(wkb.loads(factory.create_multipolygon(o), hex=True), data)
                except (RuntimeError, osmium.InvalidLocationError):
                    geom = None
                if geom is None:
                    data.broken += 1
                else:
                    (data.buildings if is_building else data.footways).append(Element(ident, geom, tags))
            elif o.is_node():
                kept = (data.lamps if tags.get("highway") == "street_lamp" else
                        data.cameras if tags.get("man_made") == "surveillance" and tags.get("surveillance") != "indoor"
                        else data.crossings if tags.get("highway") == "crossing" else None)
                if kept is not None and o.location.valid():
                    kept.append(Element(f"n{o.id}", Point(o.location.lon, o.location.lat), tags))
            elif o.is_way() and "highway" in tags:
                crossing = tags.get("footway") == "crossing" or tags.get("highway") == "crossing"
                footway = tags["highway"] in ("footway", "pedestrian") and tags.get("area") != "yes"
                try:
                    line = LineString([(n.lon, n.lat) for n in o.nodes])
                except (osmium.InvalidLocationError, ValueError):
                    data.broken += 1
                    continue
                group = data.crossings if crossing else data.footways if footway else data.highways
                group.append(Element(f"w{o.id}", line, tags))
    except RuntimeError as e:          # libosmium's parse errors: not OSM, or a damaged file
        raise UsageError(f"{path}: not a readable OSM extract ({str(e).splitlines()[0]}); "
                         "give an OSM XML or PBF file") from None


def _read_geojson(path: Path, data: MapData) -> None:
    try:
        doc: Any = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise UsageError(f"{path}: not GeoJSON ({e}); give a GeoJSON FeatureCollection of building footprints") from None
    features = doc.get("features") if isinstance(doc, dict) and doc.get("type") == "FeatureCollection" else None
    if not isinstance(features, list):
        raise UsageError(f"{path}: not a GeoJSON FeatureCollection; give one of building footprints")
    for k, f in enumerate(features):
        geometry = f.get("geometry") if isinstance(f, dict) else None
        if not isinstance(geometry, dict) or geometry.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        try:
            geom = _polygon(shape(geometry), data)
        except (ValueError, TypeError, AttributeError, IndexError):
            geom = None
        if geom is None:
            data.broken += 1
            continue
        props = f.get("properties") or {}
        tags = {str(key): str(v) for key, v in props.items() if v is not None} if isinstance(props, dict) else {}
        if "levels" in tags and "building:levels" not in tags:
            tags["building:levels"] = tags["levels"]
        ident = str(f.get("id", tags.get("id", f"f{k}")))
        data.buildings.append(Element(ident, geom, tags))
