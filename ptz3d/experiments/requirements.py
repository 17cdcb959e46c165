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

:func:`run_requirements` writes ``runs.csv`` (one row per scene x method:
time, score, coverage, overlap, then each requirement's ``share:`` and
``reachable:``), ``tables.md`` (the issue's goals, measured: the score
against today's pointing and against greedy and pq-vpf, the time against
today's, and each requirement against its reachable share) and
``scores.png``. The runner is plain (no argparse); ``ptz3d experiment
requirements`` calls it.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ptz3d.control import Problem, solve
from ptz3d.experiments.protocol import KINDS, protocol_scene
from ptz3d.experiments.scene_coverage import write_rows_csv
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


def run_requirement_scene(scene: Scene, methods: Sequence[str] = METHODS, iterations: int = 50,
                          repeats: int = 1) -> list[dict[str, Any]]:
    """One row per method: time, requirement score, coverage, overlap and each requirement's share and reachable.

    Each run is on a site of its own, its line of sight cast afresh, so that
    the times compare; ``time_s`` is the least of ``repeats`` runs (the
    methods take turns, so a busy spell of the machine falls on all alike).
    """
    site = Site.from_scene(scene)
    problem = Problem(site)
    reachable = problem.requirement_reachable()
    results, times = {}, {m: [] for m in methods}
    for _ in range(repeats):
        for method in methods:
            own = scene if method != "today" else dataclasses.replace(scene, requirements=())
            on = Problem(Site.from_scene(own, mesh=site.mesh))
            t0 = time.perf_counter()
            results[method] = solve(on, "local-search" if method == "today" else method, iterations=iterations)
            times[method].append(time.perf_counter() - t0)
    rows = []
    for method in methods:
        result, elapsed = results[method], min(times[method])
        report = problem.requirement_score(result.cameras)
        row = {"scene": scene.name, "method": method, "score": report.score, "coverage": result.evaluation.coverage,
               "overlap": result.evaluation.overlap, "time_s": elapsed}
        for r, share, reach in zip(report.requirements, report.shares, reachable):
            row[f"share:{r.name}"] = share
            row[f"reachable:{r.name}"] = float(reach)
        rows.append(row)
    return rows


# --------------------------------------------------------------------------
# the whole experiment: runs, tables, figure
# --------------------------------------------------------------------------

def run_requirements(out: str | Path, scenes: Sequence[Scene], methods: Sequence[str] = METHODS, iterations: int = 50,
                     repeats: int = 1, progress=None) -> list[dict[str, Any]]:
    """Run every method on every scene; write ``runs.csv``, ``tables.md`` and ``scores.png`` into ``out``."""
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.viz import save_figure

    out = Path(out)
    rows: list[dict[str, Any]] = []
    for k, scene in enumerate(scenes):
        rows += run_requirement_scene(scene, methods, iterations, repeats)
        if progress is not None:
            progress(k + 1, len(scenes))
    write_rows_csv(out / "runs.csv", rows, ["scene", "method", "score", "coverage", "overlap", "time_s"])
    atomic_write_text(out / "tables.md", tables(rows, scenes))
    save_figure(scores_figure(rows, methods), out / "scores.png")
    return rows


def _by_scene(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for r in rows:
        out.setdefault(r["scene"], {})[r["method"]] = r
    return out


def goal_table(rows: Sequence[dict[str, Any]]) -> str:
    """Per scene: every method's score, local-search over today's and over the best of greedy and pq-vpf, the time ratio."""
    lines = ["| scene | today | local-search | greedy | pq-vpf | local-search / today | local-search >= greedy, pq-vpf "
             "| time local-search / today |", "|---|---|---|---|---|---|---|---|"]
    for scene, by in _by_scene(rows).items():
        ls, today = by["local-search"], by["today"]
        others = max(by[m]["score"] for m in ("greedy", "pq-vpf") if m in by)
        lines.append(f"| {scene} | {today['score']:.3f} | {ls['score']:.3f} | {by.get('greedy', {}).get('score', float('nan')):.3f} "
                     f"| {by.get('pq-vpf', {}).get('score', float('nan')):.3f} | {ls['score'] / max(today['score'], 1e-12):.2f}x "
                     f"| {'yes' if ls['score'] >= others - 1e-12 else 'no'} | {ls['time_s'] / today['time_s']:.2f}x |")
    return "\n".join(lines)


def ceiling_table(rows: Sequence[dict[str, Any]], scenes: Sequence[Scene]) -> str:
    """Per scene and requirement: level, weight, min share, local-search's share, the reachable share, and the goal.

    The goal: a requirement whose reachable share is at least 0.5 reaches at
    least half of it (``share >= reachable / 2``); below 0.5 reachable it does not apply.
    """
    weights = {s.name: {r.name: r for r in s.requirements} for s in scenes}
    lines = ["| scene | requirement | level | weight | min share | share | reachable | share >= reachable / 2 |",
             "|---|---|---|---|---|---|---|---|"]
    for scene, by in _by_scene(rows).items():
        ls = by["local-search"]
        for key in ls:
            if not key.startswith("share:"):
                continue
            name = key[len("share:"):]
            req, share, reach = weights[scene][name], ls[key], ls[f"reachable:{name}"]
            goal = "n/a" if reach < 0.5 else ("yes" if share >= reach / 2 - 1e-12 else "**no**")
            lines.append(f"| {scene} | {name} | {req.level or f'{req.px_per_m:g} px/m'} | {req.weight:g} | {req.min_share:g} "
                         f"| {share:.3f} | {reach:.3f} | {goal} |")
    return "\n".join(lines)


def tables(rows: Sequence[dict[str, Any]], scenes: Sequence[Scene]) -> str:
    """``tables.md``: the goal table, the means, the ceiling table."""
    by = _by_scene(rows)
    ratios = [b["local-search"]["score"] / max(b["today"]["score"], 1e-12) for b in by.values()]
    protocol = [b for name, b in by.items() if name.startswith("protocol-")]
    times = [b["local-search"]["time_s"] / b["today"]["time_s"] for b in protocol]
    head = ["# Operational requirements as the objective", "",
            "Each method's pointing scored under the scene's requirements (the requirement score, "
            "sum w_r min(share_r / m_r, 1) / sum w_r). `today`: local-search on the scene without its requirements "
            "(detect over the ROI), scored under them. Times are whole `solve` runs, each on a site of its own, "
            "measured in one run (the least of its repeats, the methods taking turns).", "",
            f"- local-search / today: min {min(ratios):.2f}x, mean {np.mean(ratios):.2f}x over {len(ratios)} scenes",
            ]
    if times:
        head.append(f"- time of local-search with requirements / without, protocol scenes: max {max(times):.2f}x, "
                    f"mean {np.mean(times):.2f}x over {len(times)} scenes")
    return "\n".join(head + ["", "## Scores and times", "", goal_table(rows), "",
                              "## Each requirement against its ceiling (local-search)", "", ceiling_table(rows, scenes)]) + "\n"


def scores_figure(rows: Sequence[dict[str, Any]], methods: Sequence[str] = METHODS):
    """Bars: each method's requirement score per scene."""
    from matplotlib.figure import Figure

    by = _by_scene(rows)
    scenes = list(by)
    fig = Figure(figsize=(max(6.0, 0.9 * len(scenes) + 2.0), 4.2), layout="constrained")
    ax = fig.add_subplot()
    width = 0.8 / len(methods)
    x = np.arange(len(scenes))
    for k, m in enumerate(methods):
        ax.bar(x + (k - (len(methods) - 1) / 2) * width, [by[s][m]["score"] if m in by[s] else np.nan for s in scenes],
               width, label=m)
    ax.set_xticks(x, [s.replace("sample-intersection-requirements", "intersection").replace("protocol-", "") for s in scenes],
                  rotation=45, ha="right")
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("requirement score")
    ax.set_title("Requirement score of each method's pointing")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.32), ncol=len(methods), fontsize="small", frameon=False)
    return fig
