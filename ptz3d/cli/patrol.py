"""``ptz3d patrol``: preset tours for too few cameras, designed for a cycle and scored over it (:mod:`ptz3d.patrol`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import (
    console, load, load_site, non_negative_float, non_negative_int, output_folder, positive_float, positive_int,
    result_cameras,
)
from ptz3d.errors import UsageError


def cmd_patrol(args: argparse.Namespace) -> int:
    from ptz3d.cli.common import progress_bar
    from ptz3d.control import Problem, solve
    from ptz3d.files.output_set import output_set
    from ptz3d.files.results import to_jsonable, write_result
    from ptz3d.files.tours import tours_document
    from ptz3d.patrol import PatrolOptions, Tour, check_cycle, cycle_score, design_tours, file_tours

    scene = load(args.file)
    if args.simulate:
        return _simulate(scene, args)
    if args.cycle is None:
        raise UsageError("--cycle: give the tours' cycle in seconds, for example --cycle 60 (or --simulate)")
    options = PatrolOptions(min_dwell_s=args.min_dwell, max_stops=args.max_stops, seed=args.seed)
    cameras = result_cameras(scene, args.result) if args.result else scene.cameras
    check_cycle(cameras, args.cycle, options)          # before the site: a bad cycle costs nothing
    site = load_site(scene, args.rho_min)
    if args.result:
        home = tuple(cameras)
    else:
        with progress_bar("the static design (local-search)", None) as update:
            home = tuple(solve(Problem(site), "local-search", seed=args.seed, progress=lambda k, c: update(k)).cameras)
    problem = Problem(site, home)
    with progress_bar(f"designing {len(home)} tours for a {args.cycle:g} s cycle", None, unit="stop") as update:
        tours = design_tours(problem, args.cycle, options, progress=lambda k, n: update(k))
    score = cycle_score(problem, tours, args.cycle)
    static = cycle_score(problem, [Tour.still(c, args.cycle) for c in home], args.cycle)
    # tours.json as ptz3d.files.tours reads it, with the time-averaged score of the tours and of the static design.
    doc = tours_document(file_tours(tours, args.cycle, score.requirements, str(Path(scene.source).resolve())))
    doc["score"] = score.score
    doc["static"] = {"score": static.score, "requirements": [r.to_dict() for r in static.requirements]}
    doc = to_jsonable(doc)
    if args.output:
        from ptz3d.animation import tour_frame_times, write_tour_animation

        with output_set(args.output, "patrol") as out:       # tours.json and tour.gif, or neither
            write_result(out / "tours.json", doc)
            if tours:
                with progress_bar("drawing tour.gif", len(tour_frame_times(args.cycle)), unit="frame") as update:
                    write_tour_animation(problem, tours, args.cycle, out / "tour.gif", progress=update)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    con = console()
    con.print(f"[bold]{scene.name}[/bold]: {len(tours)} tours for a {args.cycle:g} s cycle, "
              f"{sum(len(t.stops) for t in tours)} stops; time-averaged requirement score {score.score:.4f} "
              f"(static {static.score:.4f})")
    for r, s in zip(score.requirements, static.requirements):
        gap = r.gap_s["max"] if r.gap_s is not None else None
        gap_text = "no reachable sample" if gap is None else ("never, for some reachable sample" if gap == float("inf")
                                                              else f"{gap:.1f} s")
        con.print(f"  {r.name:<16} time share {100 * r.time_share:5.1f} %  seen per cycle {100 * r.seen_per_cycle:5.1f} % "
                  f"(static {100 * s.seen_per_cycle:5.1f} %)  worst revisit gap {gap_text}")
    if args.output:
        con.print(f"  wrote {args.output}/tours.json" + (", tour.gif (the coverage over one cycle)" if tours else ""))
    return 0


def _simulate(scene, args: argparse.Namespace) -> int:
    """``--simulate``: the ALUL simulation on the scene's cameras, the patrol against the panning algorithms."""
    from ptz3d.errors import BudgetError
    from ptz3d.experiments.acquisition import compare_on_scene

    if args.steps > defaults.MAX_TRACK_STEPS:   # each step's seen cells are kept for the metrics
        raise BudgetError(f"--steps: {args.steps:,} is over the limit of {defaults.MAX_TRACK_STEPS:,} steps; give fewer")
    if not scene.cameras:
        raise UsageError(f"{args.file}: the scene has no cameras to simulate; add [[cameras]]")
    out = compare_on_scene(scene, args.targets, args.steps, args.seed)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    con = console()
    con.print(f"[bold]{scene.name}[/bold]: {args.targets} targets, {args.steps} steps, seed {args.seed}")
    for name, m in out["methods"].items():
        acquire = "-" if m["acquire"] is None else f"{m['acquire']:.2f}"
        tracked = "-" if m["tracked"] is None else f"{m['tracked']:.2f}"
        con.print(f"  {name:<12} acquire {acquire:>8} steps  tracked {tracked:>8} steps  coverage {100 * m['coverage']:5.1f} %")
    return 0


def add_parser(sub) -> None:
    """Add ``patrol`` to the ``ptz3d`` subcommands."""
    from ptz3d.patrol import MIN_DWELL_S

    pa = sub.add_parser("patrol", help="preset tours for too few cameras: stops, dwells and moves, scored over a cycle")
    pa.add_argument("file")
    pa.add_argument("--result", help="a result.json whose pointing is each camera's home stop (default: local-search's)")
    pa.add_argument("--cycle", type=positive_float, metavar="SECONDS", help="the tours' common cycle, seconds")
    pa.add_argument("--min-dwell", type=non_negative_float, default=MIN_DWELL_S, metavar="SECONDS",
                    help=f"seconds every stop holds at least (default {MIN_DWELL_S:g})")
    pa.add_argument("--max-stops", type=positive_int, default=None, metavar="K",
                    help="the most stops of a tour (default: as many as fit the cycle and add something seen)")
    pa.add_argument("--seed", type=non_negative_int, default=0, help="seed of the static design's restarts (default 0)")
    pa.add_argument("--simulate", action="store_true",
                    help="instead: the ALUL simulation of the scene's cameras panning (patrol against hill-climb and S-ALUL)")
    pa.add_argument("--targets", type=positive_int, default=100, help="--simulate: seeded targets (default 100)")
    pa.add_argument("--steps", type=positive_int, default=1000, help="--simulate: time steps (default 1000)")
    pa.add_argument("-o", "--output", type=output_folder, help="folder for tours.json and tour.gif")
    pa.add_argument("--json", action="store_true", help="print tours.json")
    pa.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN,
                    help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    pa.set_defaults(func=cmd_patrol)
