#!/usr/bin/env python3
"""HOG recall on the bundled scenes' rendered pedestrians: the issue-14 goal, measured.

    .venv/bin/python tools/hog_recall.py [-o docs/results/hog/recall.md] [--pairs 10] [--seed 0]

The evaluation set, per scene (assets/intersection, pedestrians_static,
pedestrians_crowd_100, sample_plaza, street_line, street_circle):

* the scene's own camera pointing (every camera, as the file sets it);
* for up to ``--pairs`` (camera, pedestrian) pairs drawn with ``--seed`` from
  those with a clear line of sight (``Problem(site).pedestrian_reachable``):
  the camera aimed at the pedestrian's middle (``PTZCamera.aimed_at``) at the
  zooms that make its analytic box about 160 and 320 px tall (zoom clamped to
  the camera's range, so a far pedestrian may stay smaller).

Every view is rendered at the camera's own resolution, pedestrians posed at
time 0, the detector run (ptz3d.render.detectors.camera_detections, the
project's HOG settings) and its detections matched one to one to the
analytic boxes (IoU >= MIN_IOU). A pedestrian-view counts for recall when it
is *unoccluded*: visible fraction >= 0.9 (its visible pixels over its pixels
drawn alone) and its analytic box wholly inside the image (not cut by the
border); and *tall*: analytic box >= 128 px. Unmatched detections are counted
over every view of the set. Writes the table (markdown) with this command.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

SCENES = ("intersection", "pedestrians_static", "pedestrians_crowd_100", "sample_plaza", "street_line", "street_circle")
MIN_VISIBLE = 0.9     # visible fraction of an unoccluded pedestrian
MIN_HEIGHT = 128.0    # px, analytic box height of a pedestrian that counts
TARGET_HEIGHTS = (160.0, 320.0)  # px, the analytic box heights the aimed views zoom to
GOAL_RECALL, GOAL_UNMATCHED = 0.70, 1.0


def aimed_views(problem, pairs: int, rng: np.random.Generator) -> list:
    """Cameras aimed at reachable pedestrians at zooms for TARGET_HEIGHTS, ``pairs`` pairs at most."""
    from ptz3d.pedestrians import analytic_boxes

    scene = problem.site.scene
    cams = list(scene.cameras)
    reach = problem.pedestrian_reachable(cams)
    ground = np.asarray(problem.pedestrian_ground, dtype=float)
    cand = np.argwhere(reach)
    if len(cand) > pairs:
        cand = cand[np.sort(rng.choice(len(cand), size=pairs, replace=False))]
    out = []
    for i, k in cand:
        cam, ped = cams[i], scene.pedestrians[k]
        middle = np.array([*ped.position, ground[k] + 0.5 * ped.height])
        at1 = cam.aimed_at(middle, zoom=1.0)
        box = analytic_boxes([at1], [ped], ground[k:k + 1])[0, 0]
        if np.isnan(box[3]):
            continue
        for n, target in enumerate(TARGET_HEIGHTS):
            zoom = float(np.clip(target / box[3], *cam.zoom_range))
            aimed = cam.aimed_at(middle, zoom=zoom)
            out.append(dataclasses.replace(aimed, name=f"{cam.name}-{ped.name}-{n}"))
    return out


def evaluate(path: Path, pairs: int, seed: int, hog_params: dict) -> dict:
    """Counts of one scene's evaluation set."""
    from ptz3d import defaults
    from ptz3d.cli.common import load
    from ptz3d.control import Problem
    from ptz3d.render.detectors import camera_detections
    from ptz3d.site import Site

    scene = load(str(path))
    site = Site.from_scene(scene, defaults.RHO_MIN)
    problem = Problem(site)
    cams = list(scene.cameras) + aimed_views(problem, pairs, np.random.default_rng(seed))
    found = camera_detections(scene, cams, site.mesh, grid=site.grid, **hog_params)
    eligible = hit = unmatched = n_det = 0
    for cam, det in zip(cams, found):
        w, h = cam.resolution
        matched = {d["pedestrian"] for d in det.record["detections"] if d["pedestrian"] is not None}
        n_det += len(det.record["detections"])
        unmatched += sum(d["pedestrian"] is None for d in det.record["detections"])
        for p in det.record["pedestrians"]:
            b = p["box"]
            if b is None or p["visible_fraction"] < MIN_VISIBLE or b[3] - b[1] < MIN_HEIGHT:
                continue
            if b[0] <= 0.0 or b[1] <= 0.0 or b[2] >= w or b[3] >= h:
                continue  # cut by the image border
            eligible += 1
            hit += p["name"] in matched
    return {"scene": scene.name, "views": len(cams), "eligible": eligible, "found": hit,
            "detections": n_det, "unmatched": unmatched}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="docs/results/hog/recall.md")
    ap.add_argument("--pairs", type=int, default=10, help="aimed (camera, pedestrian) pairs per scene")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a HOG_PARAMS entry")
    args = ap.parse_args()
    from ptz3d.render import detectors

    params = {}
    for pair in args.set:
        key, value = pair.split("=", 1)
        params[key] = eval(value, {})  # a tool's own knob: numbers and tuples
    root = Path(__file__).resolve().parents[1] / "assets"
    rows, t0 = [], time.perf_counter()
    for name in args.scenes.split(","):
        rows.append(evaluate(root / f"{name}.toml", args.pairs, args.seed, params))
        r = rows[-1]
        print(f"{r['scene']}: {r['found']}/{r['eligible']} found, {r['unmatched']} unmatched in {r['views']} views",
              flush=True)
    tot = {k: sum(r[k] for r in rows) for k in ("views", "eligible", "found", "detections", "unmatched")}
    recall = tot["found"] / tot["eligible"] if tot["eligible"] else float("nan")
    per_view = tot["unmatched"] / tot["views"] if tot["views"] else float("nan")
    met = recall >= GOAL_RECALL and per_view <= GOAL_UNMATCHED
    hog = {**detectors.HOG_PARAMS, **params}
    lines = [
        "# HOG recall on the bundled scenes (issue 14)", "",
        "```", " ".join([".venv/bin/python", "tools/hog_recall.py", *sys.argv[1:]]), "```", "",
        f"Goal: recall >= {GOAL_RECALL:.0%} on unoccluded pedestrians (visible fraction >= {MIN_VISIBLE}, analytic box "
        f"wholly in the image) at least {MIN_HEIGHT:.0f} px tall, <= {GOAL_UNMATCHED:g} unmatched detection per view. "
        f"Views: each scene's own cameras, plus up to {args.pairs} reachable (camera, pedestrian) pairs (seed "
        f"{args.seed}) aimed at the pedestrian at zooms for {', '.join(f'{h:.0f}' for h in TARGET_HEIGHTS)} px. "
        f"Matching: one to one, IoU >= {detectors.MIN_IOU}. HOG: `{hog}`, "
        f"upscale {detectors.HOG_UPSCALE}.", "",
        "| scene | views | eligible | found | recall | detections | unmatched | unmatched / view |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows + [{"scene": "**all**", **tot}]:
        rec = r["found"] / r["eligible"] if r["eligible"] else float("nan")
        lines.append(f"| {r['scene']} | {r['views']} | {r['eligible']} | {r['found']} | {rec:.3f} | {r['detections']} | "
                     f"{r['unmatched']} | {r['unmatched'] / max(r['views'], 1):.2f} |")
    per_scene = np.mean([r["found"] / r["eligible"] for r in rows if r["eligible"]])
    lines += ["", f"Recall {recall:.3f} (pooled over every eligible pedestrian-view; the mean of the per-scene "
              f"recalls is {per_scene:.3f}), unmatched per view {per_view:.2f}: goal {'met' if met else 'not met'} "
              f"(pooled). ({time.perf_counter() - t0:.0f} s)", ""]
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
