"""Scene files (TOML or JSON, schema v1): read and validate (:mod:`ptz3d.files.scene_writer` writes them).

The schema is DESIGN.md section 6, plus the heightmap keys of
:mod:`ptz3d.terrain` (``[scene] heightmap``, ``height_scale``, ``roi_mask``;
with a heightmap, ``interval`` is its cell side and ``size`` may be left out),
and ``[scene] pedestrians_occlude`` (true by default: :mod:`ptz3d.occlusion`),
and a camera's optional ``onvif`` table (:mod:`ptz3d.export`; docs/conventions.md, "ONVIF presets"),
and the places and models of camera placement (``ptz3d plan``): ``[[camera_models]]``
(a lens, a sensor and a cost, which a camera takes with ``model = "NAME"``) and
``[[mounts]]`` (a ``position``, or a pole's ``ground`` foot and ``height``; a cost, the
models that fit).
Every problem with a file is a
:class:`SceneError` whose text is one line: the file, the field, what is wrong
and how to fix it; a file is checked whole, and all its problems (up to
:data:`ptz3d.defaults.MAX_SCENE_ERRORS`) come together as one
:class:`~ptz3d.errors.SceneErrors`. Angles in files are degrees;
:class:`~ptz3d.scene.Scene` holds radians.

Scene files travel, so what they name is untrusted:

* **Names** that become file names (``cameras[i].name``, ``pedestrians[i].name``,
  and the names of requirements, camera models and mounts)
  are safe file names, distinct after case folding within their section (:mod:`ptz3d.files.names`);
  ``scene.name`` holds no control characters (it is printed).
* **Paths** (``scene.mesh``, ``scene.heightmap``, ``scene.roi_mask``,
  ``cameras[i].panorama``, and any later one) follow one rule: a path is
  relative, read from the scene file's folder, and once symlinks are resolved
  it stays inside that folder; the file exists. An absolute path is refused:
  a scene from someone else must not read the rest of the disk.
  :func:`~ptz3d.files.scene_writer.write_scene` keeps written scenes to the
  rule by bringing the files they name into their folder (``solve -o OUT``
  links the input's mesh and panoramas into ``OUT``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path
from typing import Any, Callable, NoReturn

import numpy as np

from ptz3d import defaults
from ptz3d.budget import check_cameras
from ptz3d.camera import OnvifMapping, PTZCamera
from ptz3d.errors import RasterError, SceneError, SceneErrors
from ptz3d.files.names import control_characters, name_problem
from ptz3d.files.rasters import grid_shape, load_heightmap, load_roi_mask
from ptz3d.scene import Building, CameraModel, Mount, Pedestrian, Requirement, Scene, Target

SCHEMA_VERSION = 1
# EN 62676-4's levels, px/m (ptz3d.dori holds the same table, for the model).
DORI_LEVELS = defaults.DORI_LEVELS
# Other spellings a requirement's level may take.
LEVEL_ALIASES = {"recognize": "recognise", "detection": "detect", "observation": "observe",
                 "recognition": "recognise", "identification": "identify"}


# --------------------------------------------------------------------------
# the schema: one table of fields per section
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Field:
    """One key of the schema: its kind, whether it is required, and its default."""

    kind: str  # a key of _KIND_TEXT: "str", "float", "vec2", "names", ...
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
    # The pedestrians' bodies hide what stands behind them (ptz3d.occlusion).
    "pedestrians_occlude": Field("bool", default=True),
    # Where the scene lies on the Earth (ptz3d.geo.frame): a projected CRS and the lon, lat of (0, 0).
    "crs": Field("str"),
    "geo_origin": Field("vec2"),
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
# A lens and a sensor (degrees): a camera model's, or a camera's own (_check_lens checks both).
LENS_FIELDS = {
    "hfov": Field("float", default=defaults.HFOV_DEG),
    "resolution": Field("size2", default=defaults.RESOLUTION),
    "zoom_range": Field("vec2", default=defaults.ZOOM_RANGE),
    "tilt_range": Field("vec2", default=defaults.TILT_RANGE_DEG),
    # How fast it moves between presets (a tour's moves, ptz3d.camera.move_time): deg/s, and s through the zoom range.
    "pan_speed": Field("float", default=defaults.PAN_SPEED_DEG_S),
    "tilt_speed": Field("float", default=defaults.TILT_SPEED_DEG_S),
    "zoom_time": Field("float", default=defaults.ZOOM_TIME_S),
}
CAMERA_FIELDS = {
    "name": Field("str", required=True),
    "position": Field("vec3", required=True),
    "pan": Field("float", default=defaults.PAN_DEG),
    "tilt": Field("float", default=defaults.TILT_DEG),
    "zoom": Field("float", default=defaults.ZOOM),
    # None when left out: the camera's model gives it, else LENS_FIELDS' default (_camera_lens).
    **{key: Field(spec.kind) for key, spec in LENS_FIELDS.items()},
    # The name of a [[camera_models]] entry, whose lens the camera takes.
    "model": Field("str"),
    "panorama": Field("str"),
    "pano_yaw_offset": Field("float", default=0.0),
    # How ONVIF generic PTZ values map to this camera's angles (ptz3d.export); None: the defaults.
    "onvif": Field("table"),
    # A fixed camera: pan, tilt and zoom pinned where they are (PTZCamera.pinned).
    "fixed": Field("bool", default=False),
}
# A camera's ``onvif`` table (docs/conventions.md, "ONVIF presets"): degrees; a key left out
# takes OnvifMapping's default, so these hold none.
ONVIF_FIELDS = {
    "pan_zero": Field("float"),
    "pan_sense": Field("float"),
    "pan_range": Field("vec2"),
    "tilt_sense": Field("float"),
    "tilt_range": Field("vec2"),
    "zoom_range": Field("vec2"),
    "profile": Field("str"),
}
# An operational requirement (ptz3d.requirements): a level, a weight, a share, an area.
REQUIREMENT_FIELDS = {
    "name": Field("str", required=True),
    "level": Field("level", required=True),
    "weight": Field("float", default=1.0),
    "min_share": Field("float", default=1.0),
    "polygon": Field("path"),
    "pedestrians": Field("bool", default=False),
}
# A camera model (ptz3d plan): a lens, a sensor, and what one camera of it costs.
CAMERA_MODEL_FIELDS = {
    "name": Field("str", required=True),
    **LENS_FIELDS,
    "cost": Field("float", default=1.0),
}
# A place a camera could go (ptz3d plan): a position, or a pole's foot on the ground and its height.
MOUNT_FIELDS = {
    "name": Field("str", required=True),
    "position": Field("vec3"),
    "ground": Field("vec2"),
    "height": Field("float"),
    "cost": Field("float", default=1.0),
    # None: every camera model fits.
    "models": Field("names"),
}
SECTIONS = {
    "buildings": BUILDING_FIELDS,
    "targets": TARGET_FIELDS,
    "pedestrians": PEDESTRIAN_FIELDS,
    "camera_models": CAMERA_MODEL_FIELDS,
    "mounts": MOUNT_FIELDS,
    "cameras": CAMERA_FIELDS,
    "requirements": REQUIREMENT_FIELDS,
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
    "table": "a table of keys",
    "names": "a list of names (strings)",
    "level": 'a DORI level ("detect", "observe", "recognise", "identify") or a density in px/m',
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class _Bad(Exception):
    """One refused value; its text is the ``problem; fix`` of the error line."""


# The value of a field that was refused: every check that needs it is skipped,
# so one mistake is reported once, not again by each check that reads it.
INVALID: Any = type("Invalid", (), {"__repr__": lambda self: "INVALID"})()


def _valid(*values: Any) -> bool:
    return all(v is not INVALID for v in values)


class ErrorList:
    """The problems of one scene file, in file order, up to ``limit``.

    :meth:`add` records one problem and reading goes on; at the limit it
    raises :class:`~ptz3d.errors.SceneErrors` at once. :meth:`raise_any` raises
    what was found, when anything was.
    """

    def __init__(self, path: Path | None, limit: int = defaults.MAX_SCENE_ERRORS):
        self.path = path
        self.limit = limit
        self.found: list[SceneError] = []

    def add(self, field: str, problem: str) -> None:
        self.found.append(SceneError(self.path, field, problem))
        if len(self.found) >= self.limit:
            raise SceneErrors(self.found, truncated=True)

    def fatal(self, field: str, problem: str) -> NoReturn:
        """Record a problem after which nothing else can be checked, and stop."""
        self.found.append(SceneError(self.path, field, problem))
        raise SceneErrors(self.found)

    def raise_any(self) -> None:
        if self.found:
            raise SceneErrors(self.found)


def _show_key(key: Any) -> str:
    """A key as an error line shows it: escaped when it holds control characters."""
    key = str(key)
    return ascii(key) if control_characters(key) else key


def _convert(value: Any, kind: str) -> Any:
    """Check one value against its kind; return it converted (tuples, floats). Raises :class:`_Bad`."""
    def finite(x: float) -> float:
        try:
            x = float(x)
        except OverflowError:
            raise _Bad("the number is too large; use a finite value") from None
        if not math.isfinite(x):
            raise _Bad(f"{x} is not a finite number; use a finite value")
        return x

    def wrong() -> _Bad:
        try:
            shown = json.dumps(value, default=str)
        except ValueError:  # an integer past Python's digit limit
            shown = "a number too long to show"
        if len(shown) > 80:
            shown = shown[:77] + "..."
        return _Bad(f"expected {_KIND_TEXT[kind]}, got {shown}")

    if kind == "str":
        if not isinstance(value, str):
            raise wrong()
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise _Bad(f"{wrong()}; write true or false, without quotes")
        return value
    if kind == "float":
        if not _is_number(value):
            raise wrong()
        return finite(value)
    if kind in ("vec2", "vec3"):
        n = 2 if kind == "vec2" else 3
        if not isinstance(value, list) or len(value) != n or not all(_is_number(v) for v in value):
            raise wrong()
        return tuple(finite(v) for v in value)
    if kind == "size2":
        if not isinstance(value, list) or len(value) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value):
            raise wrong()
        return tuple(value)
    if kind == "level":  # a name or a number; which names, and which numbers, is _requirements' to say
        if isinstance(value, str):
            return value
        if not _is_number(value):
            raise wrong()
        x = float(value) if not isinstance(value, int) or abs(value) < 2 ** 63 else math.inf
        if not math.isfinite(x) or x <= 0:
            raise _Bad(f"{value} is not a positive finite density; give px/m > 0 or a level name "
                       f"({', '.join(DORI_LEVELS)})")
        return x
    if kind == "table":  # its own keys are checked by its owner (a camera's onvif: _onvif)
        if not isinstance(value, dict):
            raise wrong()
        return value
    if kind == "names":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise wrong()
        return tuple(value)
    if kind == "path":
        if not isinstance(value, list):
            raise wrong()
        pts = []
        for p in value:
            if not isinstance(p, list) or len(p) != 2 or not all(_is_number(v) for v in p):
                raise wrong()
            pts.append(tuple(finite(v) for v in p))
        return tuple(pts)
    raise AssertionError(kind)


def _table(raw: Any, fields: dict[str, Field], where: str, errors: ErrorList) -> dict[str, Any] | None:
    """Validate one table: no unknown keys, required keys present, kinds right.

    Each refused field is recorded in ``errors`` and reads as :data:`INVALID`;
    a value that is not a table at all gives None.
    """
    if not isinstance(raw, dict):
        errors.add(where, f"expected a table, got {type(raw).__name__}")
        return None
    for key in raw:
        if key not in fields:
            errors.add(f"{where}.{_show_key(key)}", f"unknown key; remove it or use one of: {', '.join(fields)}")
    out = {}
    for key, spec in fields.items():
        if key not in raw:
            if spec.required:
                errors.add(f"{where}.{key}", "missing required field; add it")
            out[key] = INVALID if spec.required else spec.default
            continue
        try:
            out[key] = _convert(raw[key], spec.kind)
        except _Bad as bad:
            errors.add(f"{where}.{key}", str(bad))
            out[key] = INVALID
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
        except ValueError:
            # Python refuses to convert integers of over 4,300 digits (int_max_str_digits).
            errors.append(f"not valid {label} (an integer has too many digits)")
            continue
        if not isinstance(data, dict):
            raise SceneError(path, "", f"the top level must be a table/object, got {type(data).__name__}")
        return data
    raise SceneError(path, "", "; ".join(errors) + "; fix the syntax")


def _geo_frame(head: dict, errors) -> None:
    """``crs`` and ``geo_origin`` come together; the CRS is a projected one in metres that pyproj knows."""
    crs, origin = head["crs"], head["geo_origin"]
    if (crs is None) != (origin is None):
        given, missing = ("scene.crs", "scene.geo_origin") if origin is None else ("scene.geo_origin", "scene.crs")
        errors.add(missing, f"is missing while {given} is given; give both (ptz3d scene from-osm writes them) or neither")
        return
    if _valid(origin) and origin is not None and not (-180.0 <= origin[0] <= 180.0 and -90.0 <= origin[1] <= 90.0):
        errors.add("scene.geo_origin", f"{list(origin)} is not a [longitude, latitude] in degrees; give the lon, lat of "
                   "the scene's (0, 0)")
    if _valid(crs) and crs is not None:
        from ptz3d.geo.frame import projected_crs
        try:
            projected_crs(crs)
        except ValueError as err:
            errors.add("scene.crs", str(err))


def read_scene(path: str | Path) -> Scene:
    """Read and validate a scene file.

    Raises
    ------
    SceneError
        For anything wrong with the file, one line naming the field and the fix;
        a :class:`~ptz3d.errors.SceneErrors` (a subclass) listing every problem
        of a file that parses.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneError(path, "", "no such file; check the path")
    size = path.stat().st_size
    if size > defaults.MAX_SCENE_FILE_BYTES:
        raise SceneError(path, "", f"the file is {size / 2**20:.1f} MiB, over the {defaults.MAX_SCENE_FILE_BYTES >> 20} MiB a scene file "
                         f"may hold ({defaults.MAX_CAMERAS:,} cameras as ptz3d writes them take 9.8 MiB); give a smaller scene")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SceneError(path, "", "not a text file; give a TOML or JSON scene file") from None
    return scene_from_dict(parse_text(text, path), path)


def scene_from_dict(data: dict[str, Any], path: Path | None = None, max_errors: int = defaults.MAX_SCENE_ERRORS) -> Scene:
    """Validate a parsed scene document (degrees) and build the :class:`Scene` (radians).

    Every problem is collected (up to ``max_errors``) and raised together as one
    :class:`~ptz3d.errors.SceneErrors`; a check whose input was refused is skipped.
    """
    errors = ErrorList(path, max_errors)
    allowed = {"version", "scene", *SECTIONS}
    for key in data:
        if key not in allowed:
            errors.add(_show_key(key), f"unknown key; remove it or use one of: {', '.join(sorted(allowed))}")
    if "version" not in data:
        errors.add("version", f"missing required field; add version = {SCHEMA_VERSION}")
    elif type(data["version"]) is not int or data["version"] != SCHEMA_VERSION:
        shown = repr(data["version"]) if not isinstance(data["version"], (dict, list)) else type(data["version"]).__name__
        # Another version's fields mean other things: checking them against v1 would only mislead.
        errors.fatal("version", f"unsupported version {shown[:40]}; this ptz3d reads version {SCHEMA_VERSION}")
    if "scene" not in data:
        errors.fatal("scene", "missing required table; add [scene] with size and interval")
    head = _table(data["scene"], SCENE_FIELDS, "scene", errors)
    if head is None:
        errors.fatal("scene", "nothing else can be checked without the [scene] table; write [scene] with size and interval")
    raw_head = data["scene"]
    if isinstance(data.get("cameras"), list):
        # Refused before its tables are checked: half a million cameras take a minute to read.
        check_cameras(len(data["cameras"]), path)
    sections: dict[str, list[dict[str, Any] | None]] = {}
    for key, fields in SECTIONS.items():
        raw = data.get(key, [])
        if not isinstance(raw, list):
            errors.add(key, "expected an array of tables; write [[%s]] entries" % key)
            raw = []
        sections[key] = [_table(item, fields, f"{key}[{i}]", errors) for i, item in enumerate(raw)]

    if _valid(head["name"]) and control_characters(head["name"]):
        errors.add("scene.name", f"{ascii(head['name'])} holds the control character {ascii(control_characters(head['name'])[0])}; "
                   "remove it (the name is shown in titles and on the terminal)")
    interval = head["interval"]
    if _valid(interval) and interval <= 0:
        errors.add("scene.interval", f"{interval} is not positive; use a sampling step in metres > 0")
        interval = INVALID
    heightmap, heights = _heightmap(head, raw_head, path, errors)
    size = _size(head, heights, interval, errors)
    if head["up"] not in ("z", "y", INVALID):
        errors.add("scene.up", f"{head['up']!r} is not an up axis; use \"z\" or \"y\"")
    if _valid(head["units"]) and head["units"] <= 0:
        errors.add("scene.units", f"{head['units']} is not positive; give metres per mesh unit")
    mesh = _referenced_file(head["mesh"], "scene.mesh", "mesh", path, errors)
    roi = _referenced_file(head["roi_mask"], "scene.roi_mask", "ROI mask", path, errors)
    if roi is not None and _valid(roi, size, interval):
        try:
            in_roi = load_roi_mask(roi, grid_shape(size, interval))
        except RasterError as err:
            errors.add("scene.roi_mask", str(err))
        else:
            if not in_roi.any():
                errors.add("scene.roi_mask", f"{head['roi_mask']!r} marks no cell; mark the cells of the region of interest nonzero")

    buildings = []
    for i, b in enumerate(sections["buildings"]):
        if b is None or not _valid(b["corner"], b["size"]):
            continue
        if min(b["size"]) <= 0:
            errors.add(f"buildings[{i}].size", f"{list(b['size'])} has a size <= 0; give positive length, width and height")
            continue
        buildings.append((i, Building(corner=b["corner"], size=b["size"])))

    def outside_roi(xy: tuple[float, ...]) -> bool:
        # Unknown when the ROI itself was refused: then nothing is reported outside it.
        return _valid(size) and not (0.0 <= xy[0] <= size[0] and 0.0 <= xy[1] <= size[1])

    targets = []
    for i, t in enumerate(sections["targets"]):
        if t is None:
            continue
        if _valid(t["radius"]) and t["radius"] <= 0:
            errors.add(f"targets[{i}].radius", f"{t['radius']} is not positive; give the radius in metres")
        elif _valid(t["position"]) and outside_roi(t["position"]):
            errors.add(f"targets[{i}].position", f"{list(t['position'])} lies outside the ROI [0, {size[0]:g}] x [0, {size[1]:g}]; move it inside")
        elif _valid(t["position"], t["radius"]):
            targets.append(Target(position=t["position"], radius=t["radius"]))

    pedestrians = _pedestrians(sections["pedestrians"], buildings, outside_roi, errors)
    camera_models, lens_of = _camera_models(sections["camera_models"], errors)
    flat = head["mesh"] is None and head["heightmap"] is None
    terrain = (heights, interval) if heights is not None and _valid(interval) else None
    mounts = _mounts(sections["mounts"], lens_of, size, buildings, flat, terrain, errors)
    cameras = []
    for i, c in enumerate(sections["cameras"]):
        if c is None:
            continue
        if _valid(c["name"]):
            problem = name_problem(c["name"])
            if problem is not None:
                errors.add(f"cameras[{i}].name", problem)
                c["name"] = INVALID
        _camera_lens(c, i, lens_of, errors)
        cam = _camera(c, i, size, buildings, path, errors)
        if cam is not None and terrain is not None:
            _above_heightmap(c["position"], f"cameras[{i}].position", *terrain, errors)
        cameras.append((i, cam, c["name"]))
    _unique_names([(i, n) for i, _, n in cameras if _valid(n)], "cameras", "camera", errors)
    requirements = _requirements(sections["requirements"], size, len(pedestrians), errors)
    _geo_frame(head, errors)

    errors.raise_any()
    return Scene(
        name=head["name"], size=size, interval=interval, buildings=tuple(b for _, b in buildings),
        targets=tuple(targets), pedestrians=tuple(pedestrians), cameras=tuple(cam for _, cam, _ in cameras),
        mesh=mesh, up=head["up"], units=head["units"], origin=head["origin"], source=path,
        heightmap=heightmap, height_scale=head["height_scale"], roi_mask=roi,
        pedestrians_occlude=head["pedestrians_occlude"], requirements=tuple(requirements),
        mounts=tuple(mounts), camera_models=tuple(camera_models), crs=head["crs"], geo_origin=head["geo_origin"],
    )


def _size(head: dict[str, Any], heights: np.ndarray | None, interval: Any, errors: ErrorList) -> Any:
    """The checked ROI size, metres: the file's, or the heightmap's cells times interval; INVALID if refused."""
    size = head["size"]
    if not _valid(size):
        return INVALID
    if heights is not None and _valid(interval):
        ny, nx = heights.shape
        cells = (nx * interval, ny * interval)
        if size is None:
            size = cells
        elif not all(math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9) for a, b in zip(size, cells)):
            errors.add("scene.size", f"{list(size)} disagrees with the heightmap's {nx} x {ny} cells (columns x rows) "
                       f"of {interval:g} m; remove size or set it to [{cells[0]!r}, {cells[1]!r}]")
            return INVALID
    elif size is None:
        if head["heightmap"] is None:
            errors.add("scene.size", "missing required field; add it (or give a heightmap, whose cells set it)")
        return INVALID
    for axis, v in zip("xy", size):
        if v < 0:
            errors.add("scene.size", f"negative size {v} along {axis}; sizes must be positive metres")
            return INVALID
        if v == 0:
            errors.add("scene.size", f"the ROI is empty (size 0 along {axis}); give a positive size")
            return INVALID
    if _valid(interval) and min(size) < interval:
        errors.add("scene.size", f"the ROI {list(size)} holds no sample at interval {interval}; enlarge it or lower the interval")
        return INVALID
    return size


def _safe_name(name: Any, i: int, where: str, names: list[tuple[int, str]], errors: ErrorList) -> bool:
    """Check the name of entry ``i`` (a file name to be): an unsafe one is refused (False), a safe one
    joins ``names`` for :func:`_unique_names`; a name refused already is skipped (True)."""
    if not _valid(name):
        return True
    problem = name_problem(name)
    if problem is not None:
        errors.add(f"{where}.name", problem)
        return False
    names.append((i, name))
    return True


def _unique_names(names: list[tuple[int, str]], section: str, what: str, errors: ErrorList) -> None:
    """Refuse two names of a section that are equal after case folding (their files would collide)."""
    seen: dict[str, tuple[int, str]] = {}
    for i, name in names:
        key = name.casefold()
        if key in seen:
            j, other = seen[key]
            how = "is used twice" if other == name else f"differs from {section}[{j}].name {other!r} only in case"
            errors.add(f"{section}[{i}].name", f"{name!r} {how}; give every {what} its own name "
                       "(names become file names, and some disks ignore case)")
        else:
            seen[key] = (i, name)


def _referenced_file(name: Any, field: str, what: str, path: Path | None, errors: ErrorList) -> Any:
    """The absolute path of a file that the scene file names (the containment rule of the module header).

    None when ``name`` is None; :data:`INVALID` (and an error) when it leaves
    the scene file's folder or does not exist.
    """
    if name is None or not _valid(name):
        return name
    base = (path.parent if path is not None else Path.cwd()).resolve()
    try:
        target = (base / name).resolve()
    except (OSError, ValueError) as err:  # a NUL byte, a symlink loop
        errors.add(field, f"{what} path {name!r} cannot be used ({err}); give a plain path relative to the scene file")
        return INVALID
    if Path(name).is_absolute():
        errors.add(field, f"{name!r} is an absolute path, and a scene file names only files in its folder or below; "
                   f"copy the {what} there and give its path relative to the scene file")
        return INVALID
    if not target.is_relative_to(base):
        errors.add(field, f"{name!r} leaves the scene file's folder; "
                   f"put the {what} beside the scene file (or below it) and give its path relative to it")
        return INVALID
    if not target.is_file():
        errors.add(field, f"{what} file {name!r} does not exist (looked at {target}); fix the path, relative to the scene file")
        return INVALID
    return target


def _heightmap(head: dict[str, Any], raw_head: dict[str, Any], path: Path | None, errors: ErrorList) -> tuple[Any, np.ndarray | None]:
    """The file and the checked heights of a heightmap scene (metres, row 0 south); (None, None) without one."""
    given = head["heightmap"] is not None
    if given and head["mesh"] is not None:
        errors.add("scene.heightmap", "a scene's ground comes from a mesh or a heightmap, not both; remove mesh or heightmap")
        return INVALID, None
    for key in HEIGHTMAP_ONLY if not given else MESH_ONLY:
        if key in raw_head:
            what, fix = ("a heightmap", "add heightmap or remove it") if not given else \
                ("a mesh file", "remove it (a heightmap's heights scale by height_scale, its cells by interval)")
            errors.add(f"scene.{key}", f"applies to {what} only; {fix}")
    if not given or not _valid(head["heightmap"]):
        return head["heightmap"], None
    scale = head["height_scale"]
    if _valid(scale) and scale <= 0:
        errors.add("scene.height_scale", f"{scale:g} is not positive; give metres per unit of the heightmap file")
        scale = INVALID
    file = _referenced_file(head["heightmap"], "scene.heightmap", "heightmap", path, errors)
    if not _valid(file, scale):
        return file, None
    try:
        return file, load_heightmap(file, scale)
    except RasterError as err:
        errors.add("scene.heightmap", str(err))
        return INVALID, None


def _pedestrians(rows: list[dict[str, Any] | None], buildings: list[tuple[int, Building]],
                 outside_roi: Callable[[tuple[float, ...]], bool], errors: ErrorList) -> list[Pedestrian]:
    """Cross-field checks of the pedestrians, then their records (default names P1, P2, ...)."""
    out, names = [], []
    for i, p in enumerate(rows):
        if p is None:
            continue
        where = f"pedestrians[{i}]"
        good = True
        name = p["name"] if p["name"] is not None else f"P{i + 1}"
        if not _safe_name(name, i, where, names, errors):
            good = False
        for key in ("height", "width"):
            if _valid(p[key]) and p[key] <= 0:
                errors.add(f"{where}.{key}", f"{p[key]} is not positive; give metres")
                good = False
        if _valid(p["speed"]) and p["speed"] < 0:
            errors.add(f"{where}.speed", f"{p['speed']} is negative; give a speed in m/s >= 0")
            good = False
        for key, pts in (("position", [p["position"]]), ("path", p["path"])):
            if not _valid(pts[0] if key == "position" else pts):
                continue
            bad = next((xy for xy in pts if outside_roi(xy)), None)
            if bad is not None:
                errors.add(f"{where}.{key}", f"{list(bad)} lies outside the ROI; move it inside")
                good = False
        if _valid(p["position"]):
            inside = next((j for j, b in buildings if b.contains_xy(*p["position"])), None)
            if inside is not None:
                errors.add(f"{where}.position", f"{list(p['position'])} is inside buildings[{inside}]; move the pedestrian onto open ground")
                good = False
        if good and all(_valid(v) for v in p.values()):
            out.append(Pedestrian(name=name, position=p["position"], heading=p["heading"], height=p["height"],
                                  width=p["width"], path=p["path"], speed=p["speed"], loop=p["loop"]))
    _unique_names(names, "pedestrians", "pedestrian", errors)
    return out


def _requirements(rows: list[dict[str, Any] | None], size: Any, n_pedestrians: int,
                  errors: ErrorList) -> list[Requirement]:
    """Cross-field checks of the operational requirements, then their records (:mod:`ptz3d.requirements`)."""
    import shapely

    out, names = [], []
    for i, r in enumerate(rows):
        if r is None:
            continue
        where = f"requirements[{i}]"
        before = len(errors.found)
        _safe_name(r["name"], i, where, names, errors)
        level, density = r["level"], r["level"]
        if isinstance(level, str):
            key = LEVEL_ALIASES.get(level.strip().lower(), level.strip().lower())
            if key not in DORI_LEVELS:
                errors.add(f"{where}.level", f"{ascii(level)[:40]} is not a DORI level; use one of "
                           f"{', '.join(repr(k) for k in DORI_LEVELS)} or a density in px/m")
            else:
                level, density = key, DORI_LEVELS[key]
        elif _valid(level):
            level = None
        if _valid(r["weight"]) and r["weight"] <= 0:
            errors.add(f"{where}.weight", f"{r['weight']:g} is not positive; give a weight > 0 (1 by default)")
        if _valid(r["min_share"]) and not 0.0 < r["min_share"] <= 1.0:
            errors.add(f"{where}.min_share", f"{r['min_share']:g} is outside (0, 1]; give the share of the area "
                       "that must meet the level, for example 0.9")
        polygon = r["polygon"]
        if polygon is not None and _valid(polygon, r["pedestrians"]) and r["pedestrians"]:
            errors.add(f"{where}.pedestrians", "a requirement's area is a polygon or the pedestrians, not both; "
                       "remove polygon or pedestrians (or write two requirements)")
        elif polygon is not None and _valid(polygon):
            shape = shapely.Polygon(polygon) if len(polygon) >= 3 else None
            if shape is None:
                errors.add(f"{where}.polygon", f"has {len(polygon)} point(s); give at least 3 [x, y] corners, metres")
            elif not shape.is_valid or shape.area <= 0.0:
                errors.add(f"{where}.polygon", "crosses itself or encloses no area "
                           f"({shapely.is_valid_reason(shape)}); list the corners in order around the zone")
            elif _valid(size) and not shape.intersects(shapely.box(0.0, 0.0, size[0], size[1])):
                x0, y0, x1, y1 = shape.bounds
                errors.add(f"{where}.polygon", f"lies wholly outside the ROI [0, {size[0]:g}] x [0, {size[1]:g}] "
                           f"(its box is [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]); give corners in metres in the ROI frame")
        elif _valid(r["pedestrians"]) and r["pedestrians"] and n_pedestrians == 0:
            errors.add(f"{where}.pedestrians", "the scene has no pedestrians to see; add [[pedestrians]] "
                       "or give the requirement a polygon (or neither, for the whole ROI)")
        if len(errors.found) > before or not all(_valid(v) for v in r.values()) or not _valid(density):
            continue
        out.append(Requirement(name=r["name"], px_per_m=float(density), level=level, weight=r["weight"],
                               min_share=r["min_share"], polygon=tuple(polygon or ()), pedestrians=r["pedestrians"]))
    _unique_names(names, "requirements", "requirement", errors)
    return out


def _above_heightmap(position: tuple[float, float, float], field: str, heights: np.ndarray, cell: float,
                     errors: ErrorList) -> None:
    """Refuse a camera centre at or below the heightmap's top in its cell (inside a building or the ground)."""
    x, y, z = position
    ny, nx = heights.shape
    col, row = min(int(x // cell), nx - 1), min(int(y // cell), ny - 1)
    top = float(heights[row, col])
    if z <= top:
        errors.add(field, f"({x:g}, {y:g}, {z:g}) is at or below the heightmap's top "
                   f"({top:.2f} m in cell row {row}, column {col} from the south-west); raise it above {top:.2f} m or move it")


def _check_position(position: Any, field: str, what: str, size: Any, buildings: list[tuple[int, Building]],
                    errors: ErrorList, ground_at_zero: bool = True) -> None:
    """Refuse a camera centre (a camera's or a mount's) outside the ROI, too high, or inside a box building.

    ``ground_at_zero``: the scene is flat, so z <= 0 is below the ground (with
    terrain the ground has its own height: :func:`_above_heightmap`, or the site).
    """
    if not _valid(position):
        return
    x, y, z = position
    if _valid(size) and not (0.0 <= x <= size[0] and 0.0 <= y <= size[1]):
        errors.add(field, f"({x:g}, {y:g}) lies outside the ROI [0, {size[0]:g}] x [0, {size[1]:g}]; move the {what} inside")
    elif ground_at_zero and z <= 0:
        errors.add(field, f"height {z:g} is not above the ground; give z > 0 metres")
    elif z > defaults.MAX_CAMERA_HEIGHT:
        errors.add(field, f"height {z:g} m is above the highest mount ptz3d models "
                   f"({defaults.MAX_CAMERA_HEIGHT:g} m); give the mounting height in metres (is it in millimetres?)")
    else:
        inside = next(((j, b) for j, b in buildings if b.contains(position)), None)
        if inside is not None:
            j, b = inside
            errors.add(field, f"({x:g}, {y:g}, {z:g}) is inside buildings[{j}]; move it outside or above the roof (z > {b.size[2]:g})")


def _check_lens(t: dict[str, Any], where: str, errors: ErrorList) -> None:
    """Check the lens keys of a camera or a camera model (degrees, :data:`LENS_FIELDS`); a refused one becomes INVALID.

    hfov in (0, 180); a resolution of at most RENDER_MAX_SIDE a side; a zoom
    range within [1, MAX_ZOOM]; a tilt range within [-90, 90]; speeds and the zoom time > 0.
    """
    if _valid(t["hfov"]) and not 0.0 < t["hfov"] < 180.0:
        errors.add(f"{where}.hfov", f"{t['hfov']:g} is outside (0, 180) degrees; give the field of view at zoom 1")
        t["hfov"] = INVALID
    if _valid(t["resolution"]) and max(t["resolution"]) > defaults.RENDER_MAX_SIDE:
        errors.add(f"{where}.resolution", f"{list(t['resolution'])} is larger than {defaults.RENDER_MAX_SIDE} pixels a side "
                   "(what an offscreen GL framebuffer holds, and twice an 8K sensor); give the camera's image size in pixels")
        t["resolution"] = INVALID
    if _valid(t["zoom_range"]):
        lo, hi = t["zoom_range"]
        if not 1.0 <= lo <= hi:
            errors.add(f"{where}.zoom_range", f"{[lo, hi]} is not an interval within [1, inf); give [min, max] with 1 <= min <= max")
            t["zoom_range"] = INVALID
        elif hi > defaults.MAX_ZOOM:
            errors.add(f"{where}.zoom_range", f"the maximum zoom {hi:g} is above {defaults.MAX_ZOOM:g}; give the lens's optical zoom range")
            t["zoom_range"] = INVALID
    if _valid(t["tilt_range"]):
        tlo, thi = t["tilt_range"]
        if not -90.0 <= tlo <= thi <= 90.0:
            errors.add(f"{where}.tilt_range", f"{[tlo, thi]} is not an interval within [-90, 90]; give [min, max] degrees")
            t["tilt_range"] = INVALID
    for key, what in (("pan_speed", "degrees per second of pan"), ("tilt_speed", "degrees per second of tilt"),
                      ("zoom_time", "seconds from one end of the zoom range to the other")):
        if _valid(t[key]) and not t[key] > 0.0:
            errors.add(f"{where}.{key}", f"{t[key]:g} is not positive; give the {what}, > 0")
            t[key] = INVALID


def _shown(v: Any) -> str:
    """A number or a list of numbers as an error line shows it."""
    return f"{v:g}" if isinstance(v, float) else "[" + ", ".join(f"{x:g}" for x in v) + "]"


def _same(a: Any, b: Any) -> bool:
    """Two values of a lens key agree (numbers to 1e-9, what a written file keeps)."""
    a, b = (a,) if isinstance(a, float) else a, (b,) if isinstance(b, float) else b
    return all(math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-9) for x, y in zip(a, b))


def _unknown_model(name: str, lens_of: dict[str, tuple[int, dict[str, Any]]]) -> str:
    """The ``problem; fix`` of a name that no [[camera_models]] entry has."""
    shown = repr(name)[:40]
    names = [n for n, (_, lens) in lens_of.items() if _valid(*lens.values())]  # refused ones are not offered
    if not names:
        return f"unknown model {shown}; add a [[camera_models]] entry with name = {shown} (the scene has none)"
    listed = ", ".join(names[:10]) + (f", ... ({len(names)} in all)" if len(names) > 10 else "")
    return f"unknown model {shown}; use one of: {listed}"


def _camera_models(rows: list[dict[str, Any] | None], errors: ErrorList
                   ) -> tuple[list[CameraModel], dict[str, tuple[int, dict[str, Any]]]]:
    """Cross-field checks of the camera models, then their records (degrees to radians).

    Also returns each name's index and checked lens keys (degrees), which a
    camera naming the model takes; all INVALID for a model that was refused
    (an unsafe name included), so that what names it is skipped, not reported again.
    """
    out, names, lens_of = [], [], {}
    for k, t in enumerate(rows):
        if t is None:
            continue
        where = f"camera_models[{k}]"
        before = len(errors.found)
        _safe_name(t["name"], k, where, names, errors)
        _check_lens(t, where, errors)
        if _valid(t["cost"]) and t["cost"] <= 0:
            errors.add(f"{where}.cost", f"{t['cost']:g} is not positive; give what one camera of this model costs, > 0 (1 by default)")
        good = len(errors.found) == before and all(_valid(v) for v in t.values())
        if _valid(t["name"]) and t["name"] not in lens_of:
            lens_of[t["name"]] = (k, {key: t[key] if good else INVALID for key in LENS_FIELDS})
        if good:
            out.append(CameraModel(name=t["name"], hfov=math.radians(t["hfov"]), resolution=t["resolution"],
                                   zoom_range=t["zoom_range"], tilt_range=tuple(math.radians(v) for v in t["tilt_range"]),
                                   cost=t["cost"], pan_speed=math.radians(t["pan_speed"]),
                                   tilt_speed=math.radians(t["tilt_speed"]), zoom_time=t["zoom_time"]))
    _unique_names(names, "camera_models", "camera model", errors)
    return out, lens_of


def _mounts(rows: list[dict[str, Any] | None], lens_of: dict[str, tuple[int, dict[str, Any]]], size: Any,
            buildings: list[tuple[int, Building]], flat: bool, terrain: tuple[np.ndarray, float] | None,
            errors: ErrorList) -> list[Mount]:
    """Cross-field checks of the mounts, then their records (kind ``"scene"``).

    ``flat``: the scene has no mesh or heightmap, so a ``position`` needs z > 0;
    ``terrain``: a heightmap's heights and cell side, whose top a ``position``
    must clear. Mesh buildings are the site's to check.
    """
    out, names = [], []
    for i, m in enumerate(rows):
        if m is None:
            continue
        where = f"mounts[{i}]"
        before = len(errors.found)
        _safe_name(m["name"], i, where, names, errors)
        position, ground, height = m["position"], m["ground"], m["height"]
        if position is not None and ground is not None:
            errors.add(f"{where}.ground", "a mount has a position or a pole's ground (with height), not both; "
                       "remove ground, or remove position")
        elif position is None and ground is None:
            errors.add(f"{where}.position", "missing; give position = [x, y, z] (the camera centre, metres) "
                       "or ground = [x, y] with height (a pole's foot, and its height above the ground there)")
        elif position is not None:
            if height is not None and _valid(height):
                errors.add(f"{where}.height", "applies to a pole (ground = [x, y]) only; remove it "
                           "(position's z is the height) or give ground instead of position")
            before_position = len(errors.found)
            _check_position(position, f"{where}.position", "mount", size, buildings, errors, ground_at_zero=flat)
            if terrain is not None and _valid(position) and len(errors.found) == before_position:
                _above_heightmap(position, f"{where}.position", *terrain, errors)
        else:
            if height is None:
                errors.add(f"{where}.height", "missing; give the pole's height above the ground at its foot, metres")
            elif _valid(height) and not 0.0 < height <= defaults.MAX_CAMERA_HEIGHT:
                errors.add(f"{where}.height", f"{height:g} is outside (0, {defaults.MAX_CAMERA_HEIGHT:g}] m; "
                           "give the pole's height above the ground in metres")
            if _valid(ground):
                x, y = ground
                inside = next((j for j, b in buildings if b.contains_xy(x, y)), None)
                if _valid(size) and not (0.0 <= x <= size[0] and 0.0 <= y <= size[1]):
                    errors.add(f"{where}.ground", f"({x:g}, {y:g}) lies outside the ROI [0, {size[0]:g}] x [0, {size[1]:g}]; "
                               "move the mount inside")
                elif inside is not None:
                    errors.add(f"{where}.ground", f"({x:g}, {y:g}) is inside buildings[{inside}]'s footprint, and a pole "
                               "stands on open ground; move its foot off the building, or give position = [x, y, z] "
                               "for a mount on it")
        if _valid(m["cost"]) and m["cost"] <= 0:
            errors.add(f"{where}.cost", f"{m['cost']:g} is not positive; give what installing a camera here costs, > 0 (1 by default)")
        models = m["models"]
        if models is not None and _valid(models):
            if not models:
                errors.add(f"{where}.models", "is empty, so no camera model fits; list the [[camera_models]] names "
                           "that fit, or remove models (then every model fits)")
            seen = set()
            for name in models:
                if name in seen:
                    errors.add(f"{where}.models", f"lists {repr(name)[:40]} twice; list each model once")
                elif name not in lens_of:
                    errors.add(f"{where}.models", _unknown_model(name, lens_of))
                seen.add(name)
        if len(errors.found) > before or not all(_valid(v) for v in m.values()):
            continue
        out.append(Mount(name=m["name"], position=position, ground=ground, height=height, cost=m["cost"],
                         models=tuple(models or ()), kind="scene"))
    _unique_names(names, "mounts", "mount", errors)
    return out


def _camera_lens(c: dict[str, Any], i: int, lens_of: dict[str, tuple[int, dict[str, Any]]], errors: ErrorList) -> None:
    """Fill in the lens keys a camera leaves out (degrees): its model's, else the defaults.

    A key the camera gives must equal its model's; one that differs, or a model
    that no [[camera_models]] entry has, is refused.
    """
    name = c["model"]
    if name is None:
        for key, spec in LENS_FIELDS.items():
            if c[key] is None:
                c[key] = spec.default
        return
    if _valid(name) and name not in lens_of:
        errors.add(f"cameras[{i}].model", _unknown_model(name, lens_of))
    if not _valid(name) or name not in lens_of:
        for key in LENS_FIELDS:  # the lens is unknown: the checks that read it are skipped
            if c[key] is None:
                c[key] = INVALID
        return
    k, lens = lens_of[name]
    for key in LENS_FIELDS:
        given, model_value = c[key], lens[key]
        if given is None:
            c[key] = model_value
        elif _valid(given, model_value) and not _same(given, model_value):
            errors.add(f"cameras[{i}].{key}", f"{_shown(given)} differs from camera_models[{k}] ({name}: {_shown(model_value)}); "
                       "remove it (the model gives it) or remove model")


def _camera(c: dict[str, Any], i: int, size: Any, buildings: list[tuple[int, Building]], path: Path | None,
            errors: ErrorList) -> PTZCamera | None:
    """Cross-field checks of one camera, then the record (degrees to radians); None when refused.

    Its lens keys are filled in first (:func:`_camera_lens`).
    """
    where = f"cameras[{i}]"
    before = len(errors.found)
    _check_position(c["position"], f"{where}.position", "camera", size, buildings, errors)
    _check_lens(c, where, errors)
    if _valid(c["zoom_range"], c["zoom"]):
        lo, hi = c["zoom_range"]
        if not lo <= c["zoom"] <= hi:
            errors.add(f"{where}.zoom", f"{c['zoom']:g} is outside zoom_range [{lo:g}, {hi:g}]; use a zoom within it")
    if _valid(c["tilt_range"], c["tilt"]):
        tlo, thi = c["tilt_range"]
        if not tlo <= c["tilt"] <= thi:
            errors.add(f"{where}.tilt", f"{c['tilt']:g} is outside tilt_range [{tlo:g}, {thi:g}]; use a tilt within it (90 = straight down)")
    pano = _referenced_file(c["panorama"], f"{where}.panorama", "panorama", path, errors)
    onvif = _onvif(c["onvif"], f"{where}.onvif", errors)
    if len(errors.found) > before or not all(_valid(v) for v in c.values()):
        return None
    cam = PTZCamera(
        name=c["name"], position=c["position"], pan=math.radians(c["pan"]), tilt=math.radians(c["tilt"]),
        zoom=c["zoom"], hfov=math.radians(c["hfov"]), resolution=c["resolution"],
        zoom_range=c["zoom_range"], tilt_range=(math.radians(c["tilt_range"][0]), math.radians(c["tilt_range"][1])),
        panorama=None if pano is None else str(pano), pano_yaw_offset=math.radians(c["pano_yaw_offset"]),
        onvif=onvif, model=c["model"], pan_speed=math.radians(c["pan_speed"]), tilt_speed=math.radians(c["tilt_speed"]),
        zoom_time=c["zoom_time"],
    )
    return cam.pinned() if c["fixed"] else cam


def _onvif(raw: Any, where: str, errors: ErrorList) -> OnvifMapping | None:
    """A camera's checked ``onvif`` table as an :class:`~ptz3d.camera.OnvifMapping` (radians); None without one.

    Senses are +1 or -1; ranges are [min, max] with min < max: a pan range
    within one turn, a tilt range within [-90, 90] degrees, a zoom range of
    factors >= 1; the profile token a string of 1 to 64 printable characters.
    """
    if raw is None or not _valid(raw):
        return raw
    t = _table(raw, ONVIF_FIELDS, where, errors)
    if t is None:
        return INVALID
    before = len(errors.found)
    for key in ("pan_sense", "tilt_sense"):
        if _valid(t[key]) and t[key] is not None and t[key] not in (-1.0, 1.0):
            errors.add(f"{where}.{key}", f"{t[key]:g} is not a sense; give 1 (the axis turns like ptz3d's angle) or -1 (the other way)")
    limits = {"pan_range": ("a pan range", -math.inf, math.inf), "tilt_range": ("a tilt range", -90.0, 90.0),
              "zoom_range": ("a zoom range", 1.0, math.inf)}
    for key, (what, least, most) in limits.items():
        if not _valid(t[key]) or t[key] is None:
            continue
        lo, hi = t[key]
        if not lo < hi:
            errors.add(f"{where}.{key}", f"{[lo, hi]} is reversed or empty; give [min, max] with min < max")
        elif not least <= lo <= hi <= most:
            errors.add(f"{where}.{key}", f"{[lo, hi]} is not {what} within [{least:g}, {most:g}]; give [min, max] within it")
        elif key == "pan_range" and hi - lo > 360.0:
            errors.add(f"{where}.{key}", f"{[lo, hi]} spans {hi - lo:g} degrees, more than a full turn; give a range of at most 360 degrees")
    profile = t["profile"]
    if _valid(profile) and profile is not None:
        if not 1 <= len(profile) <= defaults.MAX_NAME_LENGTH or control_characters(profile):
            errors.add(f"{where}.profile", f"{ascii(profile)[:80]} is not a profile token; give the camera's media profile "
                       f"token, 1 to {defaults.MAX_NAME_LENGTH} printable characters")
    if len(errors.found) > before or not all(_valid(v) for v in t.values()):
        return INVALID
    given = {k: v for k, v in t.items() if v is not None}  # the keys left out take OnvifMapping's defaults
    if "pan_zero" in given:
        given["pan_zero"] = math.radians(given["pan_zero"])
    for key in ("pan_range", "tilt_range"):
        if key in given:
            given[key] = tuple(math.radians(v) for v in given[key])
    for key in ("pan_sense", "tilt_sense"):
        if key in given:
            given[key] = int(given[key])
    return OnvifMapping(**given)
