#!/usr/bin/env python3
"""The render box source with humanoid bodies against the old box proxies, side by side in one run.

    .venv/bin/python tools/bench_bodies.py [--repeat 5] [-o docs/results/hog/bench_bodies.txt]

Times ``ptz3d.render.boxes.render_boxes`` (one instance pass per camera, the
boxes of the visible pixels) over every camera of assets/street_circle.toml
and assets/pedestrians_static.toml, with ``bodies="humanoid"`` and
``bodies="box"``, alternating the two, and prints the medians and their
ratio. Goal (issue 14): humanoid within 1.5x the box.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

SCENES = ("street_circle", "pedestrians_static")
GOAL = 1.5


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("-o", "--output", default=None, help="also write the table here")
    args = ap.parse_args()
    from ptz3d import defaults
    from ptz3d.cli.common import load
    from ptz3d.render.body import SECTIONS
    from ptz3d.render.boxes import render_boxes
    from ptz3d.site import Site

    root = Path(__file__).resolve().parents[1] / "assets"
    lines = [" ".join([".venv/bin/python", "tools/bench_bodies.py", *sys.argv[1:]]),
             f"render_boxes over every camera, median of {args.repeat} runs each, alternating; SECTIONS = {SECTIONS}",
             f"{'scene':28s} {'cameras':>7s} {'peds':>5s} {'box ms':>9s} {'humanoid ms':>12s} {'ratio':>6s}"]
    worst = 0.0
    for name in SCENES:
        scene = load(str(root / f"{name}.toml"))
        site = Site.from_scene(scene, defaults.RHO_MIN)
        cams = list(scene.cameras)
        times = {"box": [], "humanoid": []}
        for kind in times:  # warm-up: GL, the body cache
            render_boxes(scene, cams, site.mesh, grid=site.grid, bodies=kind)
        for _ in range(args.repeat):
            for kind in times:
                t0 = time.perf_counter()
                render_boxes(scene, cams, site.mesh, grid=site.grid, bodies=kind)
                times[kind].append(1000.0 * (time.perf_counter() - t0))
        box, hum = statistics.median(times["box"]), statistics.median(times["humanoid"])
        worst = max(worst, hum / box)
        lines.append(f"{scene.name:28s} {len(cams):7d} {len(scene.pedestrians):5d} {box:9.1f} {hum:12.1f} {hum / box:6.2f}")
    lines.append(f"worst ratio {worst:.2f}: {'within' if worst <= GOAL else 'over'} the {GOAL}x goal")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.output:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
