"""Writing scene files (schema v1, TOML or JSON), in the form :mod:`ptz3d.files.scene_file` reads.

Angles are written in degrees, rounded so that a round trip prints clean
numbers. A reader takes only files in the scene file's folder or below, so a
written scene is self-contained: every file it refers to (mesh and the mesh's
own resources, heightmap, ROI mask, panoramas) that lies outside the folder
it is written into is brought in first (:func:`bring_files`: a hard link, or
a copy across file systems), at its path relative to the scene it came from,
and named by that relative path.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ptz3d import defaults
from ptz3d.camera import OnvifMapping, PTZCamera
from ptz3d.files.atomic import atomic_write_text
from ptz3d.files.scene_file import SCHEMA_VERSION
from ptz3d.mesh import mesh_resources
from ptz3d.scene import CameraModel, Mount, Requirement, Scene


def _deg(rad: float) -> float:
    """Radians to degrees, rounded to 1e-9 so that a round trip prints clean numbers."""
    return round(math.degrees(rad), 9)


def _file_path(path: str | Path, relative_to: Path | None) -> str:
    """How a written scene names a file it refers to: relative to the scene's folder
    when the file lies inside it, else absolute (what :func:`scene_to_dict` gives
    for a scene not brought together; a reader refuses it)."""
    path = Path(path).resolve()
    if relative_to is not None and path.is_relative_to(Path(relative_to).resolve()):
        return os.path.relpath(path, Path(relative_to).resolve())
    return str(path)


def _lens_to_dict(lens: PTZCamera | CameraModel) -> dict[str, Any]:
    """The lens keys of a camera or a camera model (degrees); its speeds only where they are not the defaults,
    so that scenes without speeds are written as before."""
    doc = {"hfov": _deg(lens.hfov), "resolution": list(lens.resolution), "zoom_range": list(lens.zoom_range),
           "tilt_range": [_deg(t) for t in lens.tilt_range]}
    speeds = {"pan_speed": (_deg(lens.pan_speed), defaults.PAN_SPEED_DEG_S),
              "tilt_speed": (_deg(lens.tilt_speed), defaults.TILT_SPEED_DEG_S),
              "zoom_time": (float(lens.zoom_time), defaults.ZOOM_TIME_S)}
    doc.update({k: v for k, (v, default) in speeds.items() if not math.isclose(v, default, rel_tol=1e-9)})
    return doc


def camera_to_dict(cam: PTZCamera, relative_to: Path | None = None, model: CameraModel | None = None) -> dict[str, Any]:
    """One camera as a file table (degrees); a panorama path relative to ``relative_to``.

    A camera of a model (``cam.model``) writes ``model`` and leaves out the lens
    keys the model gives; given ``model``, the record, a lens key that differs
    from it is written, so that a reader refuses it rather than lose it.
    """
    doc = {
        "name": cam.name,
        "position": list(cam.position),
        "pan": _deg(cam.pan),
        "tilt": _deg(cam.tilt),
        "zoom": float(cam.zoom),
    }
    lens = _lens_to_dict(cam)
    if cam.model is not None:
        doc["model"] = cam.model
        given = _lens_to_dict(model) if model is not None else lens
        lens = {k: v for k, v in lens.items() if v != given[k]}
    doc.update(lens)
    if cam.panorama is not None:
        doc["panorama"] = _file_path(cam.panorama, relative_to)
        doc["pano_yaw_offset"] = _deg(cam.pano_yaw_offset)
    if cam.onvif is not None:  # written only when the scene set it, so other scenes are written as before
        doc["onvif"] = onvif_to_dict(cam.onvif)
    if cam.fixed:  # written only when fixed, as other scenes are written as before
        doc["fixed"] = True
    return doc


def onvif_to_dict(mapping: OnvifMapping) -> dict[str, Any]:
    """A camera's ``onvif`` table (degrees); the keys left to the camera (None) are not written."""
    doc: dict[str, Any] = {"pan_zero": _deg(mapping.pan_zero), "pan_sense": mapping.pan_sense,
                           "pan_range": [_deg(v) for v in mapping.pan_range], "tilt_sense": mapping.tilt_sense}
    if mapping.tilt_range is not None:
        doc["tilt_range"] = [_deg(v) for v in mapping.tilt_range]
    if mapping.zoom_range is not None:
        doc["zoom_range"] = list(mapping.zoom_range)
    if mapping.profile is not None:
        doc["profile"] = mapping.profile
    return doc


def camera_model_to_dict(model: CameraModel) -> dict[str, Any]:
    """A ``[[camera_models]]`` table (degrees)."""
    return {"name": model.name, **_lens_to_dict(model), "cost": float(model.cost)}


def mount_to_dict(mount: Mount) -> dict[str, Any]:
    """A ``[[mounts]]`` table: ``position``, or ``ground`` and ``height``, as the record holds them (its kind is not written)."""
    doc: dict[str, Any] = {"name": mount.name}
    if mount.position is not None:
        doc["position"] = list(mount.position)
    if mount.ground is not None:
        doc["ground"] = list(mount.ground)
    if mount.height is not None:
        doc["height"] = float(mount.height)
    doc["cost"] = float(mount.cost)
    if mount.models:  # none: every model fits
        doc["models"] = list(mount.models)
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
    if not scene.pedestrians_occlude:  # written only when off, the default being on
        head["pedestrians_occlude"] = False
    if scene.crs is not None:
        head["crs"] = scene.crs
        head["geo_origin"] = [float(v) for v in scene.geo_origin]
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
    if scene.camera_models:
        doc["camera_models"] = [camera_model_to_dict(m) for m in scene.camera_models]
    if scene.mounts:
        doc["mounts"] = [mount_to_dict(m) for m in scene.mounts]
    if scene.cameras:
        models = {m.name: m for m in scene.camera_models}
        doc["cameras"] = [camera_to_dict(c, relative_to, models.get(c.model)) for c in scene.cameras]
    if scene.requirements:
        doc["requirements"] = [requirement_to_dict(r) for r in scene.requirements]
    return doc


def requirement_to_dict(req: Requirement) -> dict[str, Any]:
    """The file form of an operational requirement: its level by name where it has one."""
    d: dict[str, Any] = {"name": req.name, "level": req.level if req.level is not None else req.px_per_m,
                         "weight": req.weight, "min_share": req.min_share}
    if req.polygon:
        d["polygon"] = [list(p) for p in req.polygon]
    if req.pedestrians:
        d["pedestrians"] = True
    return d


def _link_or_copy(source: Path, dest: Path, rel: Path) -> None:
    """``dest`` (``rel`` in the written scene's folder) becomes the same file as ``source``: a hard link, else a copy."""
    if dest.exists():
        if dest.samefile(source):
            return
        raise ValueError(f"the scene's file {source.name} would land on {rel.as_posix()}, which another file holds; "
                         "rename one of them, or write the scene into another folder")
    dest.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(source, dest)
    except OSError:  # another file system, or links not allowed
        shutil.copy2(source, dest)


def bring_files(scene: Scene, here: str | Path, final: str | Path | None = None) -> Scene:
    """The scene with every file it refers to inside ``final``: those outside are linked or copied into ``here``.

    A file is placed at its path relative to the folder of ``scene.source``
    (where a reader found it, so the path is contained and keeps its
    sub-folders), or at its bare name for a scene built in Python; a mesh's own
    resources (glTF buffers, OBJ materials) follow it. ``final`` is the folder
    the written scene will be read from (default ``here``; a staged output set
    writes into ``here`` and is renamed into ``final``), and the returned
    scene's paths lie there.

    Raises
    ------
    ValueError
        When two different files would land on one path.
    MeshError
        When a mesh resource is a URL or lies outside the mesh's folder.
    """
    here = Path(here).resolve()
    final = here if final is None else Path(final).resolve()
    root = Path(scene.source).resolve().parent if scene.source is not None else None

    def bring(file, rel: Path | None = None) -> Path:
        file = Path(file).resolve()
        if file.is_relative_to(final):
            return file
        if rel is None:
            rel = file.relative_to(root) if root is not None and file.is_relative_to(root) else Path(file.name)
        _link_or_copy(file, here / rel, rel)
        return final / rel

    def bring_mesh(mesh) -> Path:
        placed = bring(mesh)
        if Path(mesh).resolve() != placed:  # it moved: its resources follow, at the same place relative to it
            for res in mesh_resources(mesh):
                bring(res, placed.relative_to(final).parent / res.relative_to(Path(mesh).resolve().parent))
        return placed

    return dataclasses.replace(
        scene,
        mesh=bring_mesh(scene.mesh) if scene.mesh is not None else None,
        heightmap=bring(scene.heightmap) if scene.heightmap is not None else None,
        roi_mask=bring(scene.roi_mask) if scene.roi_mask is not None else None,
        cameras=tuple(dataclasses.replace(c, panorama=str(bring(c.panorama))) if c.panorama is not None else c
                      for c in scene.cameras),
    )


def write_scene(scene: Scene, path: str | Path, folder: str | Path | None = None) -> Path:
    """Write a scene file atomically, with the files it refers to (:func:`bring_files`); TOML unless the suffix is ``.json``.

    Its file paths are relative to ``folder``, the folder the file will be
    read from (default ``path``'s own; a staged output set gives the final
    one, and the files brought in go beside ``path``).
    """
    path = Path(path)
    final = Path(folder if folder is not None else path.parent).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = bring_files(scene, path.parent, final)
    doc = scene_to_dict(scene, relative_to=final)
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
    if isinstance(v, dict):  # an inline table (a camera's onvif); its keys are bare words
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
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
