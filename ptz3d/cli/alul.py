"""``ptz3d alul``: the ALUL of the region of interest's uncovered regions, and what no pan can ever see."""

from __future__ import annotations

import argparse

from ptz3d import defaults
from ptz3d.cli.common import console, load, load_site, positive_float, print_json, result_cameras
from ptz3d.errors import UsageError


def cmd_alul(args: argparse.Namespace) -> int:
    import numpy as np

    from ptz3d.alul import uncovered_regions
    from ptz3d.control import Problem
    from ptz3d.sim.acquisition import pan_masks, visible_cells

    scene = load(args.file)
    cams = result_cameras(scene, args.result) if args.result else list(scene.cameras)
    if 360.0 / args.pan_step != round(360.0 / args.pan_step):
        raise UsageError(f"--pan-step: {args.pan_step:g} does not divide 360; give for example 5 or 10")
    problem = Problem(load_site(scene, args.rho_min), cams)
    with console().status("step 1/3: coverage and line of sight...") as status:
        grid = problem.grid
        roi = problem.site.roi
        seen = np.zeros(grid.shape, dtype=bool)
        seen[grid.ground] = problem.coverage(cams).counts > 0
        status.update("step 2/3: the uncovered regions...")
        regions = uncovered_regions(roi & ~seen, grid.interval)
        status.update(f"step 3/3: the pan sweep ({round(360.0 / args.pan_step)} pans x {len(cams)} cameras)...")
        pm = pan_masks(problem, cams, roi, pan_step_deg=args.pan_step) if cams else None
        visible = float(visible_cells(pm).mean()) if pm is not None and pm.masks.shape[2] else 0.0
    n_roi = int(roi.sum())
    order = np.argsort(-regions.alul)
    doc = {
        "scene": scene.name, "cell_size": grid.interval, "roi_cells": n_roi,
        "covered_fraction": float((roi & seen).sum() / n_roi) if n_roi else 0.0,
        "visible_fraction": visible, "occluded_fraction": 1.0 - visible if n_roi else 0.0,
        "max_alul": regions.max_alul, "max_alul_cells": regions.max_alul / grid.interval,
        "regions": [{"area": float(regions.area[k]), "perimeter": float(regions.perimeter[k]), "alul": float(regions.alul[k])}
                    for k in order],
    }
    if args.json:
        print_json(doc)
        return 0
    con = console()
    con.print(f"[bold]{scene.name}[/bold]: {n_roi} ROI cells of {grid.interval:g} m, {len(cams)} cameras")
    con.print(f"  covered now {100 * doc['covered_fraction']:.1f} %, visible at some pan {100 * visible:.1f} %, "
              f"never visible {100 * doc['occluded_fraction']:.1f} %")
    con.print(f"  {len(order)} uncovered regions; Max-ALUL {doc['max_alul']:.2f} m ({doc['max_alul_cells']:.3f} cells)")
    for r in doc["regions"][:5]:
        con.print(f"    area {r['area']:.0f} m^2, perimeter {r['perimeter']:.1f} m, ALUL {r['alul']:.2f} m")
    return 0


def add_parser(sub) -> None:
    """Add ``alul`` to the ``ptz3d`` subcommands."""
    al = sub.add_parser("alul", help="ALUL of the region of interest's uncovered regions, and what no pan can ever see")
    al.add_argument("file")
    al.add_argument("--result", help="a result.json of ptz3d solve: its pan, tilt and zoom")
    al.add_argument("--pan-step", type=positive_float, default=10.0, help="pan sweep step for the visible cells, degrees (default 10)")
    al.add_argument("--json", action="store_true", help="print one JSON object")
    al.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN)
    al.set_defaults(func=cmd_alul)
