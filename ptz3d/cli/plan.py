"""``ptz3d plan``: choose the mounts, a model for each, and their pointing for a goal (:mod:`ptz3d.placement`)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import (
    console, load, load_site, non_negative_float, non_negative_int, output_folder, positive_float, positive_int,
)
from ptz3d.errors import UsageError


def _score(text: str) -> float:
    """``--score``: a requirement score in (0, 1], or a percentage written ``90%``."""
    value = text.strip()
    scale = 100.0 if value.endswith("%") else 1.0
    try:
        x = float(value.rstrip("%")) / scale
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; give a requirement score such as 0.9 (or 90%)") from None
    if not 0.0 < x <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is outside (0, 1]; give a requirement score such as 0.9 (or 90%)")
    return x


def cmd_plan(args: argparse.Namespace) -> int:
    import numpy as np

    from ptz3d import viz
    from ptz3d.cli.common import progress_bar
    from ptz3d.control.base import Problem, finish, history_entry
    from ptz3d.files.output_set import output_set
    from ptz3d.files.results import result_document, to_jsonable, versions, write_result
    from ptz3d.files.scene_writer import write_scene
    from ptz3d.placement import Goal, PlanOptions, check_goal, check_plan_budget, plan, plan_candidates

    goal = Goal(cameras=args.cameras, score=args.score, budget=args.budget)
    scene = load(args.file)
    site = load_site(scene, args.rho_min)
    mounts, candidates = plan_candidates(site, args.mounts)
    check_goal(goal, np.array([c.mount for c in candidates]), np.array([c.cost for c in candidates]))
    options, triples = check_plan_budget(site, candidates, PlanOptions(seed=args.seed, overlap_weight=args.overlap_weight))
    with progress_bar(f"planning: {goal.describe()} of {len(candidates)} candidates", None, unit="step") as update:
        result = plan(site, candidates, goal, options, progress=lambda stage, done, total: update(done, total))
    result.stages["triples_estimate"] = triples
    problem = Problem(site, result.cameras)
    cov = problem.coverage(result.cameras)
    history = [history_entry(problem, 0, result.cameras, cov=cov)]
    run = finish("plan", problem, result.cameras, history, time.perf_counter() - result.stages["total_s"], options,
                 1, cov=cov)
    # The result's cameras are the planned scene's: it names OUT/scene.toml, which ``report`` and ``serve`` read with it.
    scene_file = Path(args.output) / "scene.toml" if args.output else args.file
    doc = to_jsonable(result_document(run.to_dict(), problem.site_scores(result.cameras, cov), scene_file, versions()))
    doc["plan"] = to_jsonable(result.section(mounts, args.mounts, scene.cameras if args.mounts != "auto" else ()))
    planned = scene.with_cameras(result.cameras)
    if args.output:
        with output_set(args.output, "plan") as out:
            write_result(out / "result.json", doc)
            fig = viz.plan_figure(planned, site.grid, cov, doc["plan"])
            viz.save_figure(fig, out / "plan.png")
            try:
                write_scene(planned, out / "scene.toml", folder=args.output)
            except ValueError as err:
                raise UsageError(f"-o: {err}") from None
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    section = doc["plan"]
    con = console()
    installed = f", {section['installed_cameras']} of them installed cameras" if section["installed_cameras"] else ""
    con.print(f"[bold]{scene.name}[/bold]: {goal.describe()}, from {section['candidates']} candidates on "
              f"{section['mounts']} mounts ({args.mounts}{installed}), in {result.stages['total_s']:.1f} s")
    con.print(f"  {section['cameras']} cameras, cost {section['cost']:g}, requirement score {section['score']:.4f} "
              f"(the candidates' ceiling {section['ceiling']:.4f}); knee of the curve at {section['knee']} cameras")
    for c in section["chosen"]:
        con.print(f"  {c['name']:<16} {c['kind']:<7} {c['model']:<12} pan {c['pan']:6.1f}  tilt {c['tilt']:5.1f}  "
                  f"zoom {c['zoom']:5.2f}  cost {c['cost']:g}")
    if section["removable"]:
        con.print(f"  removable: {', '.join(section['removable'])}")
    if args.output:
        con.print(f"  wrote {args.output}/result.json, scene.toml (with the files it names), plan.png")
    return 0


def add_parser(sub) -> None:
    """Add ``plan`` to the ``ptz3d`` subcommands."""
    from ptz3d.placement import MOUNT_SOURCES

    pl = sub.add_parser("plan", help="choose mounts, camera models and pointing: how many cameras a requirement needs")
    pl.add_argument("file")
    pl.add_argument("--mounts", choices=MOUNT_SOURCES, default="scene",
                    help="candidates: the scene's [[mounts]] and cameras, automatic ones (poles, walls, roof edges), "
                         "or both (default scene)")
    goal = pl.add_mutually_exclusive_group(required=True)
    goal.add_argument("--cameras", type=positive_int, help="the best N cameras")
    goal.add_argument("--score", type=_score, help="the fewest cameras whose requirement score reaches S (0-1, or 90%%)")
    goal.add_argument("--budget", type=positive_float, help="the best score within a total cost (mounts' plus models' costs)")
    pl.add_argument("--seed", type=non_negative_int, default=0,
                    help="seed of the candidates sampled to size the plan, and of the pointing (default 0)")
    pl.add_argument("--overlap-weight", type=non_negative_float, default=0.0, metavar="LAMBDA",
                    help="price of a sample seen twice, against the score (default 0: the score alone)")
    pl.add_argument("-o", "--output", type=output_folder, help="folder for result.json, scene.toml and plan.png")
    pl.add_argument("--json", action="store_true", help="print the result as one JSON object")
    pl.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN,
                    help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    pl.set_defaults(func=cmd_plan)
