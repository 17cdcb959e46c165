"""``ptz3d track``: follow the scene's walking pedestrians over time, with camera hand-off."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import add_boxes_argument, box_source, console, load, load_site, output_folder, positive_float, positive_int
from ptz3d.errors import UsageError


def cmd_track(args: argparse.Namespace) -> int:
    from ptz3d.experiments.pedestrians import write_track
    from ptz3d.files.output_set import output_set
    from ptz3d.sim.tracking import TrackOptions

    scene = load(args.file)
    if not scene.pedestrians:
        raise UsageError(f"{args.file}: pedestrians: the scene has none to track; add [[pedestrians]] with a path")
    if not scene.cameras:
        raise UsageError(f"{args.file}: cameras: the scene has no camera; add one")
    try:
        alpha = tuple(float(v) for v in args.alpha.split(","))
    except ValueError:
        alpha = ()
    if len(alpha) != 3 or not all(0 <= a < math.inf for a in alpha):
        raise UsageError(f"--alpha: {args.alpha!r} is not three finite non-negative numbers; write for example --alpha 1,1,5")
    if args.every < 1:
        raise UsageError(f"--every: {args.every} is below 1; give a frame interval of 1 or more steps")
    options = TrackOptions(duration=args.duration, dt=args.dt, alpha=alpha, init=args.init)
    from ptz3d.budget import check_track
    from ptz3d.site import estimate_bytes

    check_track(args.duration, args.dt, len(scene.cameras), len(scene.pedestrians),
                every=None if args.no_animation else args.every, base=estimate_bytes(scene))
    from rich.progress import Progress

    with Progress(transient=True) as bar:
        task = bar.add_task(f"tracking {len(scene.pedestrians)} pedestrians", total=None)
        site = load_site(scene, defaults.RHO_MIN)
        source = box_source(args.boxes, site)
        with output_set(Path(args.output), "track") as stage:  # steps, summary and animation, or none
            summary = write_track(site, options, stage, animation=not args.no_animation, every=args.every,
                                  progress=lambda k, n: bar.update(task, completed=k, total=n), box_source=source,
                                  boxes=args.boxes)
    con = console()
    con.print(f"[bold]{scene.name}[/bold]: {summary['steps']} steps of {args.dt:g} s, mean scene coverage "
              f"{100 * summary['mean_scene_coverage']:.1f} % (scene only {100 * summary['scene_only_coverage']:.1f} %), "
              f"{summary['time_s']:.1f} s")
    for p in summary["pedestrians"]:
        con.print(f"  {p['name']}: covered {100 * p['covered_fraction']:.1f} % of the time "
                  f"({100 * p['covered_when_visible']:.1f} % when some camera could see it), {p['handoffs']} hand-offs, "
                  f"Q_p mean {p['mean_qp']:.3f} min {p['min_qp']:.3f}")
    if summary.get("detector"):
        d = summary["detector"]
        recall = "-" if d["recall"] is None else f"{d['recall']:.3f}"
        precision = "-" if d["precision"] is None else f"{d['precision']:.3f}"
        con.print(f"  detector: {d['found']} of {d['in_image']} pedestrians in view found (recall {recall}), "
                  f"precision {precision} over {d['images']} images")
    con.print(f"  wrote {args.output}/steps.jsonl, summary.json" + ("" if args.no_animation else ", animation.gif"))
    return 0


def add_parser(sub) -> None:
    """Add ``track`` to the ``ptz3d`` subcommands."""
    tr = sub.add_parser("track", help="follow the scene's walking pedestrians over time, with camera hand-off")
    tr.add_argument("file")
    tr.add_argument("--duration", type=positive_float, required=True, help="seconds to simulate")
    tr.add_argument("--dt", type=positive_float, default=1.0, help="time step in seconds (default 1)")
    tr.add_argument("--alpha", default="1,1,5", help="alpha_g,alpha_q,alpha_p (default 1,1,5 as in the paper's Appendix E)")
    tr.add_argument("--init", choices=["camera", "current"], default="camera",
                    help="first step's scene coverage: the papers' random start (default) or the cameras as the file sets them")
    add_boxes_argument(tr)
    tr.add_argument("--every", type=positive_int, default=1, help="animation frame every N steps (default 1)")
    tr.add_argument("--no-animation", action="store_true", help="skip animation.gif")
    tr.add_argument("-o", "--output", required=True, type=output_folder, help="folder for steps.jsonl, summary.json and animation.gif")
    tr.set_defaults(func=cmd_track)
