"""Preset tours: each camera's cycle of stops, with dwell times and the timed moves between them.

A tour is what a PTZ camera runs by itself (ONVIF ``PresetTour``): it holds
stop 0 for its dwell, moves to stop 1 (:func:`ptz3d.camera.move_time`: the
slowest of its axes), holds it, and so on, and from the last stop back to the
first. Every camera's tour takes the same cycle, so the network's view repeats
with that period; all tours start at stop 0 at t = 0, which is how they are
coordinated. A camera with one stop holds still.

Times are seconds; angles radians (the file, ``tours.json``, says degrees).
While a camera moves it is counted as seeing nothing.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from ptz3d.camera import PTZCamera, move_time
from ptz3d.errors import UsageError


@dataclasses.dataclass(frozen=True)
class Stop:
    """One preset of a tour: where the camera looks, and for how long (``dwell_s``, seconds)."""

    pan: float
    tilt: float
    zoom: float
    dwell_s: float

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.pan, self.tilt, self.zoom)


@dataclasses.dataclass(frozen=True)
class Tour:
    """One camera's tour: its stops in order."""

    camera: PTZCamera
    stops: tuple[Stop, ...]

    def moves_s(self) -> np.ndarray:
        """(k,) seconds of the move from each stop to the next (the last to the first); 0 for one stop."""
        k = len(self.stops)
        if k < 2:
            return np.zeros(k)
        return np.array([move_time(self.camera, self.stops[j].pose, self.stops[(j + 1) % k].pose) for j in range(k)])

    def length_s(self) -> float:
        """Seconds of one round: every dwell and every move."""
        return float(sum(s.dwell_s for s in self.stops) + self.moves_s().sum())

    def windows(self) -> list[tuple[float, float]]:
        """Each stop's dwell as ``(start, end)`` seconds from the start of the cycle."""
        out, t = [], 0.0
        for stop, move in zip(self.stops, self.moves_s()):
            out.append((t, t + stop.dwell_s))
            t += stop.dwell_s + move
        return out

    @classmethod
    def still(cls, camera: PTZCamera, cycle: float) -> "Tour":
        """The tour of a camera that holds its pose for the whole cycle (the static design as a tour)."""
        return cls(camera, (Stop(camera.pan, camera.tilt, camera.zoom, float(cycle)),))

    def camera_at(self, j: int) -> PTZCamera:
        """The camera posed at stop ``j``."""
        return self.camera.with_ptz(*self.stops[j].pose)


def cameras_at(tours: Sequence[Tour], t: float, cycle: float) -> list[PTZCamera | None]:
    """What each tour's camera does at ``t`` seconds into the cycle: the camera posed at its stop, or None while it moves."""
    t = t % cycle
    out: list[PTZCamera | None] = []
    for tour in tours:
        at = next((j for j, (a, b) in enumerate(tour.windows()) if a - 1e-9 <= t < b - 1e-9 or
                   (len(tour.stops) == 1 and b >= cycle - 1e-9)), None)
        out.append(None if at is None else tour.camera_at(at))
    return out


def travel_s(camera: PTZCamera, poses: Sequence[tuple[float, float, float]]) -> float:
    """Seconds of the moves of a tour through ``poses`` in order, back to the first (0 for one pose)."""
    k = len(poses)
    if k < 2:
        return 0.0
    return float(sum(move_time(camera, poses[j], poses[(j + 1) % k]) for j in range(k)))


def pan_order(poses: Sequence[tuple[float, float, float]], first: int = 0) -> list[int]:
    """The poses in the order of their pan round the circle, counter-clockwise from pose ``first``.

    A tour that goes round once in pan order travels at most one turn of pan, which
    on a camera whose pan is its slowest axis is the shortest round.
    """
    pans = np.array([p[0] for p in poses], dtype=float)
    rel = (pans - pans[first]) % (2.0 * np.pi)
    tilt = np.array([p[1] for p in poses], dtype=float)
    rest = [int(j) for j in np.lexsort((tilt, rel)) if j != first]
    return [first] + rest


def events(tours: Sequence[Tour], cycle: float) -> list[tuple[float, int, int | None]]:
    """The changes of what the network sees over one cycle: ``(time, camera, stop or None)``, in time order.

    At ``time`` camera number ``camera`` starts to hold stop ``stop`` (or, with None,
    starts to move). Dwells ending at the cycle's end wrap to its start.
    """
    out: list[tuple[float, int, int | None]] = []
    for i, tour in enumerate(tours):
        for j, (a, b) in enumerate(tour.windows()):
            out.append((a % cycle, i, j))
            if b < cycle - 1e-9:             # a dwell that fills the cycle to its end holds on into the next
                out.append((b % cycle, i, None))
    out.sort(key=lambda e: (e[0], e[2] is not None))   # a camera leaves a stop before another arrives
    return out


def file_tours(tours: Sequence[Tour], cycle: float, requirements: Sequence = (), scene_file: str | None = None):
    """The tours as the records of ``tours.json`` (:class:`ptz3d.files.tours.Tours`, which writes and reads it).

    ``requirements`` : :class:`~ptz3d.patrol.score.RequirementTimes` of the tours over the cycle.
    """
    from ptz3d.files.tours import CameraTour, RequirementShare, RevisitGaps, TourStop, Tours

    cameras = [CameraTour(t.camera.name, t.camera.position,
                          tuple(TourStop(s.pan, s.tilt, s.zoom, s.dwell_s, float(m)) for s, m in zip(t.stops, t.moves_s())))
               for t in tours]
    shares = [RequirementShare(r.name, r.time_share, r.seen_per_cycle,
                               None if r.gap_s is None else RevisitGaps(**r.gap_s)) for r in requirements]
    return Tours(float(cycle), scene_file, tuple(cameras), tuple(shares))


def tours_of_file(tours, cameras: Sequence[PTZCamera]) -> tuple[Tour, ...]:
    """The tours of a tours.json (:class:`ptz3d.files.tours.Tours` from :func:`~ptz3d.files.tours.read_tours`,
    checked against the scene) as :class:`Tour` of ``cameras`` (the scene's, by name), in the file's order:
    the inverse of :func:`file_tours`.

    A tour's timing is the camera's (:meth:`Tour.windows`: its dwells, and its moves
    at the camera's speeds), as the patrol that wrote the file timed it. A tour
    that would then take longer than the cycle (its file made for other speeds)
    is a usage error naming the camera.
    """
    from ptz3d.files.tours import TIME_TOL_S

    by_name = {c.name: c for c in cameras}
    out = []
    for t in tours.cameras:
        if t.name not in by_name:
            raise UsageError(f"--tours: {tours.path}: camera {t.name!r} is not one of the cameras shown")
        tour = Tour(by_name[t.name], tuple(Stop(s.pan, s.tilt, s.zoom, s.dwell_s) for s in t.stops))
        if tour.length_s() > tours.cycle_s + TIME_TOL_S:
            raise UsageError(f"--tours: {tours.path}: the tour of camera {t.name!r} takes {tour.length_s():.3f} s at the "
                             f"scene's camera speeds, longer than the {tours.cycle_s:g} s cycle; run ptz3d patrol on this "
                             "scene again")
        out.append(tour)
    return tuple(out)
