"""Result files: the ``result.json`` that ``ptz3d solve -o`` writes, and reading it back.

A result document is one JSON object (DESIGN.md section 6): per-camera PTZ
under ``cameras`` (a list of objects with ``name`` and ``pan``, ``tilt`` in
degrees and ``zoom``), the metrics, options, versions and timings. Other
commands (``render``, ``views``, ``alul``) and tools read its pan, tilt and
zoom back onto a scene's cameras by name. A file that cannot be used is a
:class:`~ptz3d.errors.SceneError` (``"<file>: <problem>; <fix>"``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.errors import SceneError
from ptz3d.files.atomic import atomic_write_text
from ptz3d.scene import Scene

RESULT_FILE = "result.json"
_NOT_A_RESULT = "not a ptz3d result.json ({}); give the file `ptz3d solve -o` wrote"


def result_document(run: dict[str, Any], scores: dict[str, Any], scene_file: str | Path | None,
                    versions: dict[str, str]) -> dict[str, Any]:
    """The ``result.json`` document of ``solve -o`` and the web tool's Save.

    ``run`` is a run's fields (:meth:`Result.to_dict`, or a pointing's metrics
    with the same keys); ``scores`` the pointing's per-site shares
    (:meth:`Problem.site_scores`: the reachable share and the requirements
    with theirs); then the scene file's absolute path (None without one) and
    the ``versions`` of the libraries.
    """
    return run | scores | {"scene_file": None if scene_file is None else str(Path(scene_file).resolve()),
                           "versions": versions}


def versions() -> dict:
    """Versions of ptz3d and the libraries a result depends on."""
    import importlib.metadata as md

    from ptz3d import __version__

    out = {"ptz3d": __version__}
    for name in ("numpy", "scipy", "open3d-cpu", "open3d", "trimesh", "pymoo"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def to_jsonable(value: Any) -> Any:
    """numpy scalars and arrays to plain Python, for ``json.dumps``."""
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_result(path: str | Path, doc: dict[str, Any]) -> Path:
    """Write a result document as indented JSON, atomically; numpy values become plain numbers."""
    path = Path(path)
    atomic_write_text(path, json.dumps(to_jsonable(doc), indent=2) + "\n")
    return path


def read_result(path: str | Path) -> dict[str, dict[str, Any]]:
    """The per-camera rows of a result file, by camera name.

    Raises
    ------
    SceneError
        When the file cannot be read, is not JSON, or has no ``cameras`` list of
        objects with distinct string names.
    """
    return {name: row for name, (_, row) in _rows(path).items()}


def _document(path: str | Path) -> dict[str, Any]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:  # ValueError: not JSON, not UTF-8, or an integer of 4,300+ digits
        raise SceneError(path, "", _NOT_A_RESULT.format(type(err).__name__)) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("cameras"), list):
        raise SceneError(path, "", _NOT_A_RESULT.format("KeyError" if isinstance(doc, dict) else "not an object"))
    return doc


def _rows(path: str | Path, doc: dict[str, Any] | None = None) -> dict[str, tuple[int, dict[str, Any]]]:
    """``name -> (index in the file, row)`` of a result's cameras."""
    doc = _document(path) if doc is None else doc
    rows: dict[str, tuple[int, dict[str, Any]]] = {}
    for j, row in enumerate(doc["cameras"]):
        if not isinstance(row, dict) or not isinstance(row.get("name"), str):
            raise SceneError(path, f"cameras[{j}].name", _NOT_A_RESULT.format("a camera without a name"))
        if row["name"] in rows:
            raise SceneError(path, f"cameras[{j}].name", f"{ascii(row['name'])} is listed twice; give the file `ptz3d solve -o` wrote")
        rows[row["name"]] = (j, row)
    return rows


def _angle(path: str | Path, field: str, value: Any, what: str) -> float:
    """A finite number of a camera row; anything else is a SceneError naming the field."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        shown = json.dumps(value)[:40] if isinstance(value, (str, bool)) or value is None else repr(value)[:40]
        raise SceneError(path, field, f"{shown} is not a finite number; give {what} (the file `ptz3d solve -o` wrote has it)")
    return float(value)


def cameras_from_result(scene: Scene, path: str | Path) -> list[PTZCamera]:
    """The scene's cameras with the pan, tilt and zoom a result file gives them (by name).

    The result must have been made for this scene: its cameras are the scene's
    (same names), and when the scene it names (``scene_file``, or the
    ``scene.toml`` that ``solve -o`` writes beside it) can be read, that scene's
    cameras stand where this scene's do. So ``render OUT/scene.toml --result
    OUT/result.json`` works, and a result of another scene is refused rather
    than silently applied.

    Raises
    ------
    SceneError
        A file :func:`read_result` refuses; one made for another scene; or a
        camera row whose ``pan``, ``tilt`` (degrees) or ``zoom`` is missing, not
        a finite number, or outside the camera's tilt or zoom range.
    """
    doc = _document(path)
    rows = _rows(path, doc)
    _check_same_scene(scene, path, doc, rows)
    cams = []
    for cam in scene.cameras:
        j, r = rows[cam.name]
        where = f"cameras[{j}]"
        for key in ("pan", "tilt", "zoom"):
            if key not in r:
                raise SceneError(path, f"{where}.{key}", "missing; give the file `ptz3d solve -o` wrote (every camera has pan, tilt and zoom)")
        pan = _angle(path, f"{where}.pan", r["pan"], "degrees")
        tilt = _angle(path, f"{where}.tilt", r["tilt"], "degrees below the horizon")
        zoom = _angle(path, f"{where}.zoom", r["zoom"], "the zoom factor")
        lo, hi = (math.degrees(t) for t in cam.tilt_range)
        if not lo - 1e-6 <= tilt <= hi + 1e-6:
            raise SceneError(path, f"{where}.tilt", f"{tilt:g} is outside camera {cam.name}'s tilt_range [{lo:g}, {hi:g}]; "
                             "solve this scene again, or pass the scene the result was made for")
        zlo, zhi = cam.zoom_range
        if not zlo * (1 - 1e-9) <= zoom <= zhi * (1 + 1e-9):
            raise SceneError(path, f"{where}.zoom", f"{zoom:g} is outside camera {cam.name}'s zoom_range [{zlo:g}, {zhi:g}]; "
                             "solve this scene again, or pass the scene the result was made for")
        cams.append(cam.with_ptz(pan=math.radians(pan % 360.0), tilt=math.radians(min(max(tilt, lo), hi)),
                                 zoom=min(max(zoom, zlo), zhi)))
    return cams


_MISMATCH_FIX = "solve this scene again, or pass the scene the result was made for"


def _check_same_scene(scene: Scene, path: str | Path, doc: dict[str, Any], rows: dict[str, Any]) -> None:
    """Refuse a result made for another scene: other camera names, or cameras that stand elsewhere."""
    missing = [c.name for c in scene.cameras if c.name not in rows]
    if missing:
        raise SceneError(path, "", f"no camera {missing[0]!r}; {_MISMATCH_FIX}")
    extra = sorted(set(rows) - {c.name for c in scene.cameras})
    if extra:
        raise SceneError(path, "", f"camera {ascii(extra[0])} is not in {scene.source or 'the scene'}; {_MISMATCH_FIX}")
    made_for = doc.get("scene_file")
    if scene.source is not None and isinstance(made_for, str) and _same_file(made_for, scene.source):
        return
    # The scene named in the result, and the one solve -o writes beside it (the solved copy).
    candidates = [Path(made_for)] if isinstance(made_for, str) else []
    candidates.append(Path(path).parent / SCENE_COPY)
    read = []
    for candidate in candidates:
        if scene.source is not None and _same_file(candidate, scene.source):
            return
        other = _readable_scene(candidate)
        if other is None:
            continue
        if _same_mounts(scene, other):
            return
        read.append(candidate)
    if read:
        raise SceneError(path, "scene_file", f"made for {read[0]}, whose cameras stand elsewhere than {scene.source or 'the scene'}'s; "
                         f"{_MISMATCH_FIX}")


# What `ptz3d solve -o OUT` writes beside OUT/result.json: the scene with the solved cameras.
SCENE_COPY = "scene.toml"


def _same_file(a: str | Path, b: str | Path) -> bool:
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, ValueError):
        return False


def _readable_scene(path: Path) -> Scene | None:
    """The scene of ``path``, or None when it is missing or no longer valid (then it proves nothing)."""
    from ptz3d.files.scene_file import read_scene

    try:
        return read_scene(path) if path.is_file() else None
    except (SceneError, OSError, ValueError):
        return None


def _same_mounts(a: Scene, b: Scene, tol: float = 1e-6) -> bool:
    """Whether two scenes have the same cameras (names) at the same positions, within ``tol`` metres."""
    pos_b = {c.name: c.position for c in b.cameras}
    return set(pos_b) == {c.name for c in a.cameras} and all(
        math.dist(c.position, pos_b[c.name]) <= tol for c in a.cameras)


# --------------------------------------------------------------------------
# a plan's section (ptz3d plan), read back by the report and the web tool
# --------------------------------------------------------------------------

GOAL_KINDS = ("cameras", "score", "budget")
# What each ``--mounts`` source offered, in the report's words.
def _field(where: str, problem: str) -> ValueError:
    return ValueError(f"{where}: {problem}; give the result.json that `ptz3d plan -o` wrote")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _field(where, f"{value!r} is not a finite number")
    return float(value)


def _whole(value: Any, where: str) -> int:
    if _number(value, where) != int(value) or value < 0:
        raise _field(where, f"{value!r} is not a whole number >= 0")
    return int(value)


def _text(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise _field(where, f"{value!r} is not a string")
    return value


def _record(row: Any, where: str, keys: dict[str, Any]) -> dict[str, Any]:
    """An object with ``keys`` (name -> check(value, where)), as a plain dict of those keys."""
    if not isinstance(row, dict):
        raise _field(where, "not an object")
    missing = [k for k in keys if k not in row]
    if missing:
        raise _field(f"{where}.{missing[0]}", "missing")
    return {k: check(row[k], f"{where}.{k}") for k, check in keys.items()}


def _records(value: Any, where: str, keys: dict[str, Any]) -> list[dict[str, Any]]:
    if not isinstance(value, list):
        raise _field(where, "not a list")
    return [_record(row, f"{where}[{i}]", keys) for i, row in enumerate(value)]


def _position(value: Any, where: str) -> list[float]:
    if not isinstance(value, list) or len(value) != 3:
        raise _field(where, f"{value!r} is not [x, y, z]")
    return [_number(v, f"{where}[{j}]") for j, v in enumerate(value)]


def read_plan_section(plan: Any) -> dict[str, Any]:
    """A result's ``plan`` section (:meth:`ptz3d.placement.Plan.section`), checked, with the keys the report shows.

    ``goal`` (``kind``: cameras, score or budget; ``value``), ``mounts_source``,
    ``mounts``, ``candidates``, ``cameras``, ``cost``, ``score``, ``ceiling``;
    ``chosen`` (name, mount, kind, model, cost, position, pan, tilt, zoom:
    degrees), ``unused`` (name, kind, position, metres), ``curve`` (cameras,
    cost, score), ``knee`` (cameras, or None), ``chosen_point``, ``removable``
    (camera names). Its timings (``stages``) are left out.

    Raises
    ------
    ValueError
        Naming the first field (``plan.chosen[2].pan``) that is missing or of the wrong type.
    """
    if not isinstance(plan, dict):
        raise _field("plan", "not an object")
    missing = [k for k in ("goal", "mounts_source", "mounts", "candidates", "chosen", "unused", "cameras", "cost",
                           "score", "ceiling", "curve", "knee", "chosen_point", "removable") if k not in plan]
    if missing:
        raise _field(f"plan.{missing[0]}", "missing")
    goal = plan["goal"]
    if not isinstance(goal, dict) or goal.get("kind") not in GOAL_KINDS:
        raise _field("plan.goal.kind", f"not one of {', '.join(GOAL_KINDS)}")
    value = (_whole if goal["kind"] == "cameras" else _number)(goal.get("value"), "plan.goal.value")
    source = _text(plan["mounts_source"], "plan.mounts_source")
    point = {"cameras": _whole, "cost": _number, "score": _number}
    removable = plan["removable"]
    if not isinstance(removable, list):
        raise _field("plan.removable", "not a list")
    return {
        "goal": {"kind": goal["kind"], "value": value},
        "mounts_source": source,
        "mounts": _whole(plan["mounts"], "plan.mounts"),
        "candidates": _whole(plan["candidates"], "plan.candidates"),
        "chosen": _records(plan["chosen"], "plan.chosen", {
            "name": _text, "mount": _text, "kind": _text, "model": _text, "cost": _number, "position": _position,
            "pan": _number, "tilt": _number, "zoom": _number}),
        "unused": _records(plan["unused"], "plan.unused", {"name": _text, "kind": _text, "position": _position}),
        "cameras": _whole(plan["cameras"], "plan.cameras"),
        "cost": _number(plan["cost"], "plan.cost"),
        "score": _number(plan["score"], "plan.score"),
        "ceiling": _number(plan["ceiling"], "plan.ceiling"),
        "curve": _records(plan["curve"], "plan.curve", point),
        "knee": None if plan["knee"] is None else _whole(plan["knee"], "plan.knee"),
        "chosen_point": _record(plan["chosen_point"], "plan.chosen_point", point),
        "removable": [_text(v, f"plan.removable[{i}]") for i, v in enumerate(removable)],
    }
