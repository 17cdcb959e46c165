"""Figures of the scene-coverage experiments (2026 paper Figures 4-6, C1, and a convergence plot).

Pure drawing on rows (the dicts of ``runs.csv``) and curves; every function
returns a :class:`matplotlib.figure.Figure` made without pyplot. The runner,
:mod:`ptz3d.experiments.scene_coverage`, decides what to draw and where.
Fractions arrive in [0, 1] and are shown in per cent.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, Mapping, Sequence

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _colours(methods: Sequence[str]) -> dict[str, Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return {m: cmap(i % 10) for i, m in enumerate(methods)}


def metric_bars_figure(rows: Sequence[Mapping[str, Any]], kind: str, methods: Sequence[str],
                       metric: Literal["coverage", "overlap"]) -> "Figure":
    """Per-scene grouped bars of ``metric`` (%) per method for one kind (2026 Figures 4-5 a, b)."""
    from matplotlib.figure import Figure

    seeds = sorted({int(r["seed"]) for r in rows if r["kind"] == kind})
    value = {(int(r["seed"]), r["method"]): r[metric] for r in rows if r["kind"] == kind}
    x = np.arange(len(seeds))
    width = 0.8 / len(methods)
    colours = _colours(methods)
    fig = Figure(figsize=(max(6.0, 0.25 * len(seeds) * len(methods) + 2.5), 3.8), layout="constrained")
    ax = fig.subplots()
    for k, m in enumerate(methods):
        y = [100 * value.get((s, m), np.nan) for s in seeds]
        ax.bar(x + (k - (len(methods) - 1) / 2) * width, y, width, label=m, color=colours[m])
    ax.set_xticks(x, [str(s) for s in seeds])
    ax.set_xlabel("scene (seed)")
    ax.set_ylabel(f"{metric} ratio (%)")
    ax.set_ylim(0, 100)
    ax.set_title(f"{kind}: {metric} ratio per scene")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return fig


def scene_maps_figure(kind: str, problems: Sequence[tuple[int, str, Problem]], methods: Sequence[str],
                      cameras: Mapping[tuple[int, str], Sequence[PTZCamera]], judged_by: str) -> "Figure":
    """Top-down coverage maps: one row per (seed, label, problem), one column per method (2026 Figures 4c, 5c, 6)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from ptz3d.viz import COVERAGE_CLASSES, COVERAGE_COLOURS, plot_coverage

    fig = Figure(figsize=(3.1 * len(methods) + 1.2, 3.3 * len(problems) + 0.4), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(problems), len(methods), squeeze=False))
    for r, (seed, label, problem) in enumerate(problems):
        for c, m in enumerate(methods):
            ax = axes[r, c]
            cams = tuple(cameras[seed, m])
            cov = problem.coverage(cams)
            plot_coverage(ax, problem.scene.with_cameras(cams), problem.grid, cov, problem.rho_min)
            ax.get_legend().remove()
            n = max(len(cov.counts), 1)
            ax.set_title(f"{m}: cov {100 * np.count_nonzero(cov.counts) / n:.1f} %, "
                         f"ovl {100 * np.count_nonzero(cov.counts > 1) / n:.1f} %", fontsize=8)
            ax.tick_params(labelsize=7)
            if c:
                ax.set_ylabel("")
            else:
                ax.set_ylabel(f"seed {seed} ({label} for {judged_by})\ny (m, north)", fontsize=8)
            if r < len(problems) - 1:
                ax.set_xlabel("")
    handles = [Patch(fc=COVERAGE_COLOURS[i], ec="none", label=COVERAGE_CLASSES[i]) for i in range(4)]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    fig.suptitle(f"{kind}: representative scenes")
    return fig


def convergence_figure(curves: Mapping[tuple[str, str], np.ndarray], kinds: Sequence[str], methods: Sequence[str]) -> "Figure":
    """Mean coverage (%) against iteration per method, one panel per kind."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    colours = _colours(methods)
    fig = Figure(figsize=(4.2 * len(kinds) + 1.6, 3.6), layout="constrained")
    axes = fig.subplots(1, len(kinds), squeeze=False, sharey=True)[0]
    for ax, kind in zip(axes, kinds):
        for m in methods:
            if (kind, m) in curves:
                y = 100 * curves[kind, m]
                ax.plot(np.arange(len(y)), y, label=m, color=colours[m], marker="o" if len(y) == 1 else None, lw=1.4)
        ax.set_title(kind)
        ax.set_xlabel("iteration")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean coverage ratio (%)")
    axes[-1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return fig


def alpha_sweep_figure(table: Sequence[Mapping[str, Any]], kinds: Sequence[str], values: Sequence[float],
                       method: str = "pq-vpf") -> "Figure":
    """Heatmaps of mean coverage and overlap (%) over alpha_g (rows) x alpha_q (columns), one row of panels per kind.

    The orange box marks the setting with the largest coverage - overlap (2026 Figure C1).
    """
    from matplotlib import patheffects
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(9.0, 3.6 * len(kinds) + 0.4), layout="constrained")
    axes = fig.subplots(len(kinds), 2, squeeze=False)
    n = len(values)
    for r, kind in enumerate(kinds):
        cell = {(t["alpha_g"], t["alpha_q"]): t for t in table if t["kind"] == kind}
        grids = {key: np.array([[cell[g, q][key] for q in values] for g in values]) for key in ("coverage", "overlap")}
        bi, bj = np.unravel_index(np.argmax(grids["coverage"] - grids["overlap"]), (n, n))
        for c, key in enumerate(("coverage", "overlap")):
            ax = axes[r, c]
            im = ax.imshow(100 * grids[key], origin="lower", cmap="viridis" if key == "coverage" else "magma_r")
            for i in range(n):
                for j in range(n):
                    ax.text(j, i, f"{100 * grids[key][i, j]:.1f}", ha="center", va="center", fontsize=7, color="white",
                            path_effects=[patheffects.withStroke(linewidth=1.0, foreground="black")])
            ax.add_patch(Rectangle((bj - 0.5, bi - 0.5), 1, 1, fill=False, ec="#ff8f00", lw=2.5))
            labels = [f"{v:g}" for v in values]
            ax.set_xticks(range(n), labels)
            ax.set_yticks(range(n), labels)
            ax.set_xlabel(r"$\alpha_q$")
            ax.set_ylabel(r"$\alpha_g$")
            ax.set_title(f"{kind}: mean {key} (%)", fontsize=10)
            fig.colorbar(im, ax=ax, shrink=0.85)
    fig.suptitle(f"{method}: influence of " + r"$\alpha_g$, $\alpha_q$" + " (orange: largest coverage - overlap)")
    return fig
