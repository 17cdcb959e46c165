"""``ptz3d evaluate``: the coverage metrics of the cameras as the scene file sets them."""

from __future__ import annotations

import argparse

from ptz3d import defaults
from ptz3d.cli.common import console, load, load_site, positive_float, print_json


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ptz3d.control import Problem
    from ptz3d.metrics import evaluate_coverage
    from ptz3d.dori import dori_coverage, dori_distances, site_dori_levels
    from ptz3d.reachable import ReachableShare

    scene = load(args.file)
    site = load_site(scene, args.rho_min)
    problem = Problem(site)  # its line of sight: the mesh's, less the pedestrians' shadows where the scene says so
    cov = problem.coverage(scene.cameras)
    ev = evaluate_coverage(scene, site.grid, cov)
    # Per-site ceilings (reachable) and the requirements with theirs, so here and not in Evaluation.
    scores = problem.site_scores(scene.cameras, cov)
    reach = ReachableShare(scores["reachable"], scores["coverage_of_reachable"])
    doc = ev.to_dict() | scores
    # Each pedestrian in its best camera: box, Q_pr, Q_pv, Q_p (the numbers behind the pedestrian metrics).
    doc["pedestrian_details"] = problem.pedestrian_details(scene.cameras)
    # DORI (EN 62676-4): each camera's reach per level, and the ground's share at each level or better.
    for c, cam in zip(doc["cameras"], scene.cameras):
        c["dori"] = dori_distances(cam)
    doc["dori_coverage"] = dori_coverage(site_dori_levels(site, scene.cameras))  # at 25 px/m, whatever --rho-min is
    if scene.roi_mask is not None:
        # The metrics count every ground sample; with a region of interest, say how much of it is covered too.
        in_roi = site.roi_samples
        doc |= {"roi_samples": int(in_roi.sum()),
                "roi_coverage": float((cov.counts[in_roi] > 0).mean()) if in_roi.any() else 0.0}
    if args.json:
        print_json(doc)
        return 0
    from rich.table import Table

    con = console()
    con.print(f"[bold]{scene.name}[/bold]: {ev.samples} ground samples, {len(scene.cameras)} cameras")
    con.print(f"  coverage   {100 * ev.coverage:6.2f} %   overlap {100 * ev.overlap:6.2f} %   rho {ev.rho:.4f}")
    # Reachable: covered by some camera at some pose, the ceiling of coverage.
    con.print(f"  reachable  {100 * reach.reachable:6.2f} %   coverage of reachable {100 * reach.coverage_of_reachable:6.2f} %")
    dc = doc["dori_coverage"]
    con.print("  DORI       " + "   ".join(f"{k} {100 * v:6.2f} %" for k, v in dc.items()))
    if "roi_coverage" in doc:
        con.print(f"  region of interest {100 * doc['roi_coverage']:6.2f} % of its {doc['roi_samples']} samples covered")
    if ev.targets:
        con.print(f"  targets    {100 * ev.target_coverage:6.2f} % covered, {ev.target_successes}/{ev.targets} succeed (>= {100 * defaults.TARGET_SUCCESS:.0f} % of a disk)")
    if ev.pedestrians:
        con.print(f"  pedestrians {100 * ev.pedestrian_coverage:5.1f} % of {ev.pedestrians} covered")
    for line in requirements_lines(doc):
        con.print(line)
    table = Table("camera", "pan", "tilt", "zoom", "covered", "g", box=None, padding=(0, 2))
    for c in ev.cameras:
        table.add_row(c["name"], f"{c['pan']:.1f}", f"{c['tilt']:.1f}", f"{c['zoom']:.2f}", str(c["covered"]), f"{c['effectiveness']:.4f}")
    con.print(table)
    return 0


def requirements_lines(doc: dict) -> list[str]:
    """The operational requirements of an ``evaluate`` document, one line each under a line with the score."""
    rows = doc["requirements"]
    what = ("the implicit one: detect over the ROI, weighted as rho" if doc["requirements_implicit"]
            else f"{sum(r['met'] for r in rows)} of {len(rows)} met")
    width = max(len(r["name"]) for r in rows)
    out = [f"  requirement score {doc['requirement_score']:.4f} ({what})"]
    for r in rows:
        level = f"{r['level'] or '':9s} {r['px_per_m']:6g} px/m"
        area = f"{r['area']} ({r['samples']})"
        out.append(f"    {r['name']:{width}s}  {level}  weight {r['weight']:<4g} min {100 * r['min_share']:5.1f} %  "
                   f"{area:18s} share {100 * r['share']:5.1f} %  reachable {100 * r['reachable']:5.1f} %  "
                   f"{'met' if r['met'] else 'not met'}")
    return out


def add_parser(sub) -> None:
    """Add ``evaluate`` to the ``ptz3d`` subcommands."""
    ev = sub.add_parser("evaluate", help="coverage metrics for the cameras as the file sets them")
    ev.add_argument("file")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN, help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    ev.set_defaults(func=cmd_evaluate)
