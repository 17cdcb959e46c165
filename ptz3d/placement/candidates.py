"""Candidates: the camera models a mount takes, and every (mount, model) pair as a camera at the mount's centre."""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.errors import SceneError, UsageError
from ptz3d.mounts import auto_mounts, check_mounts, mount_positions
from ptz3d.scene import CameraModel, Mount
from ptz3d.site import Site

# The camera of a scene without [[camera_models]]: ptz3d's default (DESIGN.md section 3).
DEFAULT_MODEL = CameraModel("default", math.radians(defaults.HFOV_DEG), tuple(defaults.RESOLUTION),
                            tuple(defaults.ZOOM_RANGE), tuple(math.radians(t) for t in defaults.TILT_RANGE_DEG), 1.0)
MOUNT_SOURCES = ("scene", "auto", "both")
OWN_LENS = "own"          # the model column of an installed camera that names no [[camera_models]] entry


class Candidate(NamedTuple):
    """One camera that could be installed.

    mount : int, its mount's number in the plan's mounts.
    model : str, the camera model's name (a scene camera's own lens: its model, or its name).
    camera : PTZCamera at the mount's centre with the model's lens, named after the mount.
    cost : the mount's cost plus the model's.
    """

    mount: int
    model: str
    camera: PTZCamera
    cost: float


def scene_models(models: Sequence[CameraModel]) -> tuple[CameraModel, ...]:
    """The models a mount may take: the scene's, or ptz3d's default camera when it names none."""
    return tuple(models) if models else (DEFAULT_MODEL,)


def make_candidates(mounts: Sequence[Mount], positions: np.ndarray, models: Sequence[CameraModel],
                    cameras: Sequence[PTZCamera] = ()) -> tuple[list[Mount], list[Candidate]]:
    """Every (mount, model) candidate, and the scene cameras' positions as mounts of their own lens.

    ``positions`` : (len(mounts), 3) each mount's centre (:func:`ptz3d.mounts.mount_positions`).
    A mount takes each of its ``models`` (all of ``models`` when it names none);
    a scene camera is a mount of kind ``"camera"`` with one candidate, itself
    (its model, or :data:`OWN_LENS`), that costs nothing: it is installed
    already, so a budget pays for new cameras only.
    Returns ``(mounts, candidates)``, the mounts in candidate order: the
    given ones, then one per camera.
    """
    models = scene_models(models)
    by_name = {m.name: m for m in models}
    out: list[Candidate] = []
    all_mounts = list(mounts)
    for m, (mount, pos) in enumerate(zip(mounts, np.asarray(positions, dtype=float).reshape(-1, 3))):
        for model in (by_name[n] for n in mount.models) if mount.models else models:
            cam = PTZCamera(mount.name, tuple(pos), pan=0.0, tilt=float(np.clip(math.radians(defaults.DRAFT_TILT_DEG),
                                                                                   *model.tilt_range)),
                            zoom=float(model.zoom_range[0]), hfov=model.hfov, resolution=model.resolution,
                            zoom_range=model.zoom_range, tilt_range=model.tilt_range, pan_speed=model.pan_speed,
                            tilt_speed=model.tilt_speed, zoom_time=model.zoom_time,
                            model=model.name if model is not DEFAULT_MODEL else None)
            out.append(Candidate(m, model.name, cam, float(mount.cost + model.cost)))
    for cam in cameras:
        all_mounts.append(Mount(cam.name, position=tuple(cam.position), cost=0.0, kind="camera"))
        out.append(Candidate(len(all_mounts) - 1, cam.model or OWN_LENS, cam, 0.0))
    return all_mounts, out


def plan_candidates(site: Site, source: str) -> tuple[list[Mount], list[Candidate]]:
    """The mounts and candidates of ``--mounts source``: ``scene`` (the scene's mounts and cameras),
    ``auto`` (:func:`ptz3d.mounts.auto_mounts`) or ``both``.

    The scene's mounts are checked against the site (:func:`ptz3d.mounts.check_mounts`).

    Raises
    ------
    SceneError
        A scene mount inside a building, below the ground or outside the ROI;
        a mount named like a scene camera (the chosen camera takes its mount's name).
    UsageError
        No candidate at all.
    """
    scene = site.scene
    mounts: list[Mount] = []
    cameras: tuple[PTZCamera, ...] = ()
    if source in ("scene", "both"):
        mounts += list(scene.mounts)
        cameras = scene.cameras
        taken = {c.name.casefold() for c in cameras}
        for i, m in enumerate(scene.mounts):
            if m.name.casefold() in taken:
                raise SceneError(scene.source, f"mounts[{i}].name", f"{m.name!r} is also a camera's name, and a camera "
                                 "placed on a mount takes its name; rename the mount or the camera")
    positions = mount_positions(mounts, site.grid)
    check_mounts(mounts, positions, site.grid, site.roi, scene.source)
    if source in ("auto", "both"):
        auto = auto_mounts(site)
        taken = {m.name.casefold() for m in mounts} | {c.name.casefold() for c in cameras}
        auto = [m for m in auto if m.name.casefold() not in taken]
        mounts += auto
        positions = np.concatenate([positions.reshape(-1, 3), mount_positions(auto, site.grid).reshape(-1, 3)])
    all_mounts, candidates = make_candidates(mounts, positions, scene.camera_models, cameras)
    if not candidates:
        hint = {"scene": "the scene has no [[mounts]] and no [[cameras]]; add some, or use --mounts auto",
                "auto": "no open ground, facade or roof edge was found for a mount; add [[mounts]] and use --mounts scene",
                "both": "add [[mounts]] to the scene"}[source]
        raise UsageError(f"--mounts {source}: no candidate mount; {hint}")
    return all_mounts, candidates
