"""Animations: a tracking run (``animation.gif``) and one cycle of preset tours (``tour.gif``).

A **tracking run**: each frame is a matplotlib figure drawn off screen: on the
left the scene from above with the covered cells, every footprint, and each
pedestrian joined to the camera that follows it; on the right what those
cameras see (rendered with pyrender at a reduced size).

A **tour cycle** (:func:`write_tour_animation`): the coverage map of
:func:`ptz3d.viz.plot_coverage` at evenly spaced times of the cycle, one frame
a second up to :data:`TOUR_MAX_FRAMES`, each with the cells the cameras see
at their stops then (:func:`ptz3d.patrol.cameras_at`); a camera on the move
sees nothing (as :func:`ptz3d.patrol.cycle_score` counts it) and is drawn as a
hollow marker. The network's view is piecewise constant (it changes only at
:func:`ptz3d.patrol.events`): every stop's covered samples are computed once,
in one batch, and each distinct set of stops is counted once, however many
frames show it.

Both are written as animated GIFs (Pillow), atomically.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable, Iterator, NamedTuple, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from ptz3d.camera import footprint_polygon
from ptz3d.control import Problem
from ptz3d.coverage import Coverage
from ptz3d.files.atomic import atomic_path
from ptz3d.patrol import Tour, cameras_at
from ptz3d.sim.tracking import TrackResult
from ptz3d.viz import draw_scene_outline, plot_coverage

# Colours of the pedestrians, cycled.
PEDESTRIAN_COLOURS = ("#d32f2f", "#1565c0", "#f9a825", "#6a1b9a", "#2e7d32", "#ef6c00")
# A tour GIF has a frame a second of its cycle, at most this many (then evenly spaced over the cycle): with
# defaults.ANIMATION_FRAME_BYTES a frame, 120 frames hold about 240 MiB until written, and play for 30 s.
TOUR_MAX_FRAMES = 120
# Seconds each frame of a GIF shows (both animations): a tour's 60 s cycle plays in 15 s.
SECONDS_PER_FRAME = 0.25
# A tour frame's title names each camera's stop up to this many cameras; with more it counts them.
TOUR_NAMED_CAMERAS = 6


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
                    seconds_per_frame: float = SECONDS_PER_FRAME, progress: Callable[[int, int], None] | None = None) -> Path:
    """Write the run as an animated GIF, one frame every ``every`` steps."""
    ks = list(range(0, len(result.steps), max(1, every)))
    frames = []
    for n, k in enumerate(ks):
        frames.append(Image.fromarray(frame(problem, result, k, mesh)))
        if progress is not None:
            progress(n + 1, len(ks))
    return _write_gif(frames, path, seconds_per_frame)


def _write_gif(frames: list, path: str | Path, seconds_per_frame: float) -> Path:
    """Write Pillow images ``frames`` as one looping animated GIF at ``path``, atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=int(1000 * seconds_per_frame), loop=0)
    return path


# --------------------------------------------------------------------------
# one cycle of preset tours
# --------------------------------------------------------------------------

def tour_frame_times(cycle: float, max_frames: int = TOUR_MAX_FRAMES) -> np.ndarray:
    """(F,) float, seconds into the cycle of each frame of a tour GIF.

    One a second from 0 (0, 1, ..., the last whole second before ``cycle``);
    over ``max_frames`` of them, ``max_frames`` evenly spaced from 0 (a stop
    shorter than the spacing may then fall between two frames). The cycle's end
    is its start again, so no frame shows it twice.
    """
    if not (math.isfinite(cycle) and cycle > 0.0):
        raise ValueError(f"cycle: {cycle!r} is not a positive number of seconds")
    if max_frames < 1:
        raise ValueError(f"max_frames: {max_frames} is below 1")
    n = max(1, math.ceil(cycle - 1e-9))
    if n <= max_frames:
        return np.arange(n, dtype=float)
    return np.linspace(0.0, cycle, max_frames, endpoint=False)


class TourView(NamedTuple):
    """What the network sees at one time of the cycle.

    cameras : tuple of (PTZCamera or None)
        Per tour, the camera posed at its stop, or None while it moves (:func:`ptz3d.patrol.cameras_at`).
    stops : tuple of (int or None)
        Per tour, the number of the stop it holds (0 the first), or None.
    coverage : Coverage
        Of the cameras at their stops (``indices`` in the order of those cameras; moving ones have none).
    """

    cameras: tuple
    stops: tuple
    coverage: Coverage


def tour_views(problem: Problem, tours: Sequence[Tour], cycle: float, times: Sequence[float]) -> list[TourView]:
    """The network's view at each of ``times`` (seconds into the cycle), one :class:`TourView` each.

    Every stop's covered samples come from one batch of the coverage model
    (``problem.coverage``, so ``problem`` holds the site); each distinct set of
    stops is counted once and shared by the frames that show it.
    """
    posed = [[tour.camera_at(j) for j in range(len(tour.stops))] for tour in tours]
    flat = [cam for row in posed for cam in row]
    batch = iter(problem.coverage(flat).indices if flat else ())
    covered = [[next(batch) for _ in row] for row in posed]
    number: list[dict] = [{} for _ in tours]        # per tour, the stop number of each posed camera (the first of equal poses)
    for i, row in enumerate(posed):
        for j, cam in enumerate(row):
            number[i].setdefault(cam, j)
    n = problem.grid.n_samples
    seen: dict[tuple, TourView] = {}
    out = []
    for t in times:
        cams = tuple(cameras_at(tours, float(t), cycle))
        if cams not in seen:
            stops = tuple(None if c is None else number[i][c] for i, c in enumerate(cams))
            cov = Coverage.from_indices([covered[i][j] for i, j in enumerate(stops) if j is not None], n)
            seen[cams] = TourView(cams, stops, cov)
        out.append(seen[cams])
    return out


def tour_frames(problem: Problem, tours: Sequence[Tour], cycle: float, times: Sequence[float],
                views: Sequence[TourView] | None = None) -> Iterator[np.ndarray]:
    """Each frame of a tour GIF at ``times`` (seconds into the cycle): (h, w, 3) uint8, in order.

    ``views``: :func:`tour_views` of the same times, when made already. The
    map of each distinct view is drawn once; the frames that show it differ only
    by the time in their title, which is drawn over a copy of that map (matplotlib's
    blitting), so a frame costs a title, not a map.
    """
    views = tour_views(problem, tours, cycle, times) if views is None else views
    drawn: tuple[TourView, FigureCanvasAgg, object, object] | None = None
    for t, view in zip(times, views):
        if drawn is None or drawn[0] is not view:
            canvas, title = _tour_map(problem, tours, view)
            title.set_visible(False)
            canvas.draw()
            drawn = (view, canvas, title, canvas.copy_from_bbox(canvas.figure.bbox))
        _, canvas, title, background = drawn
        canvas.restore_region(background)
        title.set_text(f"{problem.scene.name}: t = {t:.1f} s of the {cycle:g} s cycle\n{_where(tours, view)}")
        title.set_visible(True)
        canvas.figure.draw_artist(title)
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


def tour_frame(problem: Problem, tours: Sequence[Tour], cycle: float, t: float) -> np.ndarray:
    """(h, w, 3) uint8: the frame of a tour GIF at ``t`` seconds into the cycle (:func:`tour_frames`)."""
    return next(tour_frames(problem, tours, cycle, [t]))


def _where(tours: Sequence[Tour], view: TourView) -> str:
    """The second line of a frame's title: each camera's stop, or with many cameras how many move."""
    if len(tours) <= TOUR_NAMED_CAMERAS:
        return ", ".join(f"{tour.camera.name} " + ("moving" if j is None else f"stop {j + 1}/{len(tour.stops)}")
                         for tour, j in zip(tours, view.stops))
    moving = sum(j is None for j in view.stops)
    return f"{len(tours) - moving} cameras at a stop, {moving} moving"


def _tour_map(problem: Problem, tours: Sequence[Tour], view: TourView):
    """The canvas of one view's figure and its (empty) title text: :func:`ptz3d.viz.plot_coverage` of the cameras at
    their stops, and a hollow marker for each camera on the move.

    The layout is fixed (no layout engine): every map of a GIF has the same
    frame, and a title changed after the first draw stays where it was.
    """
    from matplotlib.lines import Line2D

    held = [c for c in view.cameras if c is not None]
    moving = [tour.camera for tour, c in zip(tours, view.cameras) if c is None]
    fig = Figure(figsize=(8.6, 6.4), dpi=80)
    ax = fig.add_axes((0.08, 0.08, 0.56, 0.82))
    plot_coverage(ax, problem.scene.with_cameras(held), problem.grid, view.coverage, rho_min=problem.rho_min)
    if moving:
        xy = np.array([c.position[:2] for c in moving])
        ax.plot(xy[:, 0], xy[:, 1], "^", ms=7, mfc="none", mec="#6a1b9a", mew=1.2, ls="none")
        for cam in moving:
            ax.annotate(f"{cam.name} (moving)", cam.position[:2], xytext=(4, 4), textcoords="offset points",
                        fontsize=7, color="#4a148c", bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
    # plot_coverage's legend, and the hollow marker of a camera on the move.
    legend = ax.get_legend()
    label = "camera moving (sees nothing)"
    handles = list(legend.legend_handles) + [Line2D([], [], marker="^", ls="none", mfc="none", mec="#6a1b9a", mew=1.2)]
    labels = [text.get_text() for text in legend.get_texts()] + [label]
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
              title=legend.get_title().get_text(), title_fontsize=8, alignment="left")
    # A text above the map, not the axes' title: matplotlib places a title at each full draw, this stays put.
    title = ax.text(0.5, 1.015, "", transform=ax.transAxes, ha="center", va="bottom", fontsize=10)
    return FigureCanvasAgg(fig), title


def write_tour_animation(problem: Problem, tours: Sequence[Tour], cycle: float, path: str | Path,
                         max_frames: int = TOUR_MAX_FRAMES, seconds_per_frame: float = SECONDS_PER_FRAME,
                         progress: Callable[[int, int], None] | None = None) -> Path:
    """Write one cycle of ``tours`` as an animated GIF (module header): :func:`tour_frames` at
    :func:`tour_frame_times`. ``problem`` holds the site (its cameras are not used); ``tours`` need at least one."""
    if not tours:
        raise ValueError("tours: there are none to animate")
    times = tour_frame_times(cycle, max_frames)
    frames = []
    for n, image in enumerate(tour_frames(problem, tours, cycle, times)):
        frames.append(Image.fromarray(image))
        if progress is not None:
            progress(n + 1, len(times))
    return _write_gif(frames, path, seconds_per_frame)
