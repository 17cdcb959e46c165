"""The goals of placement (``ptz3d plan``), measured: exact where it can be checked, the baseline, pruning, a real city.

Plain runners (no argparse), each returning rows for a table; ``tools/placement_goals.py``
runs them all and writes ``docs/results/placement/``.

* :func:`small_scenes`: on scenes written here (seeded poles on a flat yard, with and
  without box buildings, at most 40 mounts and 3,000 samples), the cameras ``--score S``
  needs by ``plan``, by the exact MILP on the same (candidate, pose) rows
  (:func:`ptz3d.placement.exact_fewest`) and by the plain greedy set cover
  (:func:`ptz3d.placement.set_cover_greedy`).
* :func:`pruning`: on the protocol scenes, today's design (``local-search``) and a score
  one point below it: the cameras ``plan --mounts scene`` keeps, against removing the
  lowest effectiveness g first (:func:`ptz3d.placement.prune_by_effectiveness`).
* :func:`real_city`: ``ptz3d plan FILE --mounts auto --cameras N`` as a user runs it (wall
  time, peak RSS), against ``local-search`` on N seeded random open-ground poles.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ptz3d import defaults, placement
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, solve
from ptz3d.errors import UsageError
from ptz3d.experiments.protocol import protocol_scene
from ptz3d.mounts import mount_positions, open_ground_region
from ptz3d.scene import Building, Mount, Scene
from ptz3d.site import Site

# The pose grid of the exact comparison: small enough for HiGHS to prove its answers in seconds.
EXACT_OPTIONS = dict(pan_step_deg=30.0, tilt_values_deg=(10.0, 30.0, 60.0, 90.0), zooms=(1.0, 2.0))
SMALL_SIZE = (60.0, 50.0)       # metres: 3,000 samples at 1 m, fewer with buildings
SMALL_SCORES = (0.8, 0.9)


def small_scene(seed: int, buildings: bool, mounts: int = 30, size: tuple[float, float] = SMALL_SIZE,
                interval: float = 1.0) -> tuple[Scene, list[Mount]]:
    """A flat yard with ``mounts`` seeded poles (4 to 8 m) on open ground, and with ``buildings``, three seeded boxes."""
    rng = np.random.default_rng(seed)
    boxes = []
    if buildings:
        for _ in range(3):
            w, d = rng.uniform(6.0, 14.0, 2)
            x, y = rng.uniform(0.0, size[0] - w), rng.uniform(0.0, size[1] - d)
            boxes.append(Building((round(float(x), 1), round(float(y), 1)), (round(float(w), 1), round(float(d), 1),
                                                                              round(float(rng.uniform(6, 15)), 1))))
    scene = Scene(f"yard-{seed}{'-b' if buildings else ''}", size, interval, buildings=tuple(boxes))
    out = []
    while len(out) < mounts:
        x, y = rng.uniform(0.0, size[0]), rng.uniform(0.0, size[1])
        if not any(b.contains_xy(np.array(x), np.array(y)) for b in boxes):
            out.append(Mount(f"M{len(out) + 1}", ground=(round(float(x), 2), round(float(y), 2)),
                             height=round(float(rng.uniform(4.0, 8.0)), 2)))
    return scene, out


def small_scenes(seeds: Sequence[int] = range(3), scores: Sequence[float] = SMALL_SCORES, mounts: int = 30,
                 size: tuple[float, float] = SMALL_SIZE, time_limit: float = placement.MILP_TIME_LIMIT) -> list[dict[str, Any]]:
    """One row per (scene, S): the cameras of plan, the exact optimum (and whether proven), the greedy set cover."""
    rows = []
    options = placement.PlanOptions(**EXACT_OPTIONS)
    for seed in seeds:
        for buildings in (False, True):
            scene, mounts_ = small_scene(seed, buildings, mounts, size)
            site = Site.from_scene(scene)
            _, cands = placement.make_candidates(mounts_, mount_positions(mounts_, site.grid), ())
            prepared = placement.prepare(site, cands, options)
            mount = np.array([c.mount for c in cands])
            cost = np.array([c.cost for c in cands])
            ceiling = placement.ceiling_score(*prepared)
            for s in scores:
                if s > ceiling:
                    continue
                goal = placement.Goal(score=s)
                t = time.perf_counter()
                try:
                    planned = placement.plan(site, cands, goal, options, prepared=prepared)
                    plan_s = time.perf_counter() - t
                    on_grid = placement.plan(site, cands, goal, dataclasses.replace(options, refine=False),
                                             prepared=prepared)
                    base = placement.set_cover_greedy(site, cands, goal, options, prepared=prepared)
                except UsageError:          # S is out of reach of these mounts (one camera each) at the grid's poses
                    continue
                exact = placement.exact_fewest(prepared[0], prepared[1], mount, cost, s, len(base.cameras), time_limit)
                rows.append({"scene": scene.name, "buildings": buildings, "samples": site.grid.n_samples,
                             "mounts": len(mounts_), "rows": int(prepared[1].set.incidence.shape[0]), "score_goal": s,
                             "plan": len(planned.cameras), "plan_score": planned.score, "plan_s": plan_s,
                             "plan_at_grid_poses": len(on_grid.cameras), "exact": exact.cameras, "exact_proven": exact.optimal, "exact_s": exact.time_s,
                             "set_cover": len(base.cameras), "set_cover_score": base.score})
    return rows


def pruning(kinds: Sequence[str] = ("empty", "buildings", "targets"), seeds: Sequence[int] = range(3),
            below: float = 0.01, size: float | None = None, n_cameras: int | None = None) -> list[dict[str, Any]]:
    """One row per protocol scene: today's score, S = it less ``below``, the cameras plan keeps and lowest-g keeps."""
    rows = []
    extra = {k: v for k, v in (("size", size), ("n_cameras", n_cameras)) if v is not None}
    for kind in kinds:
        for seed in seeds:
            scene = protocol_scene(kind, seed, **extra)
            site = Site.from_scene(scene)
            today = solve(Problem(site), "local-search", seed=seed)
            design = scene.with_cameras(today.cameras)
            site = Site.from_scene(design, mesh=site.mesh)
            s = today.requirements.score - below
            _, cands = placement.make_candidates((), np.zeros((0, 3)), (), design.cameras)
            t = time.perf_counter()
            options, _ = placement.check_plan_budget(site, cands, placement.PlanOptions(seed=seed))
            planned = placement.plan(site, cands, placement.Goal(score=s), options)
            plan_s = time.perf_counter() - t
            kept_g = placement.prune_by_effectiveness(site, design.cameras, s)
            rows.append({"kind": kind, "seed": seed, "cameras": len(design.cameras), "today": today.requirements.score,
                         "score_goal": s, "plan": len(planned.cameras), "plan_score": planned.score, "plan_s": plan_s,
                         "lowest_g": len(kept_g),
                         "lowest_g_score": Problem(site, kept_g).requirement_score(kept_g).score})
    return rows


def random_poles(site: Site, n: int, seed: int) -> tuple[PTZCamera, ...]:
    """``n`` seeded poles (:data:`~ptz3d.defaults.POLE_HEIGHT`) on random cells of open ground, looking 30 degrees down."""
    rows, cols = np.nonzero(open_ground_region(site))
    pick = np.random.default_rng(seed).choice(len(rows), n, replace=False)
    g = site.grid
    return tuple(PTZCamera(f"R{i + 1}", (float(g.xs[cols[k]]), float(g.ys[rows[k]]),
                                         float(g.height[rows[k], cols[k]]) + defaults.POLE_HEIGHT),
                           tilt=math.radians(defaults.DRAFT_TILT_DEG)) for i, k in enumerate(pick))


def plan_command(scene_file: Path, *argv: str) -> dict[str, Any]:
    """``ptz3d plan FILE ARGV -o TMP`` in a child process: wall seconds, its peak RSS, and its result's plan section."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", "import sys; from ptz3d.cli import main; sys.exit(main(sys.argv[1:]))",
               "plan", str(scene_file), *argv, "-o", str(Path(tmp) / "out")]
        t0 = time.perf_counter()
        child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _, status, usage = os.wait4(child.pid, 0)
        elapsed = time.perf_counter() - t0
        err = child.stderr.read()
        child.stderr.close()
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"ptz3d plan {' '.join(argv)} failed: {err.strip()[-300:]}")
        doc = json.loads((Path(tmp) / "out" / "result.json").read_text())
    return {"wall_s": elapsed, "peak_rss_bytes": usage.ru_maxrss * 1024, "score": doc["plan"]["score"],
            "cameras": doc["plan"]["cameras"], "kinds": sorted({c["kind"] for c in doc["plan"]["chosen"]}),
            "stages": doc["plan"]["stages"], "curve": doc["plan"]["curve"], "knee": doc["plan"]["knee"]}


def city_scene(mesh: Path, folder: Path) -> Path:
    """The scene of a real mesh as ``ptz3d scene init`` drafts it, without its suggested cameras, in ``folder``.

    The mesh is copied beside it (a scene names files in its folder only).
    """
    import shutil

    from ptz3d.draft import draft_scene
    from ptz3d.files.scene_file import read_scene
    from ptz3d.files.scene_writer import write_scene

    folder.mkdir(parents=True, exist_ok=True)
    copy = folder / Path(mesh).name
    shutil.copyfile(mesh, copy)
    draft = folder / "draft.toml"
    draft.write_text(draft_scene(copy, draft).text)
    out = folder / "city.toml"
    write_scene(read_scene(draft).with_cameras(()), out)
    return out


def real_city(scene_file: Path, cameras: int = 100, seeds: Sequence[int] = range(3)) -> dict[str, Any]:
    """``plan --mounts auto --cameras N`` on a real mesh, and local-search on N seeded random poles for each seed."""
    from ptz3d.files.scene_file import read_scene

    planned = plan_command(scene_file, "--mounts", "auto", "--cameras", str(cameras))
    site = Site.from_scene(read_scene(scene_file))
    baseline = []
    for seed in seeds:
        t = time.perf_counter()
        poles = random_poles(site, cameras, seed)
        result = solve(Problem(site, poles), "local-search", seed=seed)
        baseline.append({"seed": seed, "score": result.requirements.score, "time_s": time.perf_counter() - t})
    mean = float(np.mean([b["score"] for b in baseline]))
    return {"scene": str(scene_file), "cameras": cameras, "plan": planned, "random_poles": baseline,
            "random_mean_score": mean, "ratio": planned["score"] / mean if mean > 0 else math.inf}
