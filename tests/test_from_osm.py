"""``ptz3d scene from-osm``: tags read by hand, the frame's round trip, a hand-built extract whose areas and
positions are known, the shared extracts, and each class of bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

pytest.importorskip("osmium")
pytest.importorskip("pyproj")

from ptz3d.cli import main  # noqa: E402
from ptz3d.files.scene_file import read_scene  # noqa: E402
from ptz3d.geo.frame import GeoFrame, utm_crs  # noqa: E402
from ptz3d.geo.from_osm import BUILDING_HEIGHT_M, LAMP_HEIGHT_M, MapOptions, scene_from_map  # noqa: E402
from ptz3d.geo.osm import read_map  # noqa: E402
from ptz3d.geo.tags import read_count, read_direction, read_length  # noqa: E402
from ptz3d.mesh import load_mesh  # noqa: E402

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
CRS = "EPSG:32635"                       # UTM 35N, central Helsinki's zone
ORIGIN_EN = (385000.0, 6672000.0)        # the hand-built extract's south-west corner, in it


@pytest.mark.parametrize("text, value, how", [
    ("12", 12.0, "plain"), ("12.5", 12.5, "plain"), ("12,5", 12.5, "plain"), ("12 m", 12.0, "unit"),
    ("12m", 12.0, "unit"), ("40 ft", 12.192, "unit"), ("12'6\"", 3.81, "unit"), ("10;12", 12.0, "list"),
    ("tall", None, "unreadable"), ("12 parsecs", None, "unreadable"), ("-3", None, "unreadable"),
    (None, None, "missing"), ("", None, "missing")])
def test_lengths_read_by_hand(text, value, how):
    r = read_length(text)
    assert r.how == how
    assert r.value == (None if value is None else pytest.approx(value, abs=1e-9))


def test_counts_and_directions_by_hand():
    assert read_count("3;4") == (4.0, "list")
    assert read_count("2.5") == (2.5, "plain")
    assert read_count("three").how == "unreadable"
    assert read_direction("NE") == (45.0, "unit")
    assert read_direction("370") == (10.0, "plain")
    assert read_direction("left").how == "unreadable"


def test_the_utm_zone_of_a_point():
    assert utm_crs(24.94, 60.17) == "EPSG:32635"
    assert utm_crs(-122.3, 37.8) == "EPSG:32610"
    assert utm_crs(151.2, -33.9) == "EPSG:32756"


def _frame() -> GeoFrame:
    import pyproj

    lon, lat = pyproj.Transformer.from_crs(CRS, "EPSG:4326", always_xy=True).transform(*ORIGIN_EN)
    return GeoFrame(CRS, (float(lon), float(lat)))


def test_the_frame_goes_there_and_back_within_a_millimetre():
    frame = _frame()
    x, y = np.array([0.0, 123.4, 900.0]), np.array([0.0, 56.7, 1600.0])
    lon, lat = frame.to_lonlat(x, y)
    bx, by = frame.to_local(lon, lat)
    np.testing.assert_allclose(bx, x, atol=1e-3)
    np.testing.assert_allclose(by, y, atol=1e-3)
    np.testing.assert_allclose(frame.to_crs(x, y)[0], x + ORIGIN_EN[0], atol=1e-6)


def test_a_compass_bearing_becomes_a_pan_through_the_grid_convergence():
    # UTM 35's central meridian is 27 E, a straight grid line. The meridian through 24.94 E, west of it,
    # runs towards it going north (meridians meet at the pole), so true north points east of grid north
    # by about (27 - 24.94) * sin(60.17) = 1.79 degrees: its pan, counter-clockwise from grid east, is
    # 90 - 1.79. True east is as far below 0.
    frame = GeoFrame(CRS, (24.93, 60.16))
    gamma = (27.0 - 24.94) * math.sin(math.radians(60.17))
    assert math.degrees(frame.pan_of_bearing(24.94, 60.17, 0.0)) == pytest.approx(90.0 - gamma, abs=0.02)
    assert math.degrees(frame.pan_of_bearing(24.94, 60.17, 90.0)) == pytest.approx(360.0 - gamma, abs=0.02)


# --------------------------------------------------------------------------
# a hand-built extract: every area, height and position known in the scene frame (metres)
# --------------------------------------------------------------------------

OUTER, HOLE = [(20, 20), (40, 20), (40, 30), (20, 30)], [(22, 22), (26, 22), (26, 26), (22, 26)]   # 200 - 16 m^2
TALL = [(60, 20), (70, 20), (70, 35), (60, 35)]          # 150 m^2, 4 levels + 1 roof level: 15 m
SHED = [(60, 50), (66, 50), (66, 56), (60, 56)]          # 36 m^2, height=tall: the 9 m default
NODES = {"lamp": (10, 10), "lamp8": (50, 60), "dome": (80, 10), "fixed": (85, 60), "unknown": (90, 70),
         "wall": (30, 29.5), "crossing": (50, 10), "foot_a": (5, 70), "foot_b": (45, 70)}


def _osm_xml(frame: GeoFrame, outer=OUTER, tall_height: str | None = None) -> str:
    ids, lines = {}, []

    def node(key, xy, tags=()):
        ids[key] = 100 + len(ids)
        lon, lat = frame.to_lonlat(*xy)
        body = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags)
        lines.append(f'<node id="{ids[key]}" version="1" lat="{float(lat):.9f}" lon="{float(lon):.9f}">{body}</node>')

    def ring(name, pts):
        for k, p in enumerate(pts):
            node(f"{name}{k}", p)
        return [ids[f"{name}{k}"] for k in range(len(pts))]

    lon0, lat0 = frame.to_lonlat(0.0, 0.0)
    lon1, lat1 = frame.to_lonlat(100.0, 80.0)
    head = f'<bounds minlat="{float(lat0):.9f}" minlon="{float(lon0):.9f}" maxlat="{float(lat1):.9f}" maxlon="{float(lon1):.9f}"/>'
    o, h, t, s = ring("o", outer), ring("h", HOLE), ring("t", TALL), ring("s", SHED)
    node("lamp", NODES["lamp"], [("highway", "street_lamp")])
    node("lamp8", NODES["lamp8"], [("highway", "street_lamp"), ("height", "8")])
    node("dome", NODES["dome"], [("man_made", "surveillance"), ("camera:type", "dome"), ("camera:direction", "90"),
                                 ("height", "5")])
    node("fixed", NODES["fixed"], [("man_made", "surveillance"), ("camera:direction", "0")])
    node("unknown", NODES["unknown"], [("man_made", "surveillance")])
    node("wall", NODES["wall"], [("man_made", "surveillance"), ("camera:type", "dome"), ("camera:mount", "wall")])
    node("crossing", NODES["crossing"], [("highway", "crossing")])
    node("foot_a", NODES["foot_a"])
    node("foot_b", NODES["foot_b"])

    def way(wid, refs, tags=()):
        nds = "".join(f'<nd ref="{r}"/>' for r in refs)
        body = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags)
        lines.append(f'<way id="{wid}" version="1">{nds}{body}</way>')

    way(10, o + o[:1])
    way(11, h + h[:1])
    way(12, t + t[:1], [("building", "yes"), ("building:levels", "4"), ("roof:levels", "1")]
        + ([("height", tall_height)] if tall_height else []))
    way(13, s + s[:1], [("building", "shed"), ("height", "tall")])
    way(14, [ids["foot_a"], ids["foot_b"]], [("highway", "footway")])
    lines.append('<relation id="20" version="1"><member type="way" ref="10" role="outer"/>'
                 '<member type="way" ref="11" role="inner"/><tag k="type" v="multipolygon"/>'
                 '<tag k="building" v="yes"/><tag k="height" v="12 m"/></relation>')
    return "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\">" + head + "\n".join(lines) + "</osm>\n"


@pytest.fixture(scope="module")
def hand_extract(tmp_path_factory):
    path = tmp_path_factory.mktemp("osm") / "yard.osm"
    path.write_text(_osm_xml(_frame()), encoding="utf-8")
    return path


def test_the_hand_built_extract_becomes_the_scene_it_describes(hand_extract):
    built = scene_from_map(read_map(hand_extract), "yard")
    scene, frame = built.scene, _frame()
    # The lon/lat box is a little slanted in the grid: its corners, projected, span 100 x 80 m and up to
    # tan(1.8 degrees of convergence) times the other side more.
    slant = math.tan(math.radians(1.8))
    assert scene.crs == CRS
    assert 100.0 - 1e-6 <= scene.size[0] <= 100.0 + 80.0 * slant and 80.0 - 1e-6 <= scene.size[1] <= 80.0 + 100.0 * slant
    assert scene.geo_origin == pytest.approx(frame.origin, abs=1e-7)          # OSM keeps 7 decimals (1 cm)
    # Footprints: the real polygons, the hole included; OSM's 1e-7 degree grid moves a corner by < 1 cm.
    assert built.footprints["r20"].area == pytest.approx(200.0 - 16.0, rel=1e-3)
    assert built.footprints["w12"].area == pytest.approx(150.0, rel=1e-3)
    assert built.counts["building heights read from a unit"] == 1          # "12 m"
    assert built.counts["building heights from levels"] == 1               # (4 + 1) x 3 m
    assert built.counts["building heights unreadable"] == 1                # "tall": the default
    # Mounts: the lamps where they stand, 6 m by default.
    by_place = sorted((m.ground, m.height) for m in scene.mounts)
    assert by_place[0][0] == pytest.approx(NODES["lamp"], abs=0.01) and by_place[0][1] == LAMP_HEIGHT_M
    assert by_place[1][0] == pytest.approx(NODES["lamp8"], abs=0.01) and by_place[1][1] == 8.0
    # Cameras: the dome (PTZ, pan east less the convergence), the fixed one (pinned, looking north),
    # the wall dome moved to an open cell; the one with no type and no direction left out.
    cams = {c.position[:2]: c for c in scene.cameras}
    assert len(cams) == 3 and built.counts["cameras without a type or a direction left out"] == 1
    dome = next(c for xy, c in cams.items() if np.allclose(xy, NODES["dome"], atol=0.01))
    assert not dome.fixed and dome.position[2] == 5.0
    assert math.degrees(dome.pan) == pytest.approx(360.0 - 1.8, abs=0.2)
    fixed = next(c for xy, c in cams.items() if np.allclose(xy, NODES["fixed"], atol=0.01))
    assert fixed.fixed and math.degrees(fixed.pan) == pytest.approx(90.0 - 1.8, abs=0.2)
    assert fixed.with_ptz(pan=0.0) is fixed and fixed.tilt_range == (fixed.tilt, fixed.tilt)
    wall = next(c for c in scene.cameras if c not in (dome, fixed))
    x, y = wall.position[:2]
    assert (x / 2.0) % 1.0 == pytest.approx(0.5) and (y / 2.0) % 1.0 == pytest.approx(0.5)     # a cell centre
    assert not shapely.Point(x, y).within(built.footprints["r20"]) and math.dist((x, y), NODES["wall"]) < 2.5
    assert wall.position[2] == 4.0                                          # camera:mount=wall
    # Requirements: the crossing node's 16-gon of radius 3 m, the footway's 40 m x 2 m strip.
    reqs = {r.name.split("-")[0]: r for r in scene.requirements}
    assert reqs["crossing"].level == "recognise"
    # A regular 16-gon of circumradius r: (16 / 2) r^2 sin(360 / 16 degrees).
    assert shapely.Polygon(reqs["crossing"].polygon).area == pytest.approx(8 * 9.0 * math.sin(math.radians(22.5)), rel=1e-3)
    assert reqs["footway"].level == "observe"
    assert shapely.Polygon(reqs["footway"].polygon).area == pytest.approx(80.0, rel=1e-3)


def test_the_written_mesh_holds_every_footprint_at_its_height(hand_extract, tmp_path, capsys):
    out = tmp_path / "yard.toml"
    assert main(["scene", "from-osm", str(hand_extract), "-o", str(out)]) == 0
    scene = read_scene(out)
    assert scene.crs == CRS and scene.mesh == (tmp_path / "yard.glb").resolve()
    mesh = load_mesh(scene.mesh, scene.up, scene.units, scene.origin)
    normals, areas, z = mesh.face_normals, mesh.area_faces, mesh.triangles_center[:, 2]
    # The footprints are the faces looking down; the roofs those looking up, at each building's height.
    assert areas[normals[:, 2] < -0.99].sum() == pytest.approx(184.0 + 150.0 + 36.0, rel=1e-3)
    for height, area in ((12.0, 184.0), (15.0, 150.0), (BUILDING_HEIGHT_M, 36.0)):
        assert areas[(normals[:, 2] > 0.99) & np.isclose(z, height)].sum() == pytest.approx(area, rel=1e-3)
    assert main(["scene", "check", str(out)]) == 0
    assert "valid scene 'yard'" in capsys.readouterr().out


def test_geojson_footprints_with_levels(tmp_path):
    frame = _frame()
    lon, lat = frame.to_lonlat(*np.array(OUTER + OUTER[:1], dtype=float).T)
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "id": "b1", "properties": {"levels": 4},
         "geometry": {"type": "Polygon", "coordinates": [[[float(a), float(b)] for a, b in zip(lon, lat)]]}}]}
    path = tmp_path / "footprints.geojson"
    path.write_text(json.dumps(doc), encoding="utf-8")
    built = scene_from_map(read_map(path), "fp", MapOptions(interval=1.0))
    assert built.footprints["b1"].area == pytest.approx(200.0, rel=1e-6)
    assert built.mesh.bounds[1][2] == pytest.approx(12.0)
    assert built.scene.requirements == () and built.scene.cameras == ()


# --------------------------------------------------------------------------
# bad input: one line and exit 2 each, nothing written
# --------------------------------------------------------------------------

def _refused(capsys, tmp_path, args, match):
    out = tmp_path / "out.toml"
    assert main(["scene", "from-osm", *map(str, args), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and match in err, err
    assert not out.exists() and not out.with_suffix(".glb").exists()


def test_a_file_that_is_neither_osm_nor_geojson_is_refused(tmp_path, capsys):
    text = tmp_path / "notes.txt"
    text.write_text("hello", encoding="utf-8")
    _refused(capsys, tmp_path, [text], "not an OSM extract (.osm, .osm.bz2, .osm.pbf) or a GeoJSON file")
    fake = tmp_path / "fake.osm"
    fake.write_text("this is not xml", encoding="utf-8")
    _refused(capsys, tmp_path, [fake], "not a readable OSM extract")


def test_an_extract_with_no_building_and_no_highway_is_refused(tmp_path, capsys):
    empty = tmp_path / "empty.osm"
    empty.write_text('<?xml version="1.0"?><osm version="0.6"><node id="1" version="1" lat="60.1" lon="24.9">'
                     '<tag k="amenity" v="bench"/></node></osm>', encoding="utf-8")
    _refused(capsys, tmp_path, [empty], "holds no building and no highway")


def test_a_bbox_outside_the_data_is_refused(hand_extract, tmp_path, capsys):
    _refused(capsys, tmp_path, [hand_extract, "--bbox", "10,10,10.01,10.01"], "lies outside the data")


def test_a_crs_pyproj_does_not_know_is_refused(hand_extract, tmp_path, capsys):
    _refused(capsys, tmp_path, [hand_extract, "--crs", "EPSG:999999"], "is not a CRS that pyproj knows")


def test_a_height_above_1000_m_is_refused_with_the_element(tmp_path, capsys):
    path = tmp_path / "tower.osm"
    path.write_text(_osm_xml(_frame(), tall_height="1200"), encoding="utf-8")
    _refused(capsys, tmp_path, [path], "w12: height='1200' is 1200 m, above 1000 m")


# --------------------------------------------------------------------------
# the shared extracts
# --------------------------------------------------------------------------

HELSINKI_BOX = (60.1680, 24.9400, 60.1710, 24.9460)      # S, W, N, E: about 330 x 330 m of the centre


@pytest.mark.realdata
@pytest.mark.slow
def test_helsinki_centre_holds_every_building_lamp_and_a_ptz_camera(tmp_path, capsys):
    if not REALDATA.is_dir():
        pytest.skip("../shared/realdata is absent")
    import osmium
    import pyproj

    src = REALDATA / "helsinki.osm.pbf"
    out = tmp_path / "helsinki.toml"
    assert main(["scene", "from-osm", str(src), "--bbox", ",".join(map(str, HELSINKI_BOX)), "-o", str(out)]) == 0
    assert main(["scene", "check", str(out)]) == 0
    capsys.readouterr()
    scene = read_scene(out)
    assert scene.crs == "EPSG:32635"
    # Independently of ptz3d.geo: pyproj straight from lon/lat to the scene's frame.
    to = pyproj.Transformer.from_crs("EPSG:4326", scene.crs, always_xy=True)
    e0, n0 = to.transform(*scene.geo_origin)

    def local(lon, lat):
        e, n = to.transform(lon, lat)
        return e - e0, n - n0

    lamps = [local(o.location.lon, o.location.lat) for o in osmium.FileProcessor(str(src), osmium.osm.NODE)
             if o.tags.get("highway") == "street_lamp"]
    inside = [(x, y) for x, y in lamps if 0 <= x <= scene.size[0] and 0 <= y <= scene.size[1]]
    assert len(inside) > 20
    mounts = np.array([m.ground for m in scene.mounts])
    near = [np.hypot(*(mounts - p).T).min() for p in inside]
    assert max(near) < 1.5 * scene.interval                 # each lamp is a mount (or moved off a wall, < 1.5 cells)
    assert len(scene.mounts) == len(inside)
    assert any(not c.fixed for c in scene.cameras)
    # Footprint areas: the mesh's downward faces, against shapely's areas of the OSM polygons in the same CRS.
    roi = shapely.box(0.0, 0.0, *scene.size)
    footprints = [shapely.transform(b.geometry, lambda xy: np.column_stack(local(xy[:, 0], xy[:, 1])))
                  for b in read_map(src).buildings]
    footprints = [f for f in footprints if f.intersects(roi)]
    osm_area = sum(f.area for f in footprints)
    mesh = load_mesh(scene.mesh, scene.up, scene.units, scene.origin)
    assert mesh.area_faces[mesh.face_normals[:, 2] < -0.99].sum() == pytest.approx(osm_area, rel=0.01)
    assert len(footprints) > 30


@pytest.mark.realdata
@pytest.mark.slow
def test_west_oakland_goes_from_the_map_to_a_plan(tmp_path, capsys):
    if not REALDATA.is_dir():
        pytest.skip("../shared/realdata is absent")
    out = tmp_path / "oakland.toml"
    assert main(["scene", "from-osm", str(REALDATA / "west_oakland.osm.bz2"), "--interval", "4", "-o", str(out)]) == 0
    assert main(["scene", "check", str(out)]) == 0
    assert main(["plan", str(out), "--mounts", "auto", "--cameras", "2", "-o", str(tmp_path / "plan")]) == 0
    planned = read_scene(tmp_path / "plan" / "scene.toml")
    assert planned.crs == "EPSG:32610" and planned.geo_origin == read_scene(out).geo_origin   # kept by plan
    assert len(planned.cameras) == 2
    # It has no cameras of its own: the rest of the chain runs on the planned ones.
    placed = tmp_path / "plan" / "scene.toml"
    assert main(["solve", str(placed), "-o", str(tmp_path / "solved")]) == 0
    solved = tmp_path / "solved"
    assert read_scene(solved / "scene.toml").crs == "EPSG:32610"                              # kept by solve
    assert main(["report", str(solved / "scene.toml"), "--result", str(solved / "result.json"),
                 "-o", str(tmp_path / "report")]) == 0
    for fmt in ("geojson", "geotiff"):
        assert main(["export", str(solved / "scene.toml"), "--format", fmt, "-o", str(tmp_path / fmt)]) == 0
    pyogrio = pytest.importorskip("pyogrio")
    assert pyogrio.read_info(tmp_path / "geojson" / "cameras.geojson")["features"] == 2
    # The web tool on the solved scene: its page state, a move, and the shares it keeps against the score from scratch.
    from ptz3d.control import Problem
    from ptz3d.serve.app import ServeApp, free_port
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    state = ServeState(Site.from_scene(read_scene(solved / "scene.toml")))
    page = ServeApp(state, tmp_path / "serve", port=free_port(), views=False)
    try:
        name = state.names[0]
        state.move(name, pan=math.degrees(state.camera(name).pan) + 30.0)
        got, ref = state.requirement_report(), Problem(state.site).requirement_score(state.cameras)
        assert np.allclose(got.shares, ref.shares, atol=1e-9) and got.score == pytest.approx(ref.score, abs=1e-9)
        scene_out, _ = state.save(tmp_path / "serve" / "saved")
        assert read_scene(scene_out).crs == "EPSG:32610"                                      # kept by serve's Save
    finally:
        page.close()
