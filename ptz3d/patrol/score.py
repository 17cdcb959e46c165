"""Tours scored over one cycle: the time-averaged requirement score, each requirement's time share, the share
seen at least once per cycle, and the revisit gaps.

The network's view is piecewise constant over the cycle: it changes only when
a camera arrives at a stop or leaves it (:func:`ptz3d.patrol.tours.events`).
Each stop's footprint is computed once (the one coverage model, at every
requirement's density: :class:`~ptz3d.control.requirement_counts.RequirementCounts`),
and the counts are updated at each event, so the score of every piece is
exact, not sampled.

A requirement's **revisit gap** at one of its samples is the longest time,
going round the cycle, during which no camera meets the sample at the
requirement's density; a sample met at no time has an infinite gap. The gaps
are taken over the samples some camera could meet at some pose (the
reachable rule, :func:`ptz3d.reachable.reachable_samples` at the
requirement's density); pedestrians, for a pedestrian requirement, are
taken as they stand at time 0.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from ptz3d.control.base import Problem
from ptz3d.control.requirement_counts import Footprint, RequirementCounts
from ptz3d.patrol.tours import Tour, events
from ptz3d.reachable import reachable_samples
from ptz3d.requirements import meets, pedestrian_reach_density


@dataclasses.dataclass(frozen=True)
class RequirementTimes:
    """One requirement over a cycle.

    time_share : its share met, averaged over the cycle.
    seen_per_cycle : the share of it met at some time in the cycle.
    gap_s : median, 95th percentile and largest revisit gap over its reachable samples, seconds
        (inf where a reachable sample is never met); None without reachable samples.
    """

    name: str
    time_share: float
    seen_per_cycle: float
    gap_s: dict[str, float] | None

    def to_dict(self) -> dict:
        """The JSON form: an infinite gap (a reachable sample never met) is null, as JSON has no infinity."""
        gaps = None if self.gap_s is None else {k: (v if math.isfinite(v) else None) for k, v in self.gap_s.items()}
        return {"name": self.name, "time_share": self.time_share, "seen_per_cycle": self.seen_per_cycle, "gap_s": gaps}


@dataclasses.dataclass(frozen=True)
class CycleScore:
    """What tours achieve over one cycle: ``score`` (the time-averaged requirement score) and per requirement."""

    cycle_s: float
    score: float
    requirements: tuple[RequirementTimes, ...]

    @property
    def worst_gap_s(self) -> float:
        """The largest revisit gap of any requirement's reachable sample, seconds."""
        gaps = [r.gap_s["max"] for r in self.requirements if r.gap_s is not None]
        return max(gaps) if gaps else 0.0


def stop_footprints(problem: Problem, tours: Sequence[Tour]) -> list[list[Footprint]]:
    """Each tour's stops' footprints at every requirement's density, one batch of poses."""
    state = RequirementCounts(problem, [], 0.0)
    cams = [tour.camera_at(j) for tour in tours for j in range(len(tour.stops))]
    fps = state.cover_many(cams) if cams else []
    out, k = [], 0
    for tour in tours:
        out.append(fps[k:k + len(tour.stops)])
        k += len(tour.stops)
    return out


def cycle_score(problem: Problem, tours: Sequence[Tour], cycle: float,
                footprints: list[list[Footprint]] | None = None) -> CycleScore:
    """Score ``tours`` over one cycle of ``cycle`` seconds (module header).

    ``problem`` : the site and the tours' cameras (their positions); ``footprints``,
    :func:`stop_footprints` of the tours when already made.
    """
    fps = stop_footprints(problem, tours) if footprints is None else footprints
    reqs = problem.requirements
    state = RequirementCounts(problem, [None] * len(tours), 0.0)
    coef, m = state.coef, state.min_share
    shares_time = np.zeros(reqs.n)
    score = 0.0
    t_prev = 0.0
    for t, i, j in events(tours, cycle) + [(cycle, -1, None)]:
        if t > t_prev:
            span = t - t_prev
            shares_time += span * state.met
            score += span * float(np.minimum(state.met / m, 1.0) @ coef)
            t_prev = t
        if i < 0:
            break
        if state.footprints[i] is not None:
            state.lift(i)
            state.footprints[i] = None
        if j is not None:
            state.place(i, fps[i][j])
    seen = seen_once(problem, fps)
    gaps = revisit_gaps(problem, tours, fps, cycle)
    # Shares are sums of float weights: clamped to [0, 1], which they reach only by rounding.
    rows = tuple(RequirementTimes(r.name, float(np.clip(shares_time[k] / cycle, 0.0, 1.0)), float(np.clip(seen[k], 0.0, 1.0)),
                                  gaps[k]) for k, r in enumerate(reqs.requirements))
    return CycleScore(float(cycle), float(score / cycle), rows)


def seen_once(problem: Problem, fps: list[list[Footprint]]) -> np.ndarray:
    """(R,) each requirement's share met by some stop of some tour: seen at least once per cycle."""
    state = RequirementCounts(problem, [fp for stops in fps for fp in stops], 0.0)
    return state.met.copy()


def revisit_gaps(problem: Problem, tours: Sequence[Tour], fps: list[list[Footprint]], cycle: float) -> list[dict | None]:
    """Per requirement, the median, p95 and largest revisit gap over its reachable samples (module header)."""
    reqs = problem.requirements
    out: list[dict | None] = []
    windows = [tour.windows() for tour in tours]
    for r, req in enumerate(reqs.requirements):
        k = int(reqs.level_index[r])
        if req.pedestrians:
            ped = int(np.flatnonzero(reqs.pedestrian_rows == r)[0])
            rho = reqs.pedestrian_densities[ped]
            ids, starts, ends = [], [], []
            for i, stops in enumerate(fps):
                for j, fp in enumerate(stops):
                    hit = np.flatnonzero(meets(fp.pedestrians, rho))
                    ids.append(hit)
                    starts.append(np.full(len(hit), windows[i][j][0]))
                    ends.append(np.full(len(hit), windows[i][j][1]))
            n = len(problem.pedestrians)
            gap = _cyclic_gaps(_cat(ids), _cat(starts), _cat(ends), n, cycle)
            reach = meets(pedestrian_reach_density(problem.cameras, problem.pedestrian_centres,
                                                   problem.pedestrian_sight(problem.cameras)), rho)
        else:
            samples = reqs.samples[r]
            where = np.full(problem.grid.n_samples, -1, dtype=np.int64)
            where[samples] = np.arange(len(samples))
            ids, starts, ends = [], [], []
            for i, stops in enumerate(fps):
                for j, fp in enumerate(stops):
                    local = where[fp.by_level[k]]
                    local = local[local >= 0]
                    ids.append(local)
                    starts.append(np.full(len(local), windows[i][j][0]))
                    ends.append(np.full(len(local), windows[i][j][1]))
            gap = _cyclic_gaps(_cat(ids), _cat(starts), _cat(ends), len(samples), cycle)
            reach = reachable_samples(problem.site.at_density(req.px_per_m), problem.cameras)[samples]
        g = gap[reach]
        # Quantiles that are values of the data (an infinite gap stays infinite, not NaN).
        out.append(None if not len(g) else {"median": float(np.quantile(g, 0.5, method="inverted_cdf")),
                                            "p95": float(np.quantile(g, 0.95, method="inverted_cdf")),
                                            "max": float(g.max())})
    return out


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def _cyclic_gaps(ids: np.ndarray, starts: np.ndarray, ends: np.ndarray, n: int, cycle: float) -> np.ndarray:
    """(n,) the longest cyclic gap between the intervals ``[start, end)`` of each id in ``0..n-1``; inf for none.

    Intervals may end past the cycle (a dwell that runs on past it wraps to its start).
    """
    gap = np.full(n, math.inf)
    if not len(ids):
        return gap
    ids = ids.astype(np.int64)
    lengths = ends.astype(float) - starts.astype(float)
    starts = starts.astype(float) % cycle
    ends = starts + lengths
    # Split an interval that runs past the cycle into its part before the end and the wrapped part.
    over = ends > cycle
    ids = np.concatenate([ids, ids[over]])
    starts, ends = np.concatenate([starts, np.zeros(int(over.sum()))]), np.concatenate([np.minimum(ends, cycle), ends[over] - cycle])
    order = np.lexsort((starts, ids))
    ids, starts, ends = ids[order], starts[order], ends[order]
    first = np.r_[True, ids[1:] != ids[:-1]]
    group = np.cumsum(first) - 1
    big = 2.0 * cycle + 1.0                      # offsets keep the running maximum inside its group
    reach = np.maximum.accumulate(ends + group * big) - group * big
    inner = np.where(first, 0.0, starts - np.r_[0.0, reach[:-1]])
    last = np.r_[first[1:], True]
    wrap = starts[first] + cycle - reach[last]
    worst = np.maximum(wrap, np.maximum.reduceat(np.maximum(inner, 0.0), np.flatnonzero(first)))
    gap[ids[first]] = worst
    return gap
