"""Designing tours for a cycle: which stops each camera visits, in which order, and how long it holds each.

Too few cameras see all that matters at once; a tour sees it in turns. The
design (:func:`design_tours`):

1. **Home.** Each camera's first stop is its static pose: where ``local-search``
   (or ``--result``) points it. At t = 0 every camera is home, so for the
   home stops' dwell the network sees what the best static design sees.
2. **More stops.** The candidate stops are each camera's pose grid (pan every
   15 degrees, :data:`~ptz3d.defaults.PLAN_TILTS_DEG`, :data:`~ptz3d.defaults.PLAN_ZOOMS`,
   and the poses aimed at zones above detection), each scored at every
   requirement's density. Greedy adds, one at a time, the (camera, stop)
   whose gain in the score of everything the tours see at some time in the
   cycle (each requirement's whole area counted, past its min_share) is largest per second it adds to its camera's round (the minimum
   dwell plus the extra travel, its stops taken in pan order), while the
   round fits the cycle (and the camera has fewer than ``max_stops`` stops,
   when that is given). It stops when no stop adds anything seen. A sample a
   stop sees is then seen once a cycle: its revisit gap is at most the cycle.
   With no ``max_stops``, every sample a stop of the grid can meet is met
   once a cycle, unless the cycle is too short for the stops it takes.
3. **Dwells.** Each non-home stop holds ``min_dwell`` seconds; the home stop
   holds the rest of the cycle, which keeps the time-averaged score near the
   static design's while the other stops fill in what it leaves unseen.

The tours are scored over the cycle by :func:`ptz3d.patrol.score.cycle_score`.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from typing import Callable, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera, move_time
from ptz3d.control.base import Problem
from ptz3d.control.candidates import CandidateOptions
from ptz3d.control.requirement_counts import RequirementCounts, level_candidates
from ptz3d.errors import UsageError
from ptz3d.patrol.tours import Stop, Tour, pan_order, travel_s

MIN_DWELL_S = 2.0         # seconds a stop holds at least: a detector's few frames, and the camera settled
GAIN_TOL = 1e-12


@dataclasses.dataclass(frozen=True)
class PatrolOptions(CandidateOptions):
    """Options of a tour design: the stop grid (:class:`~ptz3d.control.candidates.CandidateOptions`) and

    min_dwell_s : seconds every stop holds at least (default :data:`MIN_DWELL_S`).
    max_stops : the most stops of one tour; None (the default): as many as fit the cycle. A cap of
        8 left 2.3 % of the sample intersection's reachable samples unseen at recognise over a 60 s cycle.
    """

    pan_step_deg: float = 15.0
    tilt_values_deg: tuple[float, ...] = defaults.PLAN_TILTS_DEG
    zooms: tuple[float, ...] = defaults.PLAN_ZOOMS
    min_dwell_s: float = MIN_DWELL_S
    max_stops: int | None = None


def shortest_move_s(cam: PTZCamera, options: PatrolOptions) -> float:
    """Seconds of the camera's shortest move between two stops of the grid: one pan step."""
    return move_time(cam, (0.0, cam.tilt, cam.zoom), (math.radians(options.pan_step_deg), cam.tilt, cam.zoom))


def check_cycle(cameras: Sequence[PTZCamera], cycle: float, options: PatrolOptions) -> None:
    """Refuse a cycle no tour of two stops fits, and a minimum dwell outside [0, cycle] (UsageError, one line)."""
    if not 0.0 <= options.min_dwell_s <= cycle:
        raise UsageError(f"--min-dwell {options.min_dwell_s:g} is outside [0, the cycle {cycle:g} s]; give the seconds a "
                         "stop holds at least, for example 2")
    if not cameras:
        return
    slowest = max(cameras, key=lambda c: shortest_move_s(c, options))
    move = shortest_move_s(slowest, options)
    if cycle < move:
        raise UsageError(f"--cycle {cycle:g} is shorter than the slowest camera's shortest move ({slowest.name}: "
                         f"{move:.2f} s for one {options.pan_step_deg:g} degree pan step); give a cycle of at least "
                         f"{math.ceil(move):g} s")


def design_tours(problem: Problem, cycle: float, options: PatrolOptions | None = None,
                 home: Sequence[PTZCamera] | None = None,
                 progress: Callable[[int, int], None] | None = None) -> list[Tour]:
    """One tour per camera of ``problem`` for a cycle of ``cycle`` seconds (module header).

    ``home`` : the cameras' static poses (default: as ``problem`` points them).
    """
    options = PatrolOptions() if options is None else options
    cams = tuple(problem.cameras) if home is None else tuple(home)
    check_cycle(cams, cycle, options)
    n = len(cams)
    if not n:
        return []
    # Everything seen once a cycle counts, past each requirement's min_share: the gaps are for all its samples.
    state = RequirementCounts(problem, [None] * n, 0.0, whole=True)     # camera i's home stop in slot i
    cands = level_candidates(problem, state, options)
    max_stops = _max_stops(cams, cycle, options, cands.set.camera)
    poses: list[list[tuple[float, float, float]]] = [[(c.pan, c.tilt, c.zoom)] for c in cams]
    for i, fp in enumerate(state.cover_many(list(cams))):
        state.place(i, fp)
    dwell = options.min_dwell_s

    def added_s(i: int, pose: tuple[float, float, float]) -> float:
        """Seconds the stop adds to camera i's round, or inf when the round would not fit the cycle."""
        now = poses[i]
        if len(now) >= max_stops:
            return math.inf
        order = pan_order(now + [pose])
        trial = [(now + [pose])[j] for j in order]
        before = dwell * (len(now) - 1) + travel_s(cams[i], [now[j] for j in pan_order(now)])
        after = dwell * len(now) + travel_s(cams[i], trial)
        return after - before if after + dwell <= cycle + 1e-9 else math.inf   # the home stop holds >= min dwell

    # Lazy greedy on gain per second: the gains only fall as stops are added, but the seconds a stop
    # adds change with the tour, so each popped candidate is priced again before it is taken.
    gains = state.row_gains(cands, 0, cands.set.incidence.shape[0])
    heap = []
    for r, g in enumerate(gains):
        if g > GAIN_TOL:
            i = int(cands.set.camera[r])
            cost = added_s(i, tuple(cands.set.poses[r]))
            if math.isfinite(cost):
                heap.append((-g / max(cost, 1e-9), r))
    heapq.heapify(heap)
    added = 0
    while heap:
        key, r = heapq.heappop(heap)
        i = int(cands.set.camera[r])
        pose = tuple(float(v) for v in cands.set.poses[r])
        cost = added_s(i, pose)
        if not math.isfinite(cost):
            continue
        g = state.gain(cands.footprint(r))
        if g <= GAIN_TOL:
            continue
        value = -g / max(cost, 1e-9)
        if heap and value > heap[0][0] + 1e-15:           # worth less now than the next: price it again later
            heapq.heappush(heap, (value, r))
            continue
        state.add(cands.footprint(r))
        poses[i].append(pose)
        added += 1
        if progress is not None:
            progress(added, n * (max_stops - 1))
    return [_tour(cam, stops, cycle, dwell) for cam, stops in zip(cams, poses)]


def _max_stops(cams: Sequence[PTZCamera], cycle: float, options: PatrolOptions, camera_of_row) -> int:
    """The most stops one tour can have: ``options.max_stops``, else as many as fit the cycle or the camera's grid."""
    if options.max_stops is not None:
        return options.max_stops
    fit = max(1 + math.floor(cycle / (options.min_dwell_s + shortest_move_s(c, options))) for c in cams)
    grid = 1 + int(np.bincount(np.asarray(camera_of_row, dtype=np.int64), minlength=len(cams)).max(initial=0))
    return max(1, min(fit, grid))


def _tour(cam: PTZCamera, poses: list[tuple[float, float, float]], cycle: float, dwell: float) -> Tour:
    """The tour through ``poses`` in pan order from the home pose (the first); the home stop holds the rest of the cycle."""
    order = pan_order(poses)
    ordered = [poses[j] for j in order]
    rest = cycle - dwell * (len(poses) - 1) - travel_s(cam, ordered)
    stops = tuple(Stop(*p, dwell_s=float(rest if j == 0 else dwell)) for j, p in zip(order, ordered))
    return Tour(cam, stops)
