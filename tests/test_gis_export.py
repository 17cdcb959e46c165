"""``ptz3d export --format geojson|geotiff``, read back by GDAL (pyogrio, rasterio) as a GIS reads them: camera
points back on their OSM nodes within 1 cm, covered cells where the grid has them within half a cell."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

pytest.importorskip("osmium")
pyproj = pytest.importorskip("pyproj")
pyogrio = pytest.importorskip("pyogrio")
rasterio = pytest.importorskip("rasterio")

from ptz3d.cli import main  # noqa: E402
from ptz3d.control import Problem  # noqa: E402
from ptz3d.files.scene_file import read_scene  # noqa: E402
from ptz3d.site import Site  # noqa: E402

from test_from_osm import _frame, _osm_xml  # noqa: E402


@pytest.fixture(scope="module")
def osm_scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("gis")
    src = d / "yard.osm"
    src.write_text(_osm_xml(_frame()), encoding="utf-8")
    assert main(["scene", "from-osm", str(src), "--interval", "1", "-o", str(d / "yard.toml")]) == 0
    return d, src


def _osm_nodes(src):
    import osmium

    return {f"cam-n{o.id}": (o.location.lon, o.location.lat, dict(o.tags))
            for o in osmium.FileProcessor(str(src), osmium.osm.NODE) if o.tags.get("man_made") == "surveillance"}


def test_geojson_layers_read_by_gdal_put_the_cameras_back_on_their_nodes(osm_scene, tmp_path, capsys):
    d, src = osm_scene
    out = tmp_path / "gis"
    assert main(["export", str(d / "yard.toml"), "--format", "geojson", "-o", str(out)]) == 0
    names = ("cameras", "footprints", "coverage", "requirements")
    assert sorted(p.name for p in out.iterdir() if p.suffix == ".geojson") == sorted(f"{n}.geojson" for n in names)
    for name in names:
        info = pyogrio.read_info(out / f"{name}.geojson")
        assert info["crs"] == "EPSG:4326" and info["features"] > 0, name
    meta, _, geometry, fields = pyogrio.raw.read(out / "cameras.geojson")
    columns = dict(zip(meta["fields"], fields))
    points = shapely.from_wkb(geometry)
    nodes, geod = _osm_nodes(src), pyproj.Geod(ellps="WGS84")
    moved = 0
    for name, p, bearing in zip(columns["name"], points, columns["bearing_deg"]):
        lon, lat, tags = nodes[name]
        _, _, dist = geod.inv(lon, lat, p.x, p.y)
        if tags.get("camera:mount") == "wall":   # mapped on the outline, moved to an open cell: within 2 cells
            moved += 1
            assert dist < 2.5
            continue
        assert dist < 0.01, name                 # back on its OSM node within 1 cm
        if "camera:direction" in tags:           # through pan and back to a compass bearing
            assert bearing == pytest.approx(float(tags["camera:direction"]), abs=1e-6)
    assert moved == 1
    # Requirements carry their shares; a footprint its area.
    reqs = json.loads((out / "requirements.geojson").read_text())
    assert {f["properties"]["level"] for f in reqs["features"]} == {"recognise", "observe"}
    assert all(0.0 <= f["properties"]["share"] <= 1.0 for f in reqs["features"])


def test_a_covered_cell_of_the_geotiff_lies_where_the_grid_has_it(osm_scene, tmp_path):
    d, _ = osm_scene
    out = tmp_path / "tif"
    assert main(["export", str(d / "yard.toml"), "--format", "geotiff", "-o", str(out)]) == 0
    scene = read_scene(d / "yard.toml")
    site = Site.from_scene(scene)
    counts = site.grid.to_raster(Problem(site).coverage(scene.cameras).counts, 0)      # row 0 south
    with rasterio.open(out / "coverage.tif") as tif:
        assert tif.crs.to_string() == scene.crs and tif.descriptions == ("cameras", "dori")
        band, levels, transform = tif.read(1), tif.read(2), tif.transform
    rows, cols = np.nonzero((band > 0) & (band != 255))
    assert len(rows) > 20
    e, n = rasterio.transform.xy(transform, rows, cols)                 # pixel centres, in the scene's CRS
    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", scene.crs, always_xy=True).transform(*scene.geo_origin)
    x, y = np.asarray(e) - e0, np.asarray(n) - n0
    r, c = np.floor(y / scene.interval).astype(int), np.floor(x / scene.interval).astype(int)
    # Each covered pixel's centre falls in a covered grid cell, within half a cell of that cell's centre.
    assert (counts[r, c] > 0).all()
    assert np.abs(x - (c + 0.5) * scene.interval).max() < 0.5 * scene.interval
    assert np.abs(y - (r + 0.5) * scene.interval).max() < 0.5 * scene.interval
    assert int((counts > 0).sum()) == len(rows)
    assert set(np.unique(levels[(band > 0) & (band != 255)])) <= {1, 2, 3, 4}


def test_a_scene_without_a_crs_is_refused_in_one_line(tmp_path, capsys):
    for fmt in ("geojson", "geotiff"):
        assert main(["export", "assets/intersection.toml", "--format", fmt, "-o", str(tmp_path / fmt)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "add crs = " in err and "geo_origin" in err
        assert not (tmp_path / fmt).exists()


def test_an_unknown_crs_in_a_scene_file_is_refused_naming_the_field(tmp_path, capsys):
    text = "version = 1\n[scene]\nname = \"x\"\nsize = [10.0, 10.0]\ninterval = 1.0\ncrs = \"EPSG:999999\"\ngeo_origin = [24.9, 60.1]\n"
    path = tmp_path / "x.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["scene", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "scene.crs" in err and "is not a CRS that pyproj knows" in err
