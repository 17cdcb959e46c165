"""The ALUL paper's experiments (Veluchamy & Anderson, Tables I-IV, Figures 2-5): ``ptz3d experiment acquisition``.

On the bundled campus (``assets/campus/campus.toml``: 5 m cells, an ROI, five
cameras A-E that only pan), for the paper's camera sets:

* Table I: the static pans that maximise the total viewing area (TVA) and the
  ones that minimise Max-ALUL; each configuration's coverage of the visible
  cells and its Max-ALUL;
* Table II: targets acquired and tracked under each of those two static
  configurations;
* Tables III-IV: the same for Algorithm 1 (``hill-climb``) and for ``s-alul``
  with thresholds 5, 10 and 15, every run starting from the max-TVA pans;
* the correlation of Max-ALUL and of TVA with the time to acquire, over the
  static configurations, split at 75 % of the visible cells covered;
* Figures 2-5: Max-ALUL per step for hill-climb and S-ALUL = 5 on cameras
  A, C, D and A, B, C, D.

ALUL values and thresholds are in cells (the paper's 5 m cells), as the
paper's tables appear to be. Every run of a camera set uses the same seeded
target trajectories, so comparisons are paired.
"""

from __future__ import annotations

import csv
import io
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ptz3d.experiments.workers import quiet_worker, stop_workers
from ptz3d.files.atomic import atomic_write_text

CAMPUS = Path(__file__).resolve().parents[2] / "assets" / "campus" / "campus.toml"
TABLE_I_SETS = ("D", "A", "AD", "ACD", "ABCD", "ABCDE")
DYNAMIC_SETS = ("A", "AD", "ACD", "ABCD", "ABCDE")
THRESHOLDS = (5.0, 10.0, 15.0)
FIGURE_SETS = ("ACD", "ABCD")


def _label(cams: str) -> str:
    return ",".join(cams)


def _setup(scene_file: str | Path, cams: str, pan_step: float):
    from ptz3d.control import Problem
    from ptz3d.files.scene_file import read_scene
    from ptz3d.sim.acquisition import pan_masks
    from ptz3d.site import Site

    site = Site.from_scene(read_scene(scene_file))
    by_name = {c.name: c for c in site.cameras}
    chosen = [by_name[n] for n in cams]
    problem = Problem(site, chosen)
    return problem, pan_masks(problem, chosen, site.roi, pan_step_deg=pan_step)


def panning_runs(pm, grid, start: np.ndarray, cycle: int, sep: str = " ") -> dict[str, dict[str, Any]]:
    """The :func:`~ptz3d.sim.acquisition.simulate` arguments of every panning run of a comparison, by name:
    hill-climb, S-ALUL at each of THRESHOLDS (cells; named ``"s-alul{sep}{t}"``), and the patrol tour of
    ``cycle`` steps planned from ``start`` on the targets' expected mass (not on any drawn targets)."""
    from ptz3d.sim.pan_tours import plan_pan_tour

    runs: dict[str, dict[str, Any]] = {"hill-climb": dict(algorithm="hill-climb")}
    runs |= {f"s-alul{sep}{t:g}": dict(algorithm="s-alul", threshold=t * pm.interval) for t in THRESHOLDS}
    runs["patrol"] = dict(algorithm="patrol", tour=plan_pan_tour(pm, grid, start, cycle))
    return runs


def expected_camera_set(scene_file: str, cams: str, steps: int, pan_step: float, static_limit: int) -> dict[str, float]:
    """The model's mean steps to acquire (:func:`~ptz3d.sim.pan_tours.expected_time_to_acquire`, no targets drawn)
    of each panning run of :func:`run_camera_set`, by the same names."""
    from ptz3d.sim.acquisition import best_static, simulate
    from ptz3d.sim.pan_tours import CYCLE_STEPS, expected_time_to_acquire

    problem, pm = _setup(scene_file, cams, pan_step)
    start = np.array(best_static(pm, "tva", limit=static_limit).pans)
    runs = panning_runs(pm, problem.grid, start, CYCLE_STEPS)
    return {k: expected_time_to_acquire(pm, problem.grid, simulate(pm, start, steps, **kw).pans) for k, kw in runs.items()}


def run_camera_set(scene_file: str, cams: str, steps: int, n_targets: int, pan_step: float, seed: int,
                   dynamic: bool, static_limit: int) -> dict[str, Any]:
    """Every run of one camera set: the two static configurations and (``dynamic``) the panning algorithms."""
    from ptz3d.sim.acquisition import best_static, simulate
    from ptz3d.sim.pan_tours import CYCLE_STEPS
    from ptz3d.sim.targets import random_trajectories

    t0 = time.perf_counter()
    problem, pm = _setup(scene_file, cams, pan_step)
    cell = pm.interval
    targets = random_trajectories(problem.grid, n_targets, steps, pm.roi, seed=seed)
    visible = None
    out: dict[str, Any] = {"cameras": _label(cams), "static": {}, "dynamic": {}, "series": {}}
    for objective in ("tva", "max-alul"):
        choice = best_static(pm, objective, limit=static_limit)
        r = simulate(pm, choice.pans, steps, "static", targets=targets)
        visible = r.visible_fraction
        n_visible = visible * pm.masks.shape[2]
        out["static"][objective] = {
            "pans_deg": [round(float(np.degrees(pm.pans[p])), 3) for p in choice.pans],
            "coverage_of_visible": float(choice.tva / n_visible) if n_visible else 0.0,
            "max_alul_cells": float(choice.max_alul / cell), "search": choice.search, **_acq(r)}
    out["visible_fraction"] = visible
    out["roi_cells"] = int(pm.masks.shape[2])
    if dynamic:
        start = np.array(best_static(pm, "tva", limit=static_limit).pans)
        for key, kw in panning_runs(pm, problem.grid, start, CYCLE_STEPS).items():
            r = simulate(pm, start, steps, targets=targets, **kw)
            out["dynamic"][key] = {"s_alul_cells": r.s_alul / cell, "mean_max_alul_cells": float(r.max_alul.mean() / cell),
                                   "mean_tva": float(r.tva.mean()), **_acq(r)}
            out["series"][key] = (r.max_alul / cell).round(4).tolist()
    out["time_s"] = time.perf_counter() - t0
    return out


def compare_on_scene(scene, n_targets: int, steps: int, seed: int, pan_step: float = 10.0) -> dict[str, Any]:
    """``ptz3d patrol --simulate``: the scene's cameras, panning, on the same seeded targets.

    Every camera pans from the max-TVA static pans (tilt and zoom as the scene sets
    them): hill-climb, S-ALUL with the thresholds 5, 10 and 15 cells, and the patrol
    tours (:mod:`ptz3d.sim.pan_tours`). Per method: the mean steps to acquire
    (``acquire``), the mean steps tracked (``tracked``) and the mean share of the ROI
    seen (``coverage``).
    """
    from ptz3d.control import Problem
    from ptz3d.sim.acquisition import best_static, pan_masks, simulate
    from ptz3d.sim.pan_tours import CYCLE_STEPS
    from ptz3d.sim.targets import random_trajectories
    from ptz3d.site import Site

    site = Site.from_scene(scene)
    problem = Problem(site)
    pm = pan_masks(problem, site.cameras, site.roi, pan_step_deg=pan_step)
    targets = random_trajectories(problem.grid, n_targets, steps, pm.roi, seed=seed)
    start = np.array(best_static(pm, "tva").pans)
    runs = panning_runs(pm, problem.grid, start, min(CYCLE_STEPS, steps), sep="-")
    methods = {}
    for name, kw in runs.items():
        r = simulate(pm, start, steps, targets=targets, **kw)
        a = _acq(r)
        methods[name] = {"acquire": a["mean_steps_to_acquire"], "tracked": a["mean_steps_tracked"],
                         "coverage": float(r.tva.mean() / pm.masks.shape[2])}
    return {"methods": methods, "targets": n_targets, "steps": steps, "seed": seed, "pan_step": pan_step}


def _finite(v: float) -> float | None:
    """None for NaN (no target acquired): JSON has no NaN."""
    return float(v) if np.isfinite(v) else None


def _acq(r) -> dict[str, Any]:
    a = r.acquisition.to_dict()
    return {"mean_steps_to_acquire": _finite(a["mean_time_to_acquire"]), "mean_steps_tracked": _finite(a["mean_tracked"]),
            "acquired": a["acquired"], "unacquired": a["unacquired"], "never_visible": a["never_visible"]}


def _jobs(sets: tuple[str, ...]) -> list[tuple[str, bool]]:
    return [(s, s in DYNAMIC_SETS) for s in sets]


def run(out: Path, scene_file: str | Path = CAMPUS, steps: int = 1000, n_targets: int = 100, pan_step: float = 10.0,
        seed: int = 0, workers: int = 1, sets: tuple[str, ...] = TABLE_I_SETS, static_limit: int = 200_000,
        progress=None) -> list[dict[str, Any]]:
    """Run every camera set (in ``workers`` processes) and write the tables and figures into ``out``."""
    jobs = _jobs(sets)
    results: dict[str, dict] = {}
    args = [(str(scene_file), s, steps, n_targets, pan_step, seed, dyn, static_limit) for s, dyn in jobs]
    if workers > 1:
        with ProcessPoolExecutor(workers, initializer=quiet_worker) as pool:
            futures = {pool.submit(run_camera_set, *a): a[1] for a in args}
            try:
                for k, fut in enumerate(futures):
                    results[futures[fut]] = fut.result()
                    if progress:
                        progress(k + 1, len(args))
            except BaseException:  # an error, or Ctrl-C: the running sets are not waited for
                stop_workers()
                raise
    else:
        for k, a in enumerate(args):
            results[a[1]] = run_camera_set(*a)
            if progress:
                progress(k + 1, len(args))
    rows = [results[s] for s in sets]
    write_outputs(out, rows, steps=steps, n_targets=n_targets, pan_step=pan_step, seed=seed)
    return rows


# --------------------------------------------------------------------------
# tables, correlations, figures
# --------------------------------------------------------------------------

def table_i(rows) -> str:
    lines = ["| cameras | visible ROI | objective | pans (deg) | coverage of visible cells | Max-ALUL (cells) | search |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        for objective, s in r["static"].items():
            lines.append(f"| {r['cameras']} | {100 * r['visible_fraction']:.1f} % | {'max TVA' if objective == 'tva' else 'min Max-ALUL'} | "
                         f"{'; '.join(f'{p:g}' for p in s['pans_deg'])} | {100 * s['coverage_of_visible']:.2f} % | "
                         f"{s['max_alul_cells']:.4f} | {s['search']} |")
    return "\n".join(lines)


def _fmt(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.4f}"


def table_ii(rows) -> str:
    lines = ["| cameras | acquire, max TVA | acquire, min Max-ALUL | tracked, max TVA | tracked, min Max-ALUL |",
             "|---|---|---|---|---|"]
    for r in rows:
        a, b = r["static"]["tva"], r["static"]["max-alul"]
        lines.append(f"| {r['cameras']} | {_fmt(a['mean_steps_to_acquire'])} | {_fmt(b['mean_steps_to_acquire'])} | "
                     f"{_fmt(a['mean_steps_tracked'])} | {_fmt(b['mean_steps_tracked'])} |")
    return "\n".join(lines)


def table_dynamic(rows, key: str, title: str) -> str:
    runs = ["hill-climb"] + [f"s-alul {t:g}" for t in THRESHOLDS] + ["patrol"]
    lines = [f"| cameras | {' | '.join(runs)} |", "|" + "---|" * (len(runs) + 1)]
    for r in rows:
        if r["dynamic"]:
            lines.append(f"| {r['cameras']} | " + " | ".join(_fmt(r["dynamic"][k][key]) for k in runs) + " |")
    return f"{title}\n\n" + "\n".join(lines)


def correlations(rows) -> dict[str, Any]:
    """Pearson correlation of Max-ALUL and of TVA with the time to acquire, over the static configurations,
    split at 75 % of the visible cells covered."""
    pts = [(s["coverage_of_visible"], s["max_alul_cells"], s["mean_steps_to_acquire"])
           for r in rows for s in r["static"].values() if s["mean_steps_to_acquire"] is not None]
    out = {}
    for name, keep in (("coverage >= 75 %", lambda c: c >= 0.75), ("coverage < 75 %", lambda c: c < 0.75)):
        sel = np.array([p for p in pts if keep(p[0])], dtype=float).reshape(-1, 3)
        if len(sel) >= 3 and np.ptp(sel[:, 2]) > 0:
            out[name] = {"configurations": len(sel),
                         "max_alul": float(np.corrcoef(sel[:, 1], sel[:, 2])[0, 1]) if np.ptp(sel[:, 1]) > 0 else None,
                         "tva": float(np.corrcoef(sel[:, 0], sel[:, 2])[0, 1]) if np.ptp(sel[:, 0]) > 0 else None}
        else:
            out[name] = {"configurations": len(sel), "max_alul": None, "tva": None}
    return out


def alul_figure(rows):
    """Figures 2-5: Max-ALUL per step, hill-climb and S-ALUL = 5, for the figure camera sets."""
    from matplotlib.figure import Figure

    pick = [r for r in rows if r["cameras"].replace(",", "") in FIGURE_SETS and r["series"]]
    fig = Figure(figsize=(10, 3.2 * max(len(pick), 1)), layout="constrained")
    axes = fig.subplots(max(len(pick), 1), 2, squeeze=False)
    for row, r in zip(axes, pick):
        for ax, key in zip(row, ("hill-climb", "s-alul 5")):
            ax.plot(r["series"][key], lw=0.8)
            ax.set_title(f"{key}, cameras {r['cameras']}", fontsize=9)
            ax.set_xlabel("time step")
            ax.set_ylabel("Max-ALUL (cells)")
    return fig


def _csv(rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["cameras", "run", "coverage_of_visible", "max_alul_cells", "s_alul_cells", "mean_steps_to_acquire",
                "mean_steps_tracked", "acquired", "unacquired"])
    for r in rows:
        for objective, s in r["static"].items():
            w.writerow([r["cameras"], f"static {objective}", s["coverage_of_visible"], s["max_alul_cells"], "",
                        s["mean_steps_to_acquire"], s["mean_steps_tracked"], s["acquired"], s["unacquired"]])
        for key, d in r["dynamic"].items():
            w.writerow([r["cameras"], key, "", d["mean_max_alul_cells"], d["s_alul_cells"], d["mean_steps_to_acquire"],
                        d["mean_steps_tracked"], d["acquired"], d["unacquired"]])
    return buf.getvalue()


def write_outputs(out: Path, rows, **settings) -> None:
    from ptz3d.viz import save_figure

    corr = correlations(rows)
    corr_lines = ["| configurations | n | corr(Max-ALUL, acquire) | corr(TVA, acquire) |", "|---|---|---|---|"]
    for name, c in corr.items():
        corr_lines.append(f"| {name} | {c['configurations']} | {_fmt(c['max_alul'])} | {_fmt(c['tva'])} |")
    text = "\n\n".join([
        "# Target acquisition (Veluchamy & Anderson)",
        "Settings: " + ", ".join(f"{k} {v}" for k, v in settings.items()) + f"; {rows[0]['roi_cells']} ROI cells. "
        "The visible ROI is what some camera of the set sees at some pan.",
        "## Table I: static pans\n\n" + table_i(rows),
        "## Table II: mean time steps to acquire and to track, static pans\n\n" + table_ii(rows),
        table_dynamic(rows, "mean_steps_to_acquire", "## Table III: mean time steps to acquire targets"),
        table_dynamic(rows, "mean_steps_tracked", "## Table IV: mean time steps acquired targets stay tracked"),
        "## Correlation with the time to acquire (static configurations)\n\n" + "\n".join(corr_lines),
    ]) + "\n"
    atomic_write_text(out / "tables.md", text)
    atomic_write_text(out / "runs.csv", _csv(rows))
    atomic_write_text(out / "results.json", json.dumps({"settings": settings, "rows": rows, "correlations": corr}) + "\n")
    save_figure(alul_figure(rows), out / "alul_per_step.png")
