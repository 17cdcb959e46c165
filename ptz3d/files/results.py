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
        When the file cannot be read, is not JSON, or has no ``cameras`` list of named objects.
    """
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        return {c["name"]: c for c in doc["cameras"]}
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise SceneError(path, "", _NOT_A_RESULT.format(type(err).__name__)) from None


def cameras_from_result(scene: Scene, path: str | Path) -> list[PTZCamera]:
    """The scene's cameras with the pan, tilt and zoom a result file gives them (by name).

    Raises
    ------
    SceneError
        A file :func:`read_result` refuses, one without a camera of the scene,
        or a camera row without finite numbers for ``pan``, ``tilt``, ``zoom``.
    """
    rows = read_result(path)
    cams = []
    for cam in scene.cameras:
        if cam.name not in rows:
            raise SceneError(path, "", f"no camera {cam.name!r}; give the result of a solve of this scene")
        r = rows[cam.name]
        try:
            pan, tilt, zoom = (float(r[k]) for k in ("pan", "tilt", "zoom"))
        except (KeyError, TypeError, ValueError) as err:
            raise SceneError(path, "", _NOT_A_RESULT.format(type(err).__name__)) from None
        if not all(math.isfinite(v) for v in (pan, tilt, zoom)):
            raise SceneError(path, "", _NOT_A_RESULT.format("a value is not finite"))
        cams.append(cam.with_ptz(pan=math.radians(pan), tilt=math.radians(tilt), zoom=zoom))
    return cams
