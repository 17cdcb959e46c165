"""The Scene: region of interest, buildings, targets, pedestrians and cameras.

Plain frozen records. Reading, validating and writing them is :mod:`ptz3d.io`;
the sampling grid is :mod:`ptz3d.grid`. Lengths are metres in the world frame
(x east, y north, z up, ground at z = 0); the region of interest (ROI) runs from
(0, 0) to ``size``, optionally narrowed by a mask of cells (``roi_mask``).

A scene's geometry beyond its box buildings comes from a mesh file or from a
heightmap (:mod:`ptz3d.terrain`), never both.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera


@dataclasses.dataclass(frozen=True)
class Building:
    """An axis-aligned box standing on the ground.

    corner : (x, y) of its minimum corner, metres.
    size : (length along x, width along y, height), metres.
    """

    corner: tuple[float, float]
    size: tuple[float, float, float]

    def contains_xy(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where ground points lie inside the footprint (borders included)."""
        x0, y0 = self.corner
        return (x >= x0) & (x <= x0 + self.size[0]) & (y >= y0) & (y <= y0 + self.size[1])

    def contains(self, point: np.ndarray) -> bool:
        """True when a 3D point lies inside the box (borders included)."""
        p = np.asarray(point, dtype=float)
        return bool(self.contains_xy(p[0], p[1])) and 0.0 <= p[2] <= self.size[2]


@dataclasses.dataclass(frozen=True)
class Target:
    """An important region: a disk on the ground (2026 paper eq. 3, 11)."""

    position: tuple[float, float]
    radius: float


@dataclasses.dataclass(frozen=True)
class Pedestrian:
    """A pedestrian; static at ``position`` unless a ``path`` is walked at ``speed``.

    heading is degrees (file convention, like pan); height and width metres.
    """

    name: str
    position: tuple[float, float]
    heading: float = 0.0
    height: float = 1.8
    width: float = 0.4
    path: tuple[tuple[float, float], ...] = ()
    speed: float = 0.5
    loop: bool = False


@dataclasses.dataclass(frozen=True)
class Requirement:
    """One operational requirement (EN 62676-4): what must be seen where, and how well.

    name : a safe name, unique in its scene.
    level : the DORI level's name (``"detect"``, ``"observe"``, ``"recognise"``,
        ``"identify"``), or None for a density given as a number.
    px_per_m : the pixel density the area must get, px/m (the level's, or the number).
    weight : > 0, its share of the requirement score.
    min_share : in (0, 1], the share of the area that must meet the density.
    polygon : ((x, y), ...) metres in the ROI frame, or empty: the area is then
        the scene's pedestrians (``pedestrians``) or the whole ROI.
    pedestrians : the area is the scene's pedestrians.
    """

    name: str
    px_per_m: float
    level: str | None = None
    weight: float = 1.0
    min_share: float = 1.0
    polygon: tuple[tuple[float, float], ...] = ()
    pedestrians: bool = False

    @property
    def area(self) -> str:
        """``"polygon"``, ``"pedestrians"`` or ``"roi"``: what the requirement asks to be seen."""
        return "polygon" if self.polygon else "pedestrians" if self.pedestrians else "roi"


@dataclasses.dataclass(frozen=True)
class CameraModel:
    """A camera model a mount may take (``[[camera_models]]``): its lens, sensor and price.

    hfov : horizontal field of view at zoom 1, radians.
    resolution : (width, height) pixels.
    zoom_range : (min, max) optical zoom factors.
    tilt_range : (min, max) radians below the horizon.
    cost : > 0, what one camera of this model costs (in the scene's own unit; 1 by default).
    pan_speed, tilt_speed : radians per second between presets; zoom_time : seconds through the zoom range.
    """

    name: str
    hfov: float
    resolution: tuple[int, int]
    zoom_range: tuple[float, float]
    tilt_range: tuple[float, float]
    cost: float = 1.0
    pan_speed: float = math.radians(defaults.PAN_SPEED_DEG_S)
    tilt_speed: float = math.radians(defaults.TILT_SPEED_DEG_S)
    zoom_time: float = defaults.ZOOM_TIME_S


@dataclasses.dataclass(frozen=True)
class Mount:
    """A place a camera could go (``[[mounts]]``): a pole, a wall bracket, a roof edge.

    name : a safe name, unique in its scene; a camera placed there takes it.
    position : (x, y, z) metres, the camera centre; or None with ``ground`` and ``height``.
    ground : (x, y) metres of a pole's foot, whose ``height`` above the ground there
        gives the centre (:func:`ptz3d.mounts.mount_positions` reads the ground height off the grid).
    cost : > 0, what installing a camera there costs (1 by default); a camera's cost is
        its mount's plus its model's.
    models : names of the camera models that fit; empty: every model of the scene.
    kind : where it came from: ``"scene"`` (the file), or ``"pole"``, ``"wall"``,
        ``"roof"`` (:func:`ptz3d.mounts.auto_mounts`), or ``"camera"`` (a scene camera's position).
    """

    name: str
    position: tuple[float, float, float] | None = None
    ground: tuple[float, float] | None = None
    height: float | None = None
    cost: float = 1.0
    models: tuple[str, ...] = ()
    kind: str = "scene"


@dataclasses.dataclass(frozen=True)
class Scene:
    """Everything ptz3d knows about a place.

    Attributes
    ----------
    name : str
    size : (float, float)
        ROI extent along x and y, metres.
    interval : float
        Ground sampling step, metres.
    buildings, targets, pedestrians, cameras : tuples of records
    requirements : tuple of Requirement
        What must be seen and how well (:mod:`ptz3d.requirements`); empty:
        the implicit requirement, detect over the ROI as rho weighs it.
    mounts : tuple of Mount
        Candidate places for cameras (``ptz3d plan``, :mod:`ptz3d.placement`).
    camera_models : tuple of CameraModel
        The camera models a mount may take; a camera may name one (``PTZCamera.model``).
    mesh : Path or None
        Absolute path of the mesh file the scene's terrain and obstacles come
        from (None on a heightmap scene). :attr:`has_terrain` says whether the
        scene brings its own ground; :func:`ptz3d.site.scene_mesh` builds the
        occluders.
    up, units, origin
        How to read a mesh file: up axis, metres per mesh unit, and the mesh
        point (metres) that maps to the scene origin.
    heightmap : Path or None
        Absolute path of a heightmap (``.npy`` or greyscale PNG, file row 0 at
        the north, see :mod:`ptz3d.terrain`); its cells are ``interval``
        metres square and ``size`` is its extent.
    height_scale : float
        Metres per unit of the heightmap file.
    roi_mask : Path or None
        Absolute path of a mask of the ROI's cells (nonzero = in the ROI, same
        orientation as a heightmap); None: every ground cell.
    source : Path or None
        The file this scene was read from, for error messages and relative paths.
    pedestrians_occlude : bool
        The pedestrians' bodies hide the ground samples and the other
        pedestrians behind them in the coverage model (:mod:`ptz3d.occlusion`);
        off for the papers' static tables, whose model has no such occlusion.
    crs : str or None
        The projected CRS (metres) the scene's x and y are eastings and northings of, less
        ``geo_origin``'s (:mod:`ptz3d.geo.frame`); None: the scene is not placed on the Earth.
    geo_origin : (float, float) or None
        Longitude and latitude (degrees, WGS 84) of the scene's (0, 0); given with ``crs``.
    """

    name: str
    size: tuple[float, float]
    interval: float
    buildings: tuple[Building, ...] = ()
    targets: tuple[Target, ...] = ()
    pedestrians: tuple[Pedestrian, ...] = ()
    cameras: tuple[PTZCamera, ...] = ()
    mesh: Path | None = None
    up: str = "z"
    units: float = 1.0
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: Path | None = None
    heightmap: Path | None = None
    height_scale: float = 1.0
    roi_mask: Path | None = None
    pedestrians_occlude: bool = True
    requirements: tuple[Requirement, ...] = ()
    mounts: tuple[Mount, ...] = ()
    camera_models: tuple[CameraModel, ...] = ()
    crs: str | None = None
    geo_origin: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if (self.crs is None) != (self.geo_origin is None):
            raise ValueError(f"scene {self.name}: crs and geo_origin come together")
        if self.heightmap is not None and self.mesh is not None:
            raise ValueError(f"scene {self.name}: a scene has a mesh or a heightmap, not both")
        for key in ("mesh", "heightmap", "roi_mask"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, Path(getattr(self, key)))

    @property
    def has_terrain(self) -> bool:
        """The scene brings its own ground (a mesh file or a heightmap); otherwise it is flat at z = 0."""
        return self.mesh is not None or self.heightmap is not None

    def with_cameras(self, cameras: list[PTZCamera] | tuple[PTZCamera, ...]) -> "Scene":
        """A copy with other cameras (for example the solved PTZ values)."""
        return dataclasses.replace(self, cameras=tuple(cameras))
