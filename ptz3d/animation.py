"""An animation of a tracking run: the top-down map beside the following cameras' views.

Each frame is a matplotlib figure drawn off screen: on the left the scene from
above with the covered cells, every footprint, and each pedestrian joined to
the camera that follows it; on the right what those cameras see (rendered with
pyrender at a reduced size). Frames are written as an animated GIF (Pillow).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from ptz3d.camera import footprint_polygon
from ptz3d.control import Problem
from ptz3d.files.atomic import atomic_path
from ptz3d.sim.tracking import TrackResult
from ptz3d.viz import draw_scene_outline

# Colours of the pedestrians, cycled.
PEDESTRIAN_COLOURS = ("#d32f2f", "#1565c0", "#f9a825", "#6a1b9a", "#2e7d32", "#ef6c00")


def _thumbnail(cam, width: int):
    """The camera at a reduced image size, the same field of view."""
    w, h = cam.resolution
    return dataclasses.replace(cam, resolution=(width, max(1, round(h * width / w))))


def frame(problem: Problem, result: TrackResult, k: int, mesh, views: int = 3, view_width: int = 320) -> np.ndarray:
    """The RGB image of step ``k``."""
    cams = result.cameras[k]
    peds = result.pedestrians[k]
    step = result.steps[k]
    scene = dataclasses.replace(problem.scene, pedestrians=peds, cameras=cams)
    followed = []
    for p in step["pedestrians"]:
        if p["camera"] is not None and p["camera"] not in followed:
            followed.append(p["camera"])
    followed = followed[:views]
    fig = Figure(figsize=(12.0, 5.2), dpi=80, layout="constrained")
    grid = fig.add_gridspec(max(len(followed), 1), 2, width_ratios=[1.5, 1])
    ax = fig.add_subplot(grid[:, 0])
    cov = problem.coverage(cams)
    counts = np.zeros(problem.grid.shape, dtype=int)
    counts[problem.grid.ground] = cov.counts
    tint = np.ones((*problem.grid.shape, 3))
    tint[counts == 1] = (0.72, 0.88, 0.72)
    tint[counts > 1] = (0.98, 0.80, 0.60)
    tint[problem.grid.building] = (0.25, 0.29, 0.33)
    h = problem.grid.interval
    ax.imshow(tint, origin="lower", extent=(0, problem.grid.xs[-1] + h / 2, 0, problem.grid.ys[-1] + h / 2),
              interpolation="nearest")
    for cam in cams:
        poly = footprint_polygon(cam, problem.rho_min)
        if not poly.is_empty:
            x, y = poly.exterior.xy
            ax.plot(x, y, lw=0.6, color="#555555")
    draw_scene_outline(ax, scene)
    by_name = {c.name: c for c in cams}
    for j, (ped, row) in enumerate(zip(peds, step["pedestrians"])):
        colour = PEDESTRIAN_COLOURS[j % len(PEDESTRIAN_COLOURS)]
        ax.plot(*ped.position, "*", ms=11, color=colour, mec="black", mew=0.5)
        if row["camera"] is not None:
            c = by_name[row["camera"]]
            ax.plot([c.position[0], ped.position[0]], [c.position[1], ped.position[1]], color=colour, lw=1.2)
    ax.set_title(f"t = {step['time']:.0f} s   scene coverage {100 * step['scene_coverage']:.1f} %", fontsize=10)
    if followed:
        from ptz3d.render import render_views

        # The step's positions (peds) and time: walkers swing their limbs from frame to frame.
        rendered = render_views(scene, [_thumbnail(by_name[n], view_width) for n in followed], mesh,
                                time=float(step["time"]))
        for r, (name, view) in enumerate(zip(followed, rendered)):
            a = fig.add_subplot(grid[r, 1])
            a.imshow(view.color)
            who = ", ".join(f"{p['name']} (Q_p {p['qp']:.2f})" for p in step["pedestrians"] if p["camera"] == name)
            a.set_title(f"{name}: {who}", fontsize=8)
            a.set_axis_off()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def write_animation(problem: Problem, result: TrackResult, path: str | Path, mesh=None, every: int = 1,
                    seconds_per_frame: float = 0.25, progress: Callable[[int, int], None] | None = None) -> Path:
    """Write the run as an animated GIF, one frame every ``every`` steps."""
    ks = list(range(0, len(result.steps), max(1, every)))
    frames = []
    for n, k in enumerate(ks):
        frames.append(Image.fromarray(frame(problem, result, k, mesh)))
        if progress is not None:
            progress(n + 1, len(ks))
    path = Path(path)
    with atomic_path(path) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=int(1000 * seconds_per_frame), loop=0)
    return path
