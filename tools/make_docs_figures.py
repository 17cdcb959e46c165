#!/usr/bin/env python3
"""Draw the figures of docs/ with ptz3d's own plotting code.

    .venv/bin/python tools/make_docs_figures.py [-o docs/figures]

Writes camera_frustum.png (docs/conventions.md) and sample_plaza_coverage.png,
sample_plaza_quality.png (README).
"""

import argparse
import math
from pathlib import Path

from matplotlib.figure import Figure

from ptz3d import PTZCamera, read_scene
from ptz3d.coverage import covered_samples
from ptz3d.grid import make_grid
from ptz3d.mesh import scene_mesh
from ptz3d.viz import coverage_figure, plot_camera_frustum, quality_figure, save_figure
from ptz3d.visibility import Visibility

ROOT = Path(__file__).resolve().parents[1]


def frustum_figure() -> Figure:
    cam = PTZCamera("C1", (0.0, 0.0, 10.0), pan=math.radians(30.0), tilt=math.radians(55.0))
    fig = Figure(figsize=(11, 5.2), layout="constrained")
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    plot_camera_frustum(ax, cam)
    ax.set_title("pan 30 deg, tilt 55 deg, zoom 1: frustum and ground footprint", fontsize=9)
    ax.view_init(elev=22, azim=-105)
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    plot_camera_frustum(ax2, cam.with_ptz(pan=0.0, tilt=math.pi / 2))
    ax2.set_title("pan 0, tilt 90 (nadir): image top points along +x", fontsize=9)
    ax2.view_init(elev=35, azim=-60)
    return fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "docs" / "figures")
    out = ap.parse_args().output
    save_figure(frustum_figure(), out / "camera_frustum.png")
    scene = read_scene(ROOT / "assets" / "sample_plaza.toml")
    grid = make_grid(scene)
    cov = covered_samples(scene.cameras, grid, Visibility(grid, scene_mesh(scene)))
    save_figure(coverage_figure(scene, grid, cov), out / "sample_plaza_coverage.png")
    save_figure(quality_figure(scene, grid, cov), out / "sample_plaza_quality.png")
    print(f"wrote figures to {out}")


if __name__ == "__main__":
    main()
