"""Patrol tours files (``tours.json``): read and check one against a scene, and write one.

``ptz3d patrol -o OUT`` writes ``OUT/tours.json``; ``ptz3d export --format onvif
--tours`` reads it. Both go through this module, so the format lives here:

.. code-block:: json

    {"cycle_s": 60.0,
     "scene": "/abs/path/scene.toml",
     "cameras": [{"name": "C1", "position": [x, y, z],
                  "stops": [{"pan": 30.0, "tilt": 20.0, "zoom": 2.0, "dwell_s": 12.0, "move_s": 0.8}]}],
     "requirements": [{"name": "entrance", "time_share": 0.7, "seen_per_cycle": 0.95,
                       "gap_s": {"median": 10.0, "p95": 40.0, "max": 55.0}}]}

* angles in degrees in ptz3d's convention (``docs/conventions.md``): ``pan``
  counter-clockwise from east, ``tilt`` down from the horizon; ``zoom`` the
  optical zoom factor; the dataclasses here hold **radians**;
* a camera's stops run in order and then start again: ``dwell_s`` is the time
  held at a stop, ``move_s`` the time of the move from it to the next stop (the
  last stop's, back to the first). A camera with one stop holds still;
* ``position`` (metres, world frame) and ``name`` tie the tours to their scene:
  every camera must be a camera of the scene, standing within
  :data:`POSITION_TOL_M` of it;
* ``scene`` may be ``null`` (tours of a scene read from no file);
* ``requirements`` (how the tours fare; the export does not need them) may be
  left out. A ``gap_s`` value of ``null`` is an infinite gap (a reachable
  sample never seen: JSON has no infinity), ``math.inf`` here; ``gap_s`` itself
  ``null``: the requirement has no reachable sample, ``None`` here;
* keys the format does not name are ignored (the patrol may add its own).

:func:`read_tours` checks every field and raises a
:class:`~ptz3d.errors.SceneError` on the first problem: one line,
``<file>: <field>: <problem>; <fix>``. :func:`tours_json` writes the text that
:func:`read_tours` reads back to the same :class:`Tours`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from ptz3d import defaults
from ptz3d.errors import SceneError
from ptz3d.scene import Scene

# How far (metres) a camera's position in tours.json may lie from the scene's: 1 cm, well
# above the rounding of a written file and well below any real re-mounting of a camera.
POSITION_TOL_M = 0.01
# How far (seconds) a camera's dwells and moves together may exceed cycle_s: the rounding
# of times written to the millisecond.
TIME_TOL_S = 1e-3
# How far (degrees) a stop's tilt may stray past the camera's tilt_range, and (relative) its
# zoom past zoom_range, before it is refused: the rounding of the written values. A value
# within it is clamped onto the range.
TILT_TOL_DEG = 1e-6
ZOOM_TOL = 1e-9
# How far a share (time_share, seen_per_cycle) may stray past [0, 1]: the rounding of sums of floats. Clamped.
SHARE_TOL = 1e-9

# The fix of a tours.json that does not belong to the scene it is used with.
OTHER_SCENE_FIX = "run ptz3d patrol on this scene again, or pass the scene the tours were made for"
# The fix of a malformed field.
FORMAT_FIX = "give the tours.json that ptz3d patrol -o wrote"


@dataclasses.dataclass(frozen=True)
class TourStop:
    """One stop of a camera's tour.

    pan, tilt : float
        Radians, ptz3d's convention (pan counter-clockwise from east, in ``[0, 2 pi)``;
        tilt below the horizon, within the camera's ``tilt_range``).
    zoom : float
        Optical zoom factor, within the camera's ``zoom_range``.
    dwell_s : float
        Seconds held at the stop, in ``[0, cycle_s]``.
    move_s : float
        Seconds of the move from this stop to the next (the last stop's: to the first), >= 0.
    """

    pan: float
    tilt: float
    zoom: float
    dwell_s: float
    move_s: float

    def __post_init__(self) -> None:
        for name in ("pan", "tilt", "zoom", "dwell_s", "move_s"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"tour stop: {name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "pan", self.pan % (2.0 * math.pi))
        if self.dwell_s < 0.0 or self.move_s < 0.0:
            raise ValueError(f"tour stop: dwell_s and move_s must be >= 0, got {self.dwell_s}, {self.move_s}")


@dataclasses.dataclass(frozen=True)
class CameraTour:
    """One camera's tour: its stops in the order it runs them.

    name : str
        The scene camera's name.
    position : (3,) tuple of float
        Where the camera stands, world metres: :func:`read_tours` gives the scene
        camera's position (the file's lies within :data:`POSITION_TOL_M` of it).
    stops : tuple of TourStop
        At least one; a single stop is a camera that holds still.
    """

    name: str
    position: tuple[float, float, float]
    stops: tuple[TourStop, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", tuple(float(v) for v in self.position))
        object.__setattr__(self, "stops", tuple(self.stops))
        if len(self.position) != 3:
            raise ValueError(f"tour of {self.name}: position must have 3 values")
        if not self.stops:
            raise ValueError(f"tour of {self.name}: a tour needs at least one stop")

    @property
    def holds_still(self) -> bool:
        """Whether the tour is one stop: the camera is pointed once and does not patrol."""
        return len(self.stops) == 1

    @property
    def duration_s(self) -> float:
        """Seconds of one round: every dwell and every move."""
        return sum(s.dwell_s + s.move_s for s in self.stops)


@dataclasses.dataclass(frozen=True)
class RevisitGaps:
    """Seconds a requirement's reachable samples go unseen between two looks: the median,
    95th percentile and largest over the samples; ``math.inf`` where a sample is never seen."""

    median: float
    p95: float
    max: float


@dataclasses.dataclass(frozen=True)
class RequirementShare:
    """How one requirement fares over a cycle of the tours.

    time_share : float
        Its share met, averaged over the cycle, in [0, 1].
    seen_per_cycle : float
        The share of its area (or pedestrians) met at some time of the cycle, in [0, 1].
    gap_s : RevisitGaps or None
        None: the requirement has no reachable sample.
    """

    name: str
    time_share: float
    seen_per_cycle: float
    gap_s: RevisitGaps | None


@dataclasses.dataclass(frozen=True)
class Tours:
    """The contents of a ``tours.json``: one tour per camera over a common cycle.

    cycle_s : float
        Seconds of the cycle every tour fits in (> 0).
    scene : str or None
        The scene file the tours were made for, as written (None: none was named).
    cameras : tuple of CameraTour
        In the file's order; names distinct.
    requirements : tuple of RequirementShare
    path : str or None
        The file read (for messages); None for tours built in memory.
    """

    cycle_s: float
    scene: str | None
    cameras: tuple[CameraTour, ...]
    requirements: tuple[RequirementShare, ...] = ()
    path: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "cycle_s", float(self.cycle_s))
        object.__setattr__(self, "cameras", tuple(self.cameras))
        object.__setattr__(self, "requirements", tuple(self.requirements))
        if not (math.isfinite(self.cycle_s) and self.cycle_s > 0.0):
            raise ValueError(f"tours: cycle_s must be a positive finite number, got {self.cycle_s}")

    @property
    def names(self) -> tuple[str, ...]:
        """The cameras' names, in order."""
        return tuple(c.name for c in self.cameras)

    def camera(self, name: str) -> CameraTour:
        """The tour of the camera called ``name`` (``KeyError`` when there is none)."""
        for c in self.cameras:
            if c.name == name:
                return c
        raise KeyError(name)


# --------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------

def read_tours(path: str | Path, scene: Scene) -> Tours:
    """Read ``path`` (a ``tours.json``) and check it against ``scene``; degrees in the file, radians out.

    Raises
    ------
    SceneError
        One line naming the file, the field (``cameras[0].stops[2].dwell_s``) and
        the fix, for the first of: a file that cannot be read, is not JSON or is too
        large; a missing field, or one of the wrong type; a value that is not finite;
        ``cycle_s`` <= 0; a ``dwell_s`` below 0 or above ``cycle_s``; a ``move_s``
        below 0; a tour whose dwells and moves take longer than ``cycle_s``; a tilt
        or zoom outside the camera's range; a camera named twice; and tours of
        another scene: a camera name the scene lacks, or a position more than
        :data:`POSITION_TOL_M` from the scene camera's.
    """
    doc = _document(path)
    cycle = _number(path, "cycle_s", _field(path, doc, "cycle_s", "the cycle in seconds"), "the cycle in seconds")
    if cycle <= 0.0:
        raise SceneError(path, "cycle_s", f"{cycle:g} is not a positive number of seconds; {FORMAT_FIX}")
    made_for = _field(path, doc, "scene", "the scene file the tours were made for")
    if made_for is not None and not isinstance(made_for, str):
        raise SceneError(path, "scene", f"{_shown(made_for)} is not a string; give the path of the scene file the tours were made for")
    rows = _list(path, doc, "cameras", "one object per camera")
    if not rows:
        raise SceneError(path, "cameras", f"the list is empty; {FORMAT_FIX} (it has a tour for each camera)")
    by_name = {c.name: c for c in scene.cameras}
    seen: dict[str, int] = {}
    tours = []
    for j, row in enumerate(rows):
        where = f"cameras[{j}]"
        row = _object(path, where, row)
        name = _field(path, row, "name", "the camera's name", where)
        if not isinstance(name, str):
            raise SceneError(path, f"{where}.name", f"{_shown(name)} is not a string; {FORMAT_FIX}")
        if name in seen:
            raise SceneError(path, f"{where}.name", f"{ascii(name)} is listed twice (also cameras[{seen[name]}]); "
                             "give each camera one tour")
        seen[name] = j
        cam = by_name.get(name)
        if cam is None:
            raise SceneError(path, f"{where}.name", f"camera {ascii(name)} is not in {_scene_name(scene)}; {OTHER_SCENE_FIX}")
        position = _position(path, f"{where}.position", _field(path, row, "position", "[x, y, z] in metres", where))
        off = math.dist(position, cam.position)
        if off > POSITION_TOL_M:
            raise SceneError(path, f"{where}.position", f"{_xyz(position)} is {off:.3g} m from camera {ascii(name)} of "
                             f"{_scene_name(scene)}, at {_xyz(cam.position)} (over {POSITION_TOL_M * 100:g} cm); "
                             f"{OTHER_SCENE_FIX}")
        stop_rows = _list(path, row, "stops", "the tour's stops", where)
        if not stop_rows:
            raise SceneError(path, f"{where}.stops", "the list is empty; give at least one stop (one stop: the camera holds still)")
        stops = tuple(_stop(path, f"{where}.stops[{i}]", s, cam, cycle) for i, s in enumerate(stop_rows))
        tour = CameraTour(name=name, position=cam.position, stops=stops)
        if tour.duration_s > cycle + TIME_TOL_S:
            raise SceneError(path, f"{where}.stops", f"the tour of camera {ascii(name)} takes {tour.duration_s:g} s (dwells and moves), "
                             f"longer than cycle_s {cycle:g}; shorten its dwells or raise cycle_s")
        tours.append(tour)
    req_rows = _list(path, doc, "requirements", "one object per requirement") if "requirements" in doc else []
    reqs = tuple(_requirement(path, f"requirements[{k}]", r) for k, r in enumerate(req_rows))
    return Tours(cycle_s=cycle, scene=made_for, cameras=tuple(tours), requirements=reqs, path=str(path))


def _document(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    if not p.is_file():
        raise SceneError(path, "", "no such file; check the path (ptz3d patrol -o OUT writes OUT/tours.json)")
    size = p.stat().st_size
    if size > defaults.MAX_SCENE_FILE_BYTES:
        raise SceneError(path, "", f"the file is {size / 2**20:.1f} MiB, over the {defaults.MAX_SCENE_FILE_BYTES >> 20} MiB "
                         f"a tours file may hold; {FORMAT_FIX}")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:  # ValueError: not JSON, not UTF-8, or an integer of 4,300+ digits
        raise SceneError(path, "", f"not a JSON tours file ({type(err).__name__}); {FORMAT_FIX}") from None
    if not isinstance(doc, dict):
        raise SceneError(path, "", f"the file holds a JSON {type(doc).__name__}, not an object; {FORMAT_FIX}")
    return doc


def _shown(value: Any) -> str:
    """A value of the file as an error line shows it: short, escaped."""
    try:
        return json.dumps(value, ensure_ascii=True)[:40]
    except (TypeError, ValueError):
        return ascii(value)[:40]


def _scene_name(scene: Scene) -> str:
    return str(scene.source) if scene.source is not None else f"scene {ascii(scene.name)}"


def _xyz(p) -> str:
    return "[" + ", ".join(f"{v:g}" for v in p) + "]"


def _field(path, obj: dict[str, Any], key: str, what: str, where: str = "") -> Any:
    if key not in obj:
        field = f"{where}.{key}" if where else key
        raise SceneError(path, field, f"missing; add {what} ({FORMAT_FIX})")
    return obj[key]


def _object(path, field: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SceneError(path, field, f"{_shown(value)} is not an object; {FORMAT_FIX}")
    return value


def _list(path, obj: dict[str, Any], key: str, what: str, where: str = "") -> list[Any]:
    value = _field(path, obj, key, what, where)
    if not isinstance(value, list):
        field = f"{where}.{key}" if where else key
        raise SceneError(path, field, f"{_shown(value)} is not a list; give {what} ({FORMAT_FIX})")
    return value


def _number(path, field: str, value: Any, what: str) -> float:
    """A finite JSON number (not a bool); anything else is a SceneError naming the field."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise SceneError(path, field, f"{_shown(value)} is not a finite number; give {what}")
    return float(value)


def _position(path, field: str, value: Any) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise SceneError(path, field, f"{_shown(value)} is not [x, y, z]; give the camera's position in metres")
    return tuple(_number(path, f"{field}[{i}]", v, "metres") for i, v in enumerate(value))  # type: ignore[return-value]


def _stop(path, where: str, row: Any, cam, cycle: float) -> TourStop:
    row = _object(path, where, row)
    what = {"pan": "degrees counter-clockwise from east", "tilt": "degrees below the horizon",
            "zoom": "the zoom factor", "dwell_s": "the seconds held at the stop",
            "move_s": "the seconds of the move to the next stop"}
    v = {key: _number(path, f"{where}.{key}", _field(path, row, key, what[key], where), what[key]) for key in what}
    if v["dwell_s"] < 0.0 or v["dwell_s"] > cycle:
        raise SceneError(path, f"{where}.dwell_s", f"{v['dwell_s']:g} s is outside [0, cycle_s {cycle:g}]; "
                         "give a dwell from 0 to the cycle")
    if v["move_s"] < 0.0:
        raise SceneError(path, f"{where}.move_s", f"{v['move_s']:g} s is below 0; give the move's time in seconds (0 or more)")
    lo, hi = (math.degrees(t) for t in cam.tilt_range)
    if not lo - TILT_TOL_DEG <= v["tilt"] <= hi + TILT_TOL_DEG:
        raise SceneError(path, f"{where}.tilt", f"{v['tilt']:g} is outside the tilt_range [{lo:g}, {hi:g}] "
                         f"of camera {ascii(cam.name)}; {OTHER_SCENE_FIX}")
    zlo, zhi = cam.zoom_range
    if not zlo * (1 - ZOOM_TOL) <= v["zoom"] <= zhi * (1 + ZOOM_TOL):
        raise SceneError(path, f"{where}.zoom", f"{v['zoom']:g} is outside the zoom_range [{zlo:g}, {zhi:g}] "
                         f"of camera {ascii(cam.name)}; {OTHER_SCENE_FIX}")
    return TourStop(pan=math.radians(v["pan"] % 360.0), tilt=math.radians(min(max(v["tilt"], lo), hi)),
                    zoom=min(max(v["zoom"], zlo), zhi), dwell_s=v["dwell_s"], move_s=v["move_s"])


def _share(path, field: str, value: Any) -> float:
    share = _number(path, field, value, "a share from 0 to 1")
    if not -SHARE_TOL <= share <= 1.0 + SHARE_TOL:
        raise SceneError(path, field, f"{share:.12g} is outside [0, 1]; give a share from 0 to 1")
    return min(max(share, 0.0), 1.0)


def _requirement(path, where: str, row: Any) -> RequirementShare:
    row = _object(path, where, row)
    name = _field(path, row, "name", "the requirement's name", where)
    if not isinstance(name, str) or not name:
        raise SceneError(path, f"{where}.name", f"{_shown(name)} is not a requirement's name; {FORMAT_FIX}")
    time_share = _share(path, f"{where}.time_share", _field(path, row, "time_share", "the time-averaged score", where))
    seen = _share(path, f"{where}.seen_per_cycle", _field(path, row, "seen_per_cycle", "the share seen once a cycle", where))
    gaps = _field(path, row, "gap_s", '{"median", "p95", "max"} in seconds, or null', where)
    if gaps is None:
        return RequirementShare(name=name, time_share=time_share, seen_per_cycle=seen, gap_s=None)
    gaps = _object(path, f"{where}.gap_s", gaps)
    values = {}
    for key in ("median", "p95", "max"):
        field = f"{where}.gap_s.{key}"
        value = _field(path, gaps, key, "seconds, or null", f"{where}.gap_s")
        if value is None:
            value = math.inf
        else:
            value = _number(path, field, value, "seconds, or null for a sample never seen")
            if value < 0.0:
                raise SceneError(path, field, f"{value:g} s is below 0; give the gap in seconds (0 or more), or null")
        values[key] = value
    return RequirementShare(name=name, time_share=time_share, seen_per_cycle=seen, gap_s=RevisitGaps(**values))


# --------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------

def tours_document(tours: Tours) -> dict[str, Any]:
    """``tours`` as the JSON document of a ``tours.json`` (degrees; see the module header)."""
    return {
        "cycle_s": tours.cycle_s,
        "scene": tours.scene,
        "cameras": [{"name": c.name, "position": list(c.position),
                     "stops": [{"pan": math.degrees(s.pan), "tilt": math.degrees(s.tilt), "zoom": s.zoom,
                                "dwell_s": s.dwell_s, "move_s": s.move_s} for s in c.stops]}
                    for c in tours.cameras],
        "requirements": [{"name": r.name, "time_share": r.time_share, "seen_per_cycle": r.seen_per_cycle,
                          "gap_s": None if r.gap_s is None else
                          {k: (v if math.isfinite(v) else None) for k, v in dataclasses.asdict(r.gap_s).items()}}
                         for r in tours.requirements],
    }


def tours_json(tours: Tours) -> str:
    """The text of a ``tours.json`` holding ``tours``, which :func:`read_tours` reads back."""
    return json.dumps(tours_document(tours), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
