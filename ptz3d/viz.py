"""Matplotlib figures: top-down coverage maps, DORI and requirement layers, quality layers, a camera's frustum.

Every function draws on axes it is given, or returns a new
:class:`matplotlib.figure.Figure` made without pyplot, so nothing here picks a
GUI backend or opens a window; :func:`save_figure` writes atomically. World
frame as everywhere: x east (right on the map), y north (up), metres.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Rectangle
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ptz3d import defaults
from ptz3d.camera import PTZCamera, corner_rays, footprint_polygon
from ptz3d.coverage import Coverage
from ptz3d.dori import DORI_LEVELS, dori_coverage
from ptz3d.grid import GroundGrid
from ptz3d.metrics import Evaluation, coverage_rate, overlap_rate
from ptz3d.files.atomic import atomic_path
from ptz3d.quality import camera_quality, layout_quality, pq_potential, scene_quality, spm_potential, target_quality
from ptz3d.requirements import RequirementReport
from ptz3d.scene import Scene
from ptz3d.visibility import Visibility

# Cell classes of the coverage layer, and their colours.
COVERAGE_CLASSES = ("uncovered", "covered", "overlap", "building")
# Above this many cameras the overview marks them without their names, which would hide the map.
MAX_LABELLED_CAMERAS = 40
COVERAGE_COLOURS = ("#e9e9e9", "#4caf50", "#ff8f00", "#37474f")
# DORI layer: not covered, detect, observe, recognise, identify (light to dark), building.
DORI_COLOURS = ("#e9e9e9", "#fff176", "#81c784", "#26a69a", "#283593", "#37474f")
# Requirements layer: a zone's samples unmet, met (RGBA, translucent so that overlapping zones read);
# the ground outside every zone, buildings; and the zones' outlines in turn (none red or green).
REQUIREMENT_COLOURS = ((0.83, 0.18, 0.18, 0.5), (0.18, 0.56, 0.20, 0.5))
REQUIREMENT_GROUND = ("#f4f4f4", "#37474f")
ZONE_COLOURS = ("#1565c0", "#6a1b9a", "#ef6c00", "#00838f", "#ad1457", "#212121", "#5d4037", "#827717")


def _extent(grid: GroundGrid) -> tuple[float, float, float, float]:
    h = grid.interval
    return (grid.xs[0] - h / 2, grid.xs[-1] + h / 2, grid.ys[0] - h / 2, grid.ys[-1] + h / 2)


def draw_scene_outline(ax: Axes, scene: Scene, cameras: bool = True, names: bool = False) -> None:
    """ROI border, building outlines, target circles, pedestrians and camera positions.

    With ``names``, each camera's name stands next to its marker (up to
    :data:`MAX_LABELLED_CAMERAS` cameras, beyond which names would hide the map).
    """
    ax.add_patch(Rectangle((0, 0), scene.size[0], scene.size[1], fill=False, lw=1.2, ec="black"))
    for b in scene.buildings:
        ax.add_patch(Rectangle(b.corner, b.size[0], b.size[1], fill=False, lw=0.8, ec="black"))
    for t in scene.targets:
        ax.add_patch(Circle(t.position, t.radius, fill=False, lw=1.5, ec="#d32f2f", ls="--"))
    if scene.pedestrians:
        p = np.array([q.position for q in scene.pedestrians])
        ax.plot(p[:, 0], p[:, 1], "o", ms=4, mfc="#1565c0", mec="white", mew=0.6, ls="none")
    if cameras and scene.cameras:
        c = np.array([cam.position for cam in scene.cameras])
        ax.plot(c[:, 0], c[:, 1], "^", ms=6, mfc="#6a1b9a", mec="white", mew=0.6, ls="none")
        if names and len(scene.cameras) <= MAX_LABELLED_CAMERAS:
            for cam in scene.cameras:
                ax.annotate(cam.name, cam.position[:2], xytext=(4, 4), textcoords="offset points", fontsize=7,
                            color="#4a148c", bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
    ax.set_xlim(-0.02 * scene.size[0], 1.02 * scene.size[0])
    ax.set_ylim(-0.02 * scene.size[1], 1.02 * scene.size[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")


def coverage_numbers(cov: Coverage, evaluation: Evaluation | None = None) -> str:
    """The coverage and overlap line of a map, as ``ptz3d solve`` and ``evaluate`` print them.

    ``evaluation`` is the one the command computed (its rho is added); without
    it, coverage and overlap come from ``cov`` by the same formulas
    (:func:`ptz3d.metrics.coverage_rate`, :func:`~ptz3d.metrics.overlap_rate`).
    """
    if evaluation is not None:
        return f"coverage {100 * evaluation.coverage:.2f} %, overlap {100 * evaluation.overlap:.2f} %, rho {evaluation.rho:.4f}"
    return f"coverage {100 * coverage_rate(cov):.2f} %, overlap {100 * overlap_rate(cov):.2f} %"


def plot_coverage(ax: Axes, scene: Scene, grid: GroundGrid, cov: Coverage, rho_min: float = defaults.RHO_MIN,
                  evaluation: Evaluation | None = None, numbers: bool = True) -> None:
    """Top-down coverage map: each cell uncovered, covered once, overlapped, or building; footprints outlined.

    Cameras carry their names. With ``numbers``, the legend's title is
    :func:`coverage_numbers` (coverage counts every sample seen at least once,
    overlap those seen twice or more); a figure with several maps leaves them
    to each map's title.
    """
    classes = np.full(grid.shape, 3, dtype=int)
    classes[grid.ground] = np.where(cov.counts > 1, 2, np.where(cov.counts > 0, 1, 0))
    ax.imshow(classes, origin="lower", extent=_extent(grid), cmap=ListedColormap(COVERAGE_COLOURS),
              vmin=-0.5, vmax=3.5, interpolation="nearest")
    _draw_footprints(ax, scene, rho_min)
    draw_scene_outline(ax, scene, names=True)
    labels = ("uncovered", "covered by one camera", "covered by two or more (overlap)")
    handles = [Patch(fc=COVERAGE_COLOURS[i], ec="none", label=labels[i]) for i in range(3)]
    handles.append(Patch(fc=COVERAGE_COLOURS[3], ec="none", label="building"))
    handles += _outline_handles(scene)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
              title=coverage_numbers(cov, evaluation).replace(", ", "\n") if numbers else None, title_fontsize=8,
              alignment="left")


def _draw_footprints(ax: Axes, scene: Scene, rho_min: float = defaults.RHO_MIN) -> None:
    """Each camera's ground footprint at ``rho_min`` and the line from it to its aim point."""
    for cam in scene.cameras:
        poly = footprint_polygon(cam, rho_min)
        if not poly.is_empty:
            x, y = poly.exterior.xy
            ax.plot(x, y, lw=0.7, color="#1b1b1b", alpha=0.8)
        aim = cam.aim_point()
        if aim is not None:
            ax.plot([cam.position[0], aim[0]], [cam.position[1], aim[1]], lw=0.6, color="#6a1b9a", alpha=0.7)


def _outline_handles(scene: Scene) -> list:
    """Legend entries of :func:`_draw_footprints` and :func:`draw_scene_outline`."""
    handles = [Line2D([], [], color="#1b1b1b", lw=0.7, label="footprint"),
               Line2D([], [], marker="^", ls="none", mfc="#6a1b9a", mec="white", label="camera")]
    if scene.targets:
        handles.append(Patch(fc="none", ec="#d32f2f", ls="--", label="target"))
    if scene.pedestrians:
        handles.append(Line2D([], [], marker="o", ls="none", mfc="#1565c0", mec="white", label="pedestrian"))
    return handles


def plot_dori(ax: Axes, scene: Scene, grid: GroundGrid, levels: np.ndarray) -> None:
    """Top-down DORI map: each ground cell coloured by the best EN 62676-4 level a camera gives it.

    ``levels`` : (N,) int, per ground sample, as :func:`ptz3d.dori.dori_levels`
    returns (0 not covered ... 4 identify). The legend's title gives the share
    of ground at each level or better (:func:`ptz3d.dori.dori_coverage`);
    footprints are outlined at the detection density.
    """
    classes = np.full(grid.shape, len(DORI_COLOURS) - 1, dtype=int)
    classes[grid.ground] = np.asarray(levels)
    ax.imshow(classes, origin="lower", extent=_extent(grid), cmap=ListedColormap(DORI_COLOURS),
              vmin=-0.5, vmax=len(DORI_COLOURS) - 0.5, interpolation="nearest")
    _draw_footprints(ax, scene, DORI_LEVELS["detect"])
    draw_scene_outline(ax, scene, names=True)
    labels = ["not covered"] + [f"{name} (>= {rho:g} px/m)" for name, rho in DORI_LEVELS.items()] + ["building"]
    handles = [Patch(fc=colour, ec="none", label=label) for colour, label in zip(DORI_COLOURS, labels)]
    handles += _outline_handles(scene)
    shares = "\n".join(f"{name} or better {100 * v:.2f} %" for name, v in dori_coverage(levels).items())
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
              title=shares, title_fontsize=8, alignment="left")


def dori_figure(scene: Scene, grid: GroundGrid, levels: np.ndarray, title: str | None = None) -> Figure:
    """One DORI map (``ptz3d plot --layer dori``): :func:`plot_dori` on a figure of its own."""
    fig = Figure(figsize=(8.6, 6.4), layout="constrained")
    ax = fig.subplots()
    plot_dori(ax, scene, grid, levels)
    ax.set_title(title or f"{scene.name}: DORI levels (EN 62676-4)")
    return fig


def requirement_cells(grid: GroundGrid, samples: Sequence[np.ndarray], met: Sequence[np.ndarray]) -> np.ndarray:
    """(R, ny, nx) int8 per requirement and cell: 1 met, 0 unmet, -1 outside its area or off the ground.

    samples : sequence of (n_r,) int
        Each requirement's sample numbers (``RequirementSet.samples``; empty for a pedestrian requirement).
    met : sequence of (n_r,) bool
        Which of them are met (``Problem.requirement_met``); a pedestrian
        requirement's, per pedestrian, is not a cell's and is left out.
    """
    out = np.full((len(samples), *grid.shape), -1, dtype=np.int8)
    for r, (s, m) in enumerate(zip(samples, met)):
        values = np.full(grid.n_samples, -1, dtype=np.int8)
        values[np.asarray(s, dtype=np.int64)] = np.asarray(m, dtype=bool)[:len(s)]
        out[r][grid.ground] = values
    return out


def requirement_label(row: dict) -> str:
    """A requirement's legend entry (a row of ``RequirementReport.rows``): name, met mark, level, share, min share."""
    level = f"{row['level']} " if row["level"] else ""
    area = "pedestrians" if row["area"] == "pedestrians" else "samples"
    return (f"{row['name']} {'✓' if row['met'] else '✗'}  {level}{row['px_per_m']:g} px/m, weight {row['weight']:g}\n"
            f"share {100 * row['share']:.1f} % of {row['samples']} {area} (min {100 * row['min_share']:.0f} %)")


def plot_requirements(ax: Axes, scene: Scene, grid: GroundGrid, report: RequirementReport,
                      samples: Sequence[np.ndarray], met: Sequence[np.ndarray]) -> None:
    """Top-down requirements map: each zone outlined, its samples met or unmet, its pedestrians marked.

    report : RequirementReport
        The requirements and their shares (``Problem.requirement_score``); the
        legend lists each with its level, px/m, share, min share and whether it is met.
    samples : sequence of (n_r,) int
        Each requirement's sample numbers (``RequirementSet.samples``).
    met : sequence of (n_r,) bool
        Per requirement, which of its samples are met, or for a pedestrian
        requirement which pedestrians (scene order), as ``Problem.requirement_met``.

    Each zone's met samples are tinted green and the unmet red, translucent, so
    that where zones overlap both read (one image per zone, its ``gid``
    ``"requirement:NAME"``, its cells :func:`requirement_cells`); a polygon is
    outlined in its zone's colour, a requirement over the whole ROI by the ROI
    border. A pedestrian requirement rings each pedestrian in its colour, filled
    green (met, ``gid`` ``"pedestrians-met:NAME"``) or red (``"pedestrians-unmet:NAME"``).
    Cameras are marked with their names and a line to their aim point.
    """
    base = np.where(grid.ground, 0, 1)
    ax.imshow(base, origin="lower", extent=_extent(grid), cmap=ListedColormap(REQUIREMENT_GROUND),
              vmin=-0.5, vmax=1.5, interpolation="nearest")
    if len(report.requirements) > defaults.MAX_NAMED_ZONES:
        _plot_many_requirements(ax, scene, grid, report, samples, met)
        return
    cells = requirement_cells(grid, samples, met)
    palette = np.array(REQUIREMENT_COLOURS)
    for req, layer in zip(report.requirements, cells):
        if (layer >= 0).any():
            ax.imshow(np.where((layer >= 0)[..., None], palette[np.maximum(layer, 0)], 0.0), origin="lower",
                      extent=_extent(grid), interpolation="nearest", gid=f"requirement:{req.name}")
    for cam in scene.cameras:  # where each points (footprints, at one density of several, would hide the zones)
        aim = cam.aim_point()
        if aim is not None:
            ax.plot([cam.position[0], aim[0]], [cam.position[1], aim[1]], lw=0.8, color="#6a1b9a", alpha=0.8)
    draw_scene_outline(ax, scene, names=True)
    rows = report.rows()
    handles = [Patch(fc=REQUIREMENT_COLOURS[1], ec="none", label="sample met"),
               Patch(fc=REQUIREMENT_COLOURS[0], ec="none", label="sample not met"),
               Patch(fc=REQUIREMENT_GROUND[1], ec="none", label="building")]
    peds = np.array([p.position for p in scene.pedestrians], dtype=float).reshape(-1, 2)
    n_ped = 0
    for r, (req, row) in enumerate(zip(report.requirements, rows)):
        colour = ZONE_COLOURS[r % len(ZONE_COLOURS)]
        if req.area == "pedestrians":
            ok = np.asarray(met[r], dtype=bool)
            size = max(13.0 - 3.0 * n_ped, 6.0)  # several pedestrian requirements: rings inside rings
            n_ped += 1
            for mask, face, what in ((ok, REQUIREMENT_COLOURS[1], "met"), (~ok, REQUIREMENT_COLOURS[0], "unmet")):
                ax.plot(peds[mask, 0], peds[mask, 1], "o", ms=size, mfc=face[:3], mec=colour, mew=1.8, ls="none",
                        gid=f"pedestrians-{what}:{req.name}")
            if n_ped == 1 and len(peds) <= MAX_LABELLED_CAMERAS:  # names once, beside the outer ring
                for p in scene.pedestrians:
                    ax.annotate(p.name, p.position, xytext=(7, -9), textcoords="offset points", fontsize=7,
                                color="#0d47a1", bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
            handles.append(Line2D([], [], marker="o", ms=8, ls="none", mfc="none", mec=colour, mew=1.8,
                                  label=requirement_label(row)))
            continue
        if req.area == "polygon":  # named just above its top-left corner, so that a small zone stays in sight
            xy = np.asarray(req.polygon, dtype=float)
            ax.add_patch(Polygon(xy, closed=True, fill=False, lw=1.8, ec=colour))
            corner, offset, va = (xy[:, 0].min(), xy[:, 1].max()), (1, 2), "bottom"
        else:  # the whole ROI: its border, named inside it
            ax.add_patch(Rectangle((0, 0), scene.size[0], scene.size[1], fill=False, lw=2.4, ec=colour))
            corner, offset, va = (0.0, scene.size[1]), (3, -3), "top"
        ax.annotate(req.name, corner, xytext=offset, textcoords="offset points", ha="left", va=va, fontsize=7,
                    color=colour, bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))
        handles.append(Line2D([], [], color=colour, lw=1.8, label=requirement_label(row)))
    if n_ped:
        handles += [Line2D([], [], marker="o", ls="none", mfc=REQUIREMENT_COLOURS[1][:3], mec="#444444",
                           label="pedestrian met"),
                    Line2D([], [], marker="o", ls="none", mfc=REQUIREMENT_COLOURS[0][:3], mec="#444444",
                           label="pedestrian not met")]
    elif scene.pedestrians:  # no requirement for them: the plain marks of draw_scene_outline
        handles.append(Line2D([], [], marker="o", ls="none", mfc="#1565c0", mec="white", label="pedestrian"))
    if scene.targets:
        handles.append(Patch(fc="none", ec="#d32f2f", ls="--", label="target"))
    handles += [Line2D([], [], marker="^", ls="none", mfc="#6a1b9a", mec="white", label="camera"),
                Line2D([], [], color="#6a1b9a", lw=0.8, label="to its aim point")]
    what = ("implicit: detect over the ROI,\nweighted as rho" if report.implicit
            else f"{sum(report.met)} of {len(rows)} met")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7.5, frameon=False,
              title=f"requirement score {report.score:.4f}\n{what}", title_fontsize=8.5, alignment="left",
              labelspacing=0.9)


def _plot_many_requirements(ax: Axes, scene: Scene, grid: GroundGrid, report: RequirementReport,
                            samples: Sequence[np.ndarray], met: Sequence[np.ndarray]) -> None:
    """:func:`plot_requirements` past :data:`~ptz3d.defaults.MAX_NAMED_ZONES` requirements (a city's crossings and footways).

    One image of every zone's cells (a cell is met when every zone it lies in meets it), every polygon
    outlined in one colour, and a legend that counts them: a translucent image and a legend entry per zone
    would take gigabytes and a page of legend. The report's table names each.
    """
    values = np.full(grid.n_samples, -1, dtype=np.int8)
    for req, s, m in zip(report.requirements, samples, met):
        if req.area == "pedestrians" or not len(s):
            continue
        s = np.asarray(s, dtype=np.int64)
        new = np.asarray(m, dtype=np.int8)[:len(s)]
        values[s] = np.where(values[s] < 0, new, np.minimum(values[s], new))
    cells = grid.to_raster(values, -1).astype(np.int8)
    palette = np.array(REQUIREMENT_COLOURS)
    ax.imshow(np.where((cells >= 0)[..., None], palette[np.maximum(cells, 0)], 0.0), origin="lower",
              extent=_extent(grid), interpolation="nearest", gid="requirements")
    polygons = [np.asarray(r.polygon, dtype=float) for r in report.requirements if r.area == "polygon"]
    ax.add_collection(PolyCollection(polygons, facecolors="none", edgecolors=ZONE_COLOURS[0], linewidths=0.6))
    for cam in scene.cameras:
        aim = cam.aim_point()
        if aim is not None:
            ax.plot([cam.position[0], aim[0]], [cam.position[1], aim[1]], lw=0.8, color="#6a1b9a", alpha=0.8)
    draw_scene_outline(ax, scene, names=len(scene.cameras) <= MAX_LABELLED_CAMERAS)
    handles = [Patch(fc=REQUIREMENT_COLOURS[1], ec="none", label="sample met (in every zone it lies in)"),
               Patch(fc=REQUIREMENT_COLOURS[0], ec="none", label="sample not met"),
               Patch(fc=REQUIREMENT_GROUND[1], ec="none", label="building"),
               Line2D([], [], color=ZONE_COLOURS[0], lw=0.8, label=f"{len(polygons)} zones (the report's table names each)"),
               Line2D([], [], marker="^", ls="none", mfc="#6a1b9a", mec="white", label="camera"),
               Line2D([], [], color="#6a1b9a", lw=0.8, label="to its aim point")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7.5, frameon=False,
              title=f"requirement score {report.score:.4f}\n{sum(report.met)} of {len(report.requirements)} met",
              title_fontsize=8.5, alignment="left", labelspacing=0.9)


def requirements_figure(scene: Scene, grid: GroundGrid, report: RequirementReport, samples: Sequence[np.ndarray],
                        met: Sequence[np.ndarray], title: str | None = None) -> Figure:
    """One requirements map (``ptz3d plot --layer requirements``): :func:`plot_requirements` on a figure of its own."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(10.4, 6.6))
    ax = fig.subplots()
    plot_requirements(ax, scene, grid, report, samples, met)
    ax.set_title(title or f"{scene.name}: operational requirements (EN 62676-4)")
    # The legend's width is known once drawn: keep that much room on the right (the constrained
    # layout leaves a wide ROI's equal-aspect map no room for it), and room for the axis labels on the left.
    FigureCanvasAgg(fig).draw()
    legend = ax.get_legend().get_window_extent().width / fig.dpi
    width = fig.get_figwidth()
    fig.subplots_adjust(left=0.8 / width, right=1.0 - (legend + 0.3) / width, bottom=0.08, top=0.93)
    return fig


def overview_figure(scene: Scene, image: np.ndarray, extent: tuple[float, float, float, float],
                    cameras: list[PTZCamera] | None = None, grid: GroundGrid | None = None,
                    cov: Coverage | None = None, rho_min: float = defaults.RHO_MIN,
                    title: str | None = None) -> Figure:
    """A top-down render of the scene (``image`` over ``extent``, north up) with the cameras drawn on it.

    Each camera gets its position, name, aim line and footprint polygon (the
    image's ground trace within range, before occlusion). With ``grid`` and
    ``cov``, the cells actually covered (line of sight included) are tinted:
    green once, orange by two or more cameras.
    """
    cameras = list(scene.cameras) if cameras is None else cameras
    fig = Figure(figsize=(9.6, 7.0 * (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9)), layout="constrained")
    ax = fig.subplots()
    ax.imshow(image, extent=extent, origin="upper", interpolation="bilinear")
    handles = []
    if grid is not None and cov is not None:
        tint = np.zeros((*grid.shape, 4))
        counts = np.zeros(grid.shape, dtype=int)
        counts[grid.ground] = cov.counts
        tint[counts == 1] = (0.18, 0.62, 0.25, 0.45)
        tint[counts > 1] = (0.96, 0.49, 0.0, 0.55)
        ax.imshow(tint, origin="lower", extent=_extent(grid), interpolation="nearest")
        handles += [Patch(fc=(0.18, 0.62, 0.25, 0.45), label="covered once"),
                    Patch(fc=(0.96, 0.49, 0.0, 0.55), label="covered twice or more")]
    for i, cam in enumerate(cameras):
        colour = f"C{i % 10}"
        poly = footprint_polygon(cam, rho_min)
        if not poly.is_empty:
            x, y = poly.exterior.xy
            ax.plot(x, y, color=colour, lw=1.1)
        aim = cam.aim_point()
        if aim is not None:
            ax.plot([cam.position[0], aim[0]], [cam.position[1], aim[1]], color=colour, lw=1.0, ls="--")
        ax.plot(*cam.position[:2], "^", ms=8 if len(cameras) <= MAX_LABELLED_CAMERAS else 4, mfc=colour,
                mec="white", mew=0.8)
        if len(cameras) <= MAX_LABELLED_CAMERAS:
            ax.annotate(cam.name, cam.position[:2], xytext=(5, 5), textcoords="offset points", fontsize=9,
                        color="white", bbox=dict(boxstyle="round,pad=0.15", fc=colour, ec="none", alpha=0.85))
    handles += [Line2D([], [], color="#444444", lw=1.1, label="footprint, before occlusion"),
                Line2D([], [], color="#444444", lw=1.0, ls="--", label="to the aim point")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(title or f"{scene.name}: cameras over a top-down render")
    return fig


def coverage_figure(scene: Scene, grid: GroundGrid, cov: Coverage, title: str | None = None,
                    evaluation: Evaluation | None = None) -> Figure:
    """One coverage map (``map.png``); ``evaluation``, the command's own, gives the legend's numbers."""
    fig = Figure(figsize=(8.6, 6.4), layout="constrained")
    ax = fig.subplots()
    plot_coverage(ax, scene, grid, cov, evaluation=evaluation)
    ax.set_title(title or scene.name)
    return fig


def comparison_figure(scene: Scene, grid: GroundGrid, panels: list[tuple]) -> Figure:
    """Coverage maps of several methods on one scene, side by side (one panel per method).

    panels : list of (title, coverage, cameras) or (title, coverage, cameras, evaluation)
        Each panel's title carries its own numbers (:func:`coverage_numbers`,
        from its evaluation when given); the one legend carries none.
    """
    cols = min(len(panels), 3)
    rows = -(-len(panels) // cols)
    fig = Figure(figsize=(5.2 * cols + 2.2, 5.0 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax, (title, cov, cams, *ev) in zip(axes, panels):
        evaluation = ev[0] if ev else None
        plot_coverage(ax, scene.with_cameras(cams), grid, cov, evaluation=evaluation, numbers=False)
        ax.set_title(f"{title}\n{coverage_numbers(cov, evaluation)}", fontsize=10)
        if ax is not axes[min(cols, len(panels)) - 1]:
            ax.get_legend().remove()
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    return fig


def _raster_panel(fig: Figure, ax: Axes, scene: Scene, grid: GroundGrid, raster: np.ndarray, title: str, cmap: str = "viridis") -> None:
    im = ax.imshow(raster, origin="lower", extent=_extent(grid), cmap=cmap, interpolation="nearest")
    draw_scene_outline(ax, scene)
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, shrink=0.8)


def camera_quality_raster(scene: Scene, grid: GroundGrid, cov: Coverage) -> np.ndarray:
    """(ny, nx) best Q_c over the cameras that cover each sample (NaN where uncovered or building)."""
    best = np.zeros(grid.n_samples)
    for cam, idx in zip(scene.cameras, cov.indices):
        best[idx] = np.maximum(best[idx], camera_quality(grid.points[idx], cam).total)
    best[~cov.covered] = np.nan
    return grid.to_raster(best)


def quality_figure(scene: Scene, grid: GroundGrid, cov: Coverage) -> Figure:
    """The 2026 paper's Figures B1-B2 for this scene: Q_sb, Q_st, Q_s, and the best Q_c of the network."""
    fig = Figure(figsize=(11, 9.5), layout="constrained")
    axes = fig.subplots(2, 2)
    _raster_panel(fig, axes[0, 0], scene, grid, layout_quality(grid), "scene layout quality $Q_{sb}$ (eq. 8)")
    _raster_panel(fig, axes[0, 1], scene, grid, target_quality(grid, scene.targets), "important-target quality $Q_{st}$ (eq. 11)")
    _raster_panel(fig, axes[1, 0], scene, grid, scene_quality(grid, scene.targets), "scene quality $Q_s$ (eq. 12)")
    _raster_panel(fig, axes[1, 1], scene, grid, camera_quality_raster(scene, grid, cov), "best camera quality $Q_c$ (eq. 17)")
    fig.suptitle(f"{scene.name}: perception quality")
    return fig


def potential_figure(scene: Scene, grid: GroundGrid, visibility: Visibility, camera: PTZCamera) -> Figure:
    """One camera's scene potential map, as ICME 2022 eq. 2 and as 2026 eq. 24, side by side."""
    domain = visibility.domain(camera).raster(grid)
    fig = Figure(figsize=(13, 5.4), layout="constrained")
    axes = fig.subplots(1, 2)
    _raster_panel(fig, axes[0], scene, grid, spm_potential(grid, camera.center, domain), f"SPM potential (ICME eq. 2), {camera.name}", "viridis_r")
    _raster_panel(fig, axes[1], scene, grid, pq_potential(grid, scene_quality(grid, scene.targets), camera.center, domain), f"PQ potential (2026 eq. 24), {camera.name}")
    for ax in axes:
        ax.plot(*camera.position[:2], "*", ms=14, mfc="white", mec="black")
    return fig


def plot_camera_frustum(ax, cam: PTZCamera, rho_min: float = defaults.RHO_MIN) -> None:
    """3D sketch of a camera: its centre, axes, frustum to the ground, and ground footprint.

    ``ax`` is a matplotlib 3D axes (``projection="3d"``).
    """
    c = cam.center
    rays = corner_rays(cam)
    poly = footprint_polygon(cam, rho_min)
    # Frustum edges, drawn down to the ground plane.
    for ray in rays:
        t = c[2] / -ray[2] if ray[2] < 0 else cam.range(rho_min) / np.linalg.norm(ray)
        end = c + ray * t
        ax.plot(*zip(c, end), color="#6a1b9a", lw=0.8)
    if not poly.is_empty:
        xy = np.asarray(poly.exterior.coords)
        ax.add_collection3d(Poly3DCollection([np.column_stack([xy, np.zeros(len(xy))])], facecolor="#4caf50", alpha=0.45, edgecolor="#1b5e20"))
    r = cam.rotation
    scale = 0.35 * c[2]
    for k, (label, colour) in enumerate((("x right", "#d32f2f"), ("y down", "#388e3c"), ("z forward", "#1565c0"))):
        ax.quiver(*c, *(r[:, k] * scale), color=colour, lw=1.5, arrow_length_ratio=0.15)
        ax.text(*(c + r[:, k] * scale * 1.15), label, color=colour, fontsize=8)
    aim = cam.aim_point()
    if aim is not None:
        ax.plot(*zip(c, aim), color="#1565c0", lw=0.8, ls="--")
        ax.scatter(*aim, color="#1565c0", s=12)
    ax.scatter(*c, color="black", s=20)
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_zlabel("z (m, up)")
    # Equal scale on all three axes, so that angles look like angles.
    pts = np.vstack([c[:2], np.asarray(poly.exterior.coords)]) if not poly.is_empty else c[None, :2]
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(0, c[2] * 1.2)
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], c[2] * 1.2))


def save_figure(fig: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Save a figure atomically, in the format its suffix names (PNG without one)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or "png")
    return path


# Plan figure: the chosen point, the knee, and the unused candidate mounts (grey, as the web tool shows them,
# filled and edged dark so that they read on the light uncovered ground, the green and the dark buildings alike).
PLAN_CHOSEN_COLOUR = "#c62828"
PLAN_KNEE_COLOUR = "#1565c0"
PLAN_UNUSED_COLOUR = "#9e9e9e"
PLAN_UNUSED_EDGE = "#424242"


def plot_plan_curve(ax: Axes, plan: dict) -> None:
    """The best requirement score against the number of cameras (or the cost, for a budget), knee and chosen point marked.

    ``plan`` is result.json's ``plan`` section (:func:`ptz3d.cli.plan.plan_section`'s keys).
    """
    by_cost = plan["goal"]["kind"] == "budget"
    key = "cost" if by_cost else "cameras"
    x = [p[key] for p in plan["curve"]]
    y = [100 * p["score"] for p in plan["curve"]]
    # A city's plan chooses on a coarser grid than the scene's (ptz3d.placement.coarse): its curve is
    # scored there, the chosen point on the scene's grid.
    stages = plan.get("stages", {})
    coarse = stages.get("interval", 0.0) != stages.get("scene_interval", stages.get("interval", 0.0))
    ax.plot(x, y, "-o", ms=3, color="#424242", lw=1.2, label="best score found at the pose grid"
            + (f", scored on the {stages['interval']:g} m grid the choice is made on" if coarse else ""))
    ax.axhline(100 * plan["ceiling"], color="#757575", ls=":", lw=1, label=f"ceiling of the candidates ({100 * plan['ceiling']:.1f} %)")
    knee = plan.get("knee")
    p = next((p for p in plan["curve"] if p["cameras"] == knee), None) if knee is not None else None
    if p is not None:
        ax.plot([p[key]], [100 * p["score"]], "s", ms=9, mfc="none", mec=PLAN_KNEE_COLOUR, mew=2,
                label=f"knee: {knee} cameras, {100 * p['score']:.1f} %")
    c = plan["chosen_point"]
    on_scene = f" on the {stages['scene_interval']:g} m grid" if coarse else ""
    ax.plot([c[key]], [100 * c["score"]], "*", ms=14, color=PLAN_CHOSEN_COLOUR,
            label=f"chosen, pointing refined{on_scene}: {c['cameras']} cameras, {100 * c['score']:.1f} %")
    goal = plan["goal"]
    if goal["kind"] == "score":
        ax.axhline(100 * goal["value"], color=PLAN_CHOSEN_COLOUR, ls="--", lw=0.8, label=f"goal {100 * goal['value']:g} %")
    elif goal["kind"] == "budget":
        ax.axvline(goal["value"], color=PLAN_CHOSEN_COLOUR, ls="--", lw=0.8, label=f"budget {goal['value']:g}")
    ax.set_xlabel("total cost" if by_cost else "cameras")
    if not by_cost:
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # whole cameras: no tick at 2.5
    ax.set_ylabel("requirement score, %")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")


def plot_plan_map(ax: Axes, scene: Scene, grid: GroundGrid, cov: Coverage, plan: dict) -> None:
    """The coverage map of the chosen cameras, with every unused candidate mount in grey."""
    plot_coverage(ax, scene, grid, cov, numbers=False)
    unused = np.array([m["position"][:2] for m in plan["unused"]], dtype=float).reshape(-1, 2)
    if len(unused):
        ax.plot(unused[:, 0], unused[:, 1], "o", ms=4.5, mfc=PLAN_UNUSED_COLOUR, mec=PLAN_UNUSED_EDGE, mew=0.6, zorder=4)
    legend = ax.get_legend()
    extra = [Line2D([], [], ls="none", marker="o", ms=4.5, mfc=PLAN_UNUSED_COLOUR, mec=PLAN_UNUSED_EDGE, mew=0.6,
                    label=f"unused candidate mounts ({len(unused)})")]
    if legend is not None:
        extra = list(legend.legend_handles) + extra
    ax.legend(handles=extra, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def plan_curve_figure(plan: dict, title: str | None = None) -> Figure:
    """The score curve of a plan alone (:func:`plot_plan_curve`), as the design report shows it."""
    fig = Figure(figsize=(7.0, 4.6), layout="constrained")
    ax = fig.subplots()
    plot_plan_curve(ax, plan)
    ax.set_title(title or f"best requirement score against {'cost' if plan['goal']['kind'] == 'budget' else 'cameras'}")
    return fig


def plan_figure(scene: Scene, grid: GroundGrid, cov: Coverage, plan: dict) -> Figure:
    """``plan.png``: the score curve beside the map of chosen (and unused) mounts."""
    fig = Figure(figsize=(14.0, 6.0), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=(1.0, 1.5))
    plot_plan_curve(left, plan)
    left.set_title(f"{scene.name}: best score against {'cost' if plan['goal']['kind'] == 'budget' else 'cameras'}")
    plot_plan_map(right, scene, grid, cov, plan)
    right.set_title(f"{plan['cameras']} cameras chosen of {plan['mounts']} mounts, score {100 * plan['score']:.1f} %")
    return fig
