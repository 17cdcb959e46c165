"""Scene files (TOML or JSON, schema v1): read, validate, write.

The schema is DESIGN.md section 6, plus the heightmap keys of
:mod:`ptz3d.terrain` (``[scene] heightmap``, ``height_scale``, ``roi_mask``;
with a heightmap, ``interval`` is its cell side and ``size`` may be left out).
Every problem with a file is a
:class:`SceneError` whose text is one line: the file, the field, what is wrong
and how to fix it. Angles in files are degrees; :class:`~ptz3d.scene.Scene`
holds radians.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.errors import RasterError, SceneError
from ptz3d.files.atomic import atomic_write_text
from ptz3d.files.rasters import grid_shape, load_heightmap, load_roi_mask
from ptz3d.scene import Building, Pedestrian, Scene, Target

SCHEMA_VERSION = 1


# --------------------------------------------------------------------------
# the schema: one table of fields per section
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Field:
    """One key of the schema: its kind, whether it is required, and its default."""

    kind: str  # "str", "float", "int", "bool", "vec2", "vec3", "size2", "path"
    required: bool = False
    default: Any = None


SCENE_FIELDS = {
    "name": Field("str", default="scene"),
    # Required, except with a heightmap (its cells times interval give it).
    "size": Field("vec2"),
    # The sampling step; with a heightmap, the side of its cells.
    "interval": Field("float", required=True),
    "mesh": Field("str"),
    "up": Field("str", default="z"),
    "units": Field("float", default=1.0),
    "origin": Field("vec3", default=(0.0, 0.0, 0.0)),
    # A heightmap scene (ptz3d.terrain): a .npy or greyscale PNG of cell heights.
    "heightmap": Field("str"),
    "height_scale": Field("float", default=1.0),
    # Cells of the region of interest (nonzero), any scene.
    "roi_mask": Field("str"),
}
# Keys that only mean something for a mesh file, and for a heightmap.
MESH_ONLY = ("up", "units", "origin")
HEIGHTMAP_ONLY = ("height_scale",)
BUILDING_FIELDS = {
    "corner": Field("vec2", required=True),
    "size": Field("vec3", required=True),
}
TARGET_FIELDS = {
    "position": Field("vec2", required=True),
    "radius": Field("float", required=True),
}
PEDESTRIAN_FIELDS = {
    "name": Field("str"),
    "position": Field("vec2", required=True),
    "heading": Field("float", default=0.0),
    "height": Field("float", default=1.8),
    "width": Field("float", default=0.4),
    "path": Field("path", default=()),
    "speed": Field("float", default=0.5),
    "loop": Field("bool", default=False),
}
CAMERA_FIELDS = {
    "name": Field("str", required=True),
    "position": Field("vec3", required=True),
    "pan": Field("float", default=defaults.PAN_DEG),
    "tilt": Field("float", default=defaults.TILT_DEG),
    "zoom": Field("float", default=defaults.ZOOM),
    "hfov": Field("float", default=defaults.HFOV_DEG),
    "resolution": Field("size2", default=defaults.RESOLUTION),
    "zoom_range": Field("vec2", default=defaults.ZOOM_RANGE),
    "tilt_range": Field("vec2", default=defaults.TILT_RANGE_DEG),
    "panorama": Field("str"),
    "pano_yaw_offset": Field("float", default=0.0),
}
SECTIONS = {
    "buildings": BUILDING_FIELDS,
    "targets": TARGET_FIELDS,
    "pedestrians": PEDESTRIAN_FIELDS,
    "cameras": CAMERA_FIELDS,
}

_KIND_TEXT = {
    "str": "a string",
    "float": "a number",
    "int": "an integer",
    "bool": "true or false",
    "vec2": "a list of 2 numbers",
    "vec3": "a list of 3 numbers",
    "size2": "a list of 2 positive integers",
    "path": "a list of [x, y] points",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _convert(value: Any, kind: str, fail: Callable[[str], SceneError]) -> Any:
    """Check one value against its kind; return it converted (tuples, floats)."""
    def finite(x: float) -> float:
        try:
            x = float(x)
        except OverflowError:
            raise fail("the number is too large; use a finite value") from None
        if not math.isfinite(x):
            raise fail(f"{x} is not a finite number; use a finite value")
        return x

    wrong = fail(f"expected {_KIND_TEXT[kind]}, got {json.dumps(value, default=str)}")
    if kind == "str":
        if not isinstance(value, str):
            raise wrong
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise wrong
        return value
    if kind == "float":
        if not _is_number(value):
            raise wrong
        return finite(value)
    if kind in ("vec2", "vec3"):
        n = 2 if kind == "vec2" else 3
        if not isinstance(value, list) or len(value) != n or not all(_is_number(v) for v in value):
            raise wrong
        return tuple(finite(v) for v in value)
    if kind == "size2":
        if not isinstance(value, list) or len(value) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value):
            raise wrong
        return tuple(value)
    if kind == "path":
        if not isinstance(value, list):
            raise wrong
        pts = []
        for p in value:
            if not isinstance(p, list) or len(p) != 2 or not all(_is_number(v) for v in p):
                raise wrong
            pts.append(tuple(finite(v) for v in p))
        return tuple(pts)
    raise AssertionError(kind)


def _table(raw: Any, fields: dict[str, Field], where: str, path: Path | None) -> dict[str, Any]:
    """Validate one table: no unknown keys, required keys present, kinds right."""
    if not isinstance(raw, dict):
        raise SceneError(path, where, f"expected a table, got {type(raw).__name__}")
    for key in raw:
        if key not in fields:
            known = ", ".join(fields)
            raise SceneError(path, f"{where}.{key}", f"unknown key; remove it or use one of: {known}")
    out = {}
    for key, spec in fields.items():
        name = f"{where}.{key}"
        if key not in raw:
            if spec.required:
                raise SceneError(path, name, "missing required field; add it")
            out[key] = spec.default
            continue
        out[key] = _convert(raw[key], spec.kind, lambda msg, name=name: SceneError(path, name, msg))
    return out


# --------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------

def parse_text(text: str, path: Path) -> dict[str, Any]:
    """Parse TOML or JSON by suffix (``.json`` is JSON, anything else TOML first)."""
    if not text.strip():
        raise SceneError(path, "", "the file is empty; write a scene (see README, 'Scene files')")
    if path.suffix.lower() == ".json":
        parsers = [("JSON", json.loads)]
    elif path.suffix.lower() == ".toml":
        parsers = [("TOML", tomllib.loads)]
    else:
        parsers = [("TOML", tomllib.loads), ("JSON", json.loads)]
    errors = []
    for label, parse in parsers:
        try:
            data = parse(text)
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
            errors.append(f"not valid {label} ({err})")
            continue
        except RecursionError:
            errors.append(f"not valid {label} (nested too deeply)")
            continue
        if not isinstance(data, dict):
            raise SceneError(path, "", f"the top level must be a table/object, got {type(data).__name__}")
        return data
    raise SceneError(path, "", "; ".join(errors) + "; fix the syntax")


def read_scene(path: str | Path) -> Scene:
    """Read and validate a scene file.

    Raises
    ------
    SceneError
        For anything wrong with the file, one line naming the field and the fix.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneError(path, "", "no such file; check the path")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SceneError(path, "", "not a text file; give a TOML or JSON scene file") from None
    return scene_from_dict(parse_text(text, path), path)


def scene_from_dict(data: dict[str, Any], path: Path | None = None) -> Scene:
    """Validate a parsed scene document (degrees) and build the :class:`Scene` (radians)."""
    allowed = {"version", "scene", *SECTIONS}
    for key in data:
        if key not in allowed:
            raise SceneError(path, key, f"unknown key; remove it or use one of: {', '.join(sorted(allowed))}")
    if "version" not in data:
        raise SceneError(path, "version", f"missing required field; add version = {SCHEMA_VERSION}")
    if type(data["version"]) is not int or data["version"] != SCHEMA_VERSION:
        raise SceneError(path, "version", f"unsupported version {data['version']!r}; this ptz3d reads version {SCHEMA_VERSION}")
    if "scene" not in data:
        raise SceneError(path, "scene", "missing required table; add [scene] with size and interval")
    head = _table(data["scene"], SCENE_FIELDS, "scene", path)
    raw_head = data["scene"]
    sections = {}
    for key, fields in SECTIONS.items():
        raw = data.get(key, [])
        if not isinstance(raw, list):
            raise SceneError(path, key, "expected an array of tables; write [[%s]] entries" % key)
        sections[key] = [_table(item, fields, f"{key}[{i}]", path) for i, item in enumerate(raw)]

    if head["interval"] <= 0:
        raise SceneError(path, "scene.interval", f"{head['interval']} is not positive; use a sampling step in metres > 0")
    heightmap, heights = _heightmap(head, raw_head, path)
    size = head["size"]
    if heights is not None:
        ny, nx = heights.shape
        cells = (nx * head["interval"], ny * head["interval"])
        if size is None:
            size = cells
        elif not all(math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9) for a, b in zip(size, cells)):
            raise SceneError(path, "scene.size", f"{list(size)} disagrees with the heightmap's {nx} x {ny} cells (columns x rows) "
                             f"of {head['interval']:g} m; remove size or set it to [{cells[0]!r}, {cells[1]!r}]")
    elif size is None:
        raise SceneError(path, "scene.size", "missing required field; add it (or give a heightmap, whose cells set it)")
    for axis, v in zip("xy", size):
        if v < 0:
            raise SceneError(path, "scene.size", f"negative size {v} along {axis}; sizes must be positive metres")
        if v == 0:
            raise SceneError(path, "scene.size", f"the ROI is empty (size 0 along {axis}); give a positive size")
    if min(size) < head["interval"]:
        raise SceneError(path, "scene.size", f"the ROI {list(size)} holds no sample at interval {head['interval']}; enlarge it or lower the interval")
    if head["up"] not in ("z", "y"):
        raise SceneError(path, "scene.up", f"{head['up']!r} is not an up axis; use \"z\" or \"y\"")
    if head["units"] <= 0:
        raise SceneError(path, "scene.units", f"{head['units']} is not positive; give metres per mesh unit")
    mesh = _referenced_file(head, "mesh", "mesh", path)
    roi = _referenced_file(head, "roi_mask", "ROI mask", path)
    if roi is not None:
        try:
            in_roi = load_roi_mask(roi, grid_shape(size, head["interval"]))
        except RasterError as err:
            raise SceneError(path, "scene.roi_mask", str(err)) from None
        if not in_roi.any():
            raise SceneError(path, "scene.roi_mask", f"{head['roi_mask']!r} marks no cell; mark the cells of the region of interest nonzero")

    buildings = []
    for i, b in enumerate(sections["buildings"]):
        if min(b["size"]) <= 0:
            raise SceneError(path, f"buildings[{i}].size", f"{list(b['size'])} has a size <= 0; give positive length, width and height")
        buildings.append(Building(corner=b["corner"], size=b["size"]))

    def inside_roi(xy: tuple[float, ...]) -> bool:
        return 0.0 <= xy[0] <= size[0] and 0.0 <= xy[1] <= size[1]

    targets = []
    for i, t in enumerate(sections["targets"]):
        if t["radius"] <= 0:
            raise SceneError(path, f"targets[{i}].radius", f"{t['radius']} is not positive; give the radius in metres")
        if not inside_roi(t["position"]):
            raise SceneError(path, f"targets[{i}].position", f"{list(t['position'])} lies outside the ROI [0, {size[0]:g}] x [0, {size[1]:g}]; move it inside")
        targets.append(Target(position=t["position"], radius=t["radius"]))

    pedestrians = []
    for i, p in enumerate(sections["pedestrians"]):
        where = f"pedestrians[{i}]"
        for key in ("height", "width"):
            if p[key] <= 0:
                raise SceneError(path, f"{where}.{key}", f"{p[key]} is not positive; give metres")
        if p["speed"] < 0:
            raise SceneError(path, f"{where}.speed", f"{p['speed']} is negative; give a speed in m/s >= 0")
        for key, pts in (("position", [p["position"]]), ("path", p["path"])):
            for xy in pts:
                if not inside_roi(xy):
                    raise SceneError(path, f"{where}.{key}", f"{list(xy)} lies outside the ROI; move it inside")
        for j, b in enumerate(buildings):
            if b.contains_xy(*p["position"]):
                raise SceneError(path, f"{where}.position", f"{list(p['position'])} is inside buildings[{j}]; move the pedestrian onto open ground")
        pedestrians.append(Pedestrian(
            name=p["name"] or f"P{i + 1}", position=p["position"], heading=p["heading"],
            height=p["height"], width=p["width"], path=p["path"], speed=p["speed"], loop=p["loop"],
        ))

    cameras = []
    names = set()
    for i, c in enumerate(sections["cameras"]):
        cameras.append(_camera(c, i, size, buildings, path))
        if heights is not None:
            _camera_above_heightmap(c, i, heights, head["interval"], path)
        if c["name"] in names:
            raise SceneError(path, f"cameras[{i}].name", f"{c['name']!r} is used twice; give every camera its own name")
        names.add(c["name"])

    return Scene(
        name=head["name"], size=size, interval=head["interval"], buildings=tuple(buildings),
        targets=tuple(targets), pedestrians=tuple(pedestrians), cameras=tuple(cameras),
        mesh=mesh, up=head["up"], units=head["units"], origin=head["origin"], source=path,
        heightmap=heightmap, height_scale=head["height_scale"], roi_mask=roi,
    )


def _referenced_file(head: dict[str, Any], key: str, what: str, path: Path | None) -> Path | None:
    """The absolute path of a file that ``[scene] key`` names, relative to the scene file.

    A relative path must stay inside the scene file's folder (a copied or
    unpacked scene keeps working, and a scene cannot reach out of its folder).
    """
    name = head[key]
    if name is None:
        return None
    base = (path.parent if path is not None else Path.cwd()).resolve()
    target = (base / name).resolve()
    if not Path(name).is_absolute() and not target.is_relative_to(base):
        raise SceneError(path, f"scene.{key}", f"{name!r} leaves the scene file's folder; "
                         f"put the {what} beside the scene file (or below it), or give an absolute path")
    if not target.is_file():
        raise SceneError(path, f"scene.{key}", f"{what} file {name!r} does not exist (looked at {target}); fix the path, relative to the scene file")
    return target


def _heightmap(head: dict[str, Any], raw_head: dict[str, Any], path: Path | None) -> tuple[Path | None, np.ndarray | None]:
    """The file and the checked heights of a heightmap scene (metres, row 0 south); (None, None) without one."""
    given = head["heightmap"] is not None
    if given and head["mesh"] is not None:
        raise SceneError(path, "scene.heightmap", "a scene's ground comes from a mesh or a heightmap, not both; remove mesh or heightmap")
    for key in HEIGHTMAP_ONLY if not given else MESH_ONLY:
        if key in raw_head:
            what, fix = ("a heightmap", "add heightmap or remove it") if not given else \
                ("a mesh file", "remove it (a heightmap's heights scale by height_scale, its cells by interval)")
            raise SceneError(path, f"scene.{key}", f"applies to {what} only; {fix}")
    if not given:
        return None, None
    if head["height_scale"] <= 0:
        raise SceneError(path, "scene.height_scale", f"{head['height_scale']:g} is not positive; give metres per unit of the heightmap file")
    file = _referenced_file(head, "heightmap", "heightmap", path)
    try:
        return file, load_heightmap(file, head["height_scale"])
    except RasterError as err:
        raise SceneError(path, "scene.heightmap", str(err)) from None


def _camera_above_heightmap(c: dict[str, Any], i: int, heights: np.ndarray, cell: float, path: Path | None) -> None:
    """Refuse a camera at or below the heightmap's top in its cell (inside a building or the ground)."""
    x, y, z = c["position"]
    ny, nx = heights.shape
    col, row = min(int(x // cell), nx - 1), min(int(y // cell), ny - 1)
    top = float(heights[row, col])
    if z <= top:
        raise SceneError(path, f"cameras[{i}].position", f"({x:g}, {y:g}, {z:g}) is at or below the heightmap's top "
                         f"({top:.2f} m in cell row {row}, column {col} from the south-west); raise it above {top:.2f} m or move it")


def _camera(c: dict[str, Any], i: int, size: tuple[float, float], buildings: list[Building], path: Path | None) -> PTZCamera:
    """Cross-field checks of one camera, then the record (degrees to radians)."""
    where = f"cameras[{i}]"
    x, y, z = c["position"]
    if not (0.0 <= x <= size[0] and 0.0 <= y <= size[1]):
        raise SceneError(path, f"{where}.position", f"({x:g}, {y:g}) lies outside the ROI [0, {size[0]:g}] x [0, {size[1]:g}]; move the camera inside")
    if z <= 0:
        raise SceneError(path, f"{where}.position", f"height {z:g} is not above the ground; give z > 0 metres")
    for j, b in enumerate(buildings):
        if b.contains(c["position"]):
            raise SceneError(path, f"{where}.position", f"({x:g}, {y:g}, {z:g}) is inside buildings[{j}]; move it outside or above the roof (z > {b.size[2]:g})")
    if not 0.0 < c["hfov"] < 180.0:
        raise SceneError(path, f"{where}.hfov", f"{c['hfov']:g} is outside (0, 180) degrees; give the field of view at zoom 1")
    lo, hi = c["zoom_range"]
    if not 1.0 <= lo <= hi:
        raise SceneError(path, f"{where}.zoom_range", f"{[lo, hi]} is not an interval within [1, inf); give [min, max] with 1 <= min <= max")
    if not lo <= c["zoom"] <= hi:
        raise SceneError(path, f"{where}.zoom", f"{c['zoom']:g} is outside zoom_range [{lo:g}, {hi:g}]; use a zoom within it")
    tlo, thi = c["tilt_range"]
    if not -90.0 <= tlo <= thi <= 90.0:
        raise SceneError(path, f"{where}.tilt_range", f"{[tlo, thi]} is not an interval within [-90, 90]; give [min, max] degrees")
    if not tlo <= c["tilt"] <= thi:
        raise SceneError(path, f"{where}.tilt", f"{c['tilt']:g} is outside tilt_range [{tlo:g}, {thi:g}]; use a tilt within it (90 = straight down)")
    pano = c["panorama"]
    if pano is not None:
        pano = str(((path.parent if path is not None else Path.cwd()) / pano).resolve())
    return PTZCamera(
        name=c["name"], position=c["position"], pan=math.radians(c["pan"]), tilt=math.radians(c["tilt"]),
        zoom=c["zoom"], hfov=math.radians(c["hfov"]), resolution=c["resolution"],
        zoom_range=(lo, hi), tilt_range=(math.radians(tlo), math.radians(thi)),
        panorama=pano, pano_yaw_offset=math.radians(c["pano_yaw_offset"]),
    )


# --------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------

def _deg(rad: float) -> float:
    """Radians to degrees, rounded to 1e-9 so that a round trip prints clean numbers."""
    return round(math.degrees(rad), 9)


def _file_path(path: str | Path, relative_to: Path | None) -> str:
    """How a written scene names a file it refers to: relative to the scene's folder
    when the file lies inside it, else absolute (a reader refuses relative paths
    that leave the folder)."""
    path = Path(path).resolve()
    if relative_to is not None and path.is_relative_to(Path(relative_to).resolve()):
        return os.path.relpath(path, Path(relative_to).resolve())
    return str(path)


def camera_to_dict(cam: PTZCamera, relative_to: Path | None = None) -> dict[str, Any]:
    """One camera as a file table (degrees); a panorama path relative to ``relative_to``."""
    doc = {
        "name": cam.name,
        "position": list(cam.position),
        "pan": _deg(cam.pan),
        "tilt": _deg(cam.tilt),
        "zoom": float(cam.zoom),
        "hfov": _deg(cam.hfov),
        "resolution": list(cam.resolution),
        "zoom_range": list(cam.zoom_range),
        "tilt_range": [_deg(t) for t in cam.tilt_range],
    }
    if cam.panorama is not None:
        doc["panorama"] = _file_path(cam.panorama, relative_to)
        doc["pano_yaw_offset"] = _deg(cam.pano_yaw_offset)
    return doc


def scene_to_dict(scene: Scene, relative_to: Path | None = None) -> dict[str, Any]:
    """The file form of a scene (schema v1, degrees); the mesh path relative to ``relative_to``."""
    head: dict[str, Any] = {"name": scene.name, "size": list(scene.size), "interval": scene.interval}
    if scene.heightmap is not None:
        head["heightmap"] = _file_path(scene.heightmap, relative_to)
        head["height_scale"] = scene.height_scale
    elif scene.mesh is not None:
        head["mesh"] = _file_path(scene.mesh, relative_to)
        head.update(up=scene.up, units=scene.units, origin=list(scene.origin))
    if scene.roi_mask is not None:
        head["roi_mask"] = _file_path(scene.roi_mask, relative_to)
    doc: dict[str, Any] = {"version": SCHEMA_VERSION, "scene": head}
    if scene.buildings:
        doc["buildings"] = [{"corner": list(b.corner), "size": list(b.size)} for b in scene.buildings]
    if scene.targets:
        doc["targets"] = [{"position": list(t.position), "radius": t.radius} for t in scene.targets]
    if scene.pedestrians:
        peds = []
        for p in scene.pedestrians:
            d = {"name": p.name, "position": list(p.position), "heading": p.heading, "height": p.height, "width": p.width}
            if p.path:
                d.update(path=[list(q) for q in p.path], speed=p.speed, loop=p.loop)
            peds.append(d)
        doc["pedestrians"] = peds
    if scene.cameras:
        doc["cameras"] = [camera_to_dict(c, relative_to) for c in scene.cameras]
    return doc


def write_scene(scene: Scene, path: str | Path) -> Path:
    """Write a scene file atomically; TOML unless the suffix is ``.json``."""
    path = Path(path)
    doc = scene_to_dict(scene, relative_to=path.resolve().parent)
    if path.suffix.lower() == ".json":
        text = json.dumps(doc, indent=2) + "\n"
    else:
        text = toml_dumps(doc)
    atomic_write_text(path, text)
    return path


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v} to a scene file")
        return repr(float(v))
    if isinstance(v, str):
        # A JSON string is a TOML basic string, once DEL (legal in JSON) is escaped too.
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def toml_dumps(doc: dict[str, Any]) -> str:
    """A scene document as TOML: top-level keys, tables, arrays of tables, inline lists.

    tomli-w would write every list over several lines; a scene file is read
    and edited by people, so positions stay on one line.
    """
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, (dict, list)) or (isinstance(v, list) and not (v and isinstance(v[0], dict)))]
    for key, value in doc.items():
        tables = [value] if isinstance(value, dict) else value if isinstance(value, list) and value and isinstance(value[0], dict) else []
        for table in tables:
            lines += ["", f"[{key}]" if isinstance(value, dict) else f"[[{key}]]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
