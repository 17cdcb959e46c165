"""Operational requirements as the objective: does pointing for what is asked beat pointing for detection?

Scenes: the bundled intersection with its five zones
(``assets/intersection_requirements.toml``) and the protocol scenes
(:mod:`ptz3d.experiments.protocol`) with four zones each, drawn per seed
(:func:`protocol_requirements`). Per scene, every method's pointing is
scored under the scene's requirements (:meth:`Problem.requirement_score`):

* ``today``: local-search on the scene without its requirements (detect
  over the ROI, the objective before requirements), then scored under them;
* ``local-search``, ``greedy``: on the requirement objective;
* ``pq-vpf``: the paper's objective, scored the same way.

The runner is plain (no argparse); ``ptz3d experiment requirements`` calls it.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ptz3d.control import Problem, solve
from ptz3d.experiments.protocol import KINDS, protocol_scene
from ptz3d.scene import Building, Requirement, Scene
from ptz3d.site import Site

METHODS = ("today", "local-search", "greedy", "pq-vpf")
ASSET = Path(__file__).resolve().parents[2] / "assets" / "intersection_requirements.toml"

# The protocol scenes' zones: (name, level, side x, side y, weight, min_share); None sides: the whole ROI.
PROTOCOL_ZONES = (
    ("gate", "identify", 4.0, 4.0, 1.0, 0.8),
    ("plaza", "recognise", 16.0, 16.0, 2.0, 0.9),
    ("street", "observe", 60.0, 8.0, 1.0, 0.8),
    ("site", "detect", None, None, 1.0, 0.9),
)
LEVELS = {"detect": 25.0, "observe": 62.5, "recognise": 125.0, "identify": 250.0}
# Zones are drawn with their own stream, so that a scene's cameras and buildings stay those of its seed.
ZONE_SEED = 7_000


def protocol_requirements(scene: Scene, seed: int, zones=PROTOCOL_ZONES) -> tuple[Requirement, ...]:
    """Four zones on a protocol scene at mixed levels, drawn per seed on open ground (off its buildings)."""
    rng = np.random.default_rng(ZONE_SEED + seed)
    sx, sy = scene.size
    out = []
    for name, level, wx, wy, weight, share in zones:
        if wx is None:
            out.append(Requirement(name=name, px_per_m=LEVELS[level], level=level, weight=weight, min_share=share))
            continue
        for _ in range(1000):
            if rng.random() < 0.5:
                wx, wy = wy, wx                                   # a street runs either way
            x0, y0 = rng.uniform(0.0, sx - wx), rng.uniform(0.0, sy - wy)
            if not any(_overlaps(b, x0, y0, wx, wy) for b in scene.buildings):
                break
        poly = ((x0, y0), (x0 + wx, y0), (x0 + wx, y0 + wy), (x0, y0 + wy))
        out.append(Requirement(name=name, px_per_m=LEVELS[level], level=level, weight=weight, min_share=share,
                               polygon=tuple((round(x, 3), round(y, 3)) for x, y in poly)))
    return tuple(out)


def _overlaps(b: Building, x0: float, y0: float, wx: float, wy: float) -> bool:
    bx, by = b.corner
    return x0 < bx + b.size[0] and bx < x0 + wx and y0 < by + b.size[1] and by < y0 + wy


def requirement_scenes(kinds: Sequence[str] = KINDS, seeds: int = 5, intersection: bool = True) -> list[Scene]:
    """The experiment's scenes: the intersection (when asked) and ``seeds`` protocol scenes per kind."""
    from ptz3d.files.scene_file import read_scene

    scenes = [read_scene(ASSET)] if intersection else []
    for kind in kinds:
        for seed in range(seeds):
            s = protocol_scene(kind, seed)
            scenes.append(dataclasses.replace(s, requirements=protocol_requirements(s, seed)))
    return scenes


def run_requirement_scene(scene: Scene, methods: Sequence[str] = METHODS, iterations: int = 50) -> list[dict[str, Any]]:
    """One row per method: time, requirement score, coverage, overlap and each requirement's share and reachable."""
    site = Site.from_scene(scene)
    problem = Problem(site)
    reachable = problem.requirement_reachable()
    rows = []
    for method in methods:
        # Each run on a site of its own, its line of sight cast afresh, so that the times compare.
        own = scene if method != "today" else dataclasses.replace(scene, requirements=())
        on = Problem(Site.from_scene(own, mesh=site.mesh))
        t0 = time.perf_counter()
        result = solve(on, "local-search" if method == "today" else method, iterations=iterations)
        elapsed = time.perf_counter() - t0
        report = problem.requirement_score(result.cameras)
        row = {"scene": scene.name, "method": method, "score": report.score, "coverage": result.evaluation.coverage,
               "overlap": result.evaluation.overlap, "time_s": elapsed}
        for r, share, reach in zip(report.requirements, report.shares, reachable):
            row[f"share:{r.name}"] = share
            row[f"reachable:{r.name}"] = float(reach)
        rows.append(row)
    return rows
