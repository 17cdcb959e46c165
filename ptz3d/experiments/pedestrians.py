"""The 2026 paper's pedestrian experiments (section 4.2, Appendix E): ``ptz3d experiment pedestrians``.

Three parts, each writing into its own folder of ``OUT``:

* ``static/`` (section 4.2, Figures 7-8): the static scene solved for scene
  coverage (``pq-vpf``), then from there by each pedestrian method; Q_p of
  every pedestrian in its best camera per method (``static.md``, ``static.csv``),
  the coverage maps (``maps.png``) and the image strip of Figure 8
  (``figure8.png``: each pedestrian cut from its best camera's rendered view);
* ``crowds/`` (section 4.2, Figure 9): 50 and 100 pedestrians, scene and
  pedestrian coverage and the time after 0, 20, 50 and 100 iterations
  (``crowds.md``, ``crowds.csv``, ``figure9.png``);
* ``tracking/`` (Appendix E): ``ptz3d track`` on the street with one walker on
  the centre line and with three walking a circle (``line/`` and ``circle/``,
  each with ``steps.jsonl``, ``summary.json`` and ``animation.gif``) and a
  summary table ``tracking.md``.
"""

from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ptz3d.control import Problem, solve
from ptz3d.experiments.pedestrian_scenes import crowd_scene, static_scene, street_scene
from ptz3d.experiments.protocol import papers_options
from ptz3d.files.atomic import atomic_write_text
from ptz3d.pedestrians import best_cameras
from ptz3d.site import Site

PARTS = ("static", "crowds", "tracking")
# The box sources of the static and tracking parts (ptz3d.render.sources), the first with the tracking animations.
BOX_KINDS = ("analytic", "render", "hog")
# Seconds of tracking with the HOG source: it searches each following camera's view at every step,
# seconds a view (ptz3d.render.detectors.HOG_PARAMS), so the full walks would take an hour.
HOG_TRACK_SECONDS = 30.0
# The methods of the static table, in order: the scene-only start, then the pedestrian methods from it.
STATIC_METHODS = ("scene only (pq-vpf)", "pq-vpf + pedestrians", "vsntmt", "csdvsn")
CROWD_ITERATIONS = (0, 20, 50, 100)


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _best(problem: Problem, cams) -> tuple[np.ndarray, np.ndarray]:
    """Each pedestrian's best camera index (-1 if none) and its Q_p, one rule for every method."""
    return best_cameras(problem.pedestrian_views(cams).quality)


# --------------------------------------------------------------------------
# static pedestrians
# --------------------------------------------------------------------------

def run_static(scene_iterations: int = 150, pedestrian_iterations: int = 50, seed: int = 0) -> dict[str, Any]:
    """Solve the static scene for scene coverage, then with each pedestrian method from there."""
    scene = static_scene()
    problem = Problem.from_scene(scene)
    t0 = time.perf_counter()
    start = solve(problem, "pq-vpf", iterations=scene_iterations, seed=seed, **papers_options("pq-vpf"))
    results = {STATIC_METHODS[0]: (start.cameras, time.perf_counter() - t0)}
    from_start = problem.with_cameras(start.cameras)
    runs = {
        # The scene stage already ran (the start); the free cameras then re-cover the scene from 4 restarts.
        STATIC_METHODS[1]: ("pq-vpf", dict(init="current", iterations=0, pedestrian_iterations=pedestrian_iterations,
                                           recover_restarts=4)),
        STATIC_METHODS[2]: ("vsntmt", dict(iterations=pedestrian_iterations)),
        STATIC_METHODS[3]: ("csdvsn", dict(iterations=pedestrian_iterations)),
    }
    for label, (method, options) in runs.items():
        t0 = time.perf_counter()
        r = solve(from_start, method, **options)
        results[label] = (r.cameras, time.perf_counter() - t0)
    rows = []
    for label, (cams, seconds) in results.items():
        best, qp = _best(problem, cams)
        ev = problem.evaluate(cams)
        row = {"method": label, "coverage": ev.coverage, "overlap": ev.overlap, "time_s": seconds}
        for j, p in enumerate(scene.pedestrians):
            row[f"{p.name}_qp"] = float(qp[j])
            row[f"{p.name}_camera"] = cams[best[j]].name if best[j] >= 0 else ""
        row["mean_qp"] = float(qp.mean())
        rows.append(row)
    return {"scene": scene, "problem": problem, "rows": rows, "cameras": {k: v[0] for k, v in results.items()}}


def run_static_boxes(st: dict[str, Any], sources=BOX_KINDS, pedestrian_iterations: int = 50
                     ) -> list[dict[str, Any]]:
    """pq-vpf's pedestrian stage from the static start, reading each box source (:func:`run_static`'s ``st``).

    Each row: the pedestrians' Q_p in their best camera as that source
    measures it (what the stage decided on) and as the analytic boxes give it,
    scene coverage, time, and for a detector its recall and precision over
    every image the run looked at.
    """
    from ptz3d.render.sources import make_box_source, source_tally

    problem = st["problem"]
    start = st["cameras"][STATIC_METHODS[0]]
    rows = []
    for kind in sources:
        source = make_box_source(kind, problem.site)
        measured = Problem(problem.site, start, problem.pedestrians, problem.weights, source)
        t0 = time.perf_counter()
        r = solve(measured, "pq-vpf", init="current", iterations=0, pedestrian_iterations=pedestrian_iterations,
                  recover_restarts=4)
        seconds = time.perf_counter() - t0
        best_m, qp_m = best_cameras(measured.measured_views(r.cameras).quality)
        _, qp_a = _best(problem, r.cameras)
        row: dict[str, Any] = {"boxes": kind, "coverage": r.evaluation.coverage, "time_s": seconds}
        for j, p in enumerate(problem.pedestrians):
            row[f"{p.name}_qp"] = float(qp_m[j])
            row[f"{p.name}_camera"] = r.cameras[best_m[j]].name if best_m[j] >= 0 else ""
        row["mean_qp"] = float(qp_m.mean())
        row["mean_qp_analytic"] = float(qp_a.mean())
        tally = source_tally(source) or {}
        row["recall"] = tally.get("recall")
        row["precision"] = tally.get("precision")
        rows.append(row)
    return rows


def _share(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def static_boxes_table(rows: list[dict], names: list[str]) -> str:
    head = ("| boxes | " + " | ".join(f"Q_p {n}" for n in names)
            + " | mean Q_p (measured) | mean Q_p (analytic) | scene coverage | detector recall | detector precision | time (s) |")
    lines = [head, "|" + "---|" * (len(names) + 7)]
    for r in rows:
        cells = [f"{r[f'{n}_qp']:.3f} ({r[f'{n}_camera'] or '-'})" for n in names]
        lines.append(f"| {r['boxes']} | " + " | ".join(cells) + f" | {r['mean_qp']:.3f} | {r['mean_qp_analytic']:.3f} | "
                     f"{100 * r['coverage']:.1f} % | {_share(r['recall'])} | {_share(r['precision'])} | {r['time_s']:.2f} |")
    return "\n".join(lines)


def static_table(rows: list[dict], names: list[str]) -> str:
    head = "| method | " + " | ".join(f"Q_p {n}" for n in names) + " | mean Q_p | scene coverage | time (s) |"
    lines = [head, "|" + "---|" * (len(names) + 4)]
    for r in rows:
        cells = [f"{r[f'{n}_qp']:.3f} ({r[f'{n}_camera'] or '-'})" for n in names]
        lines.append(f"| {r['method']} | " + " | ".join(cells) + f" | {r['mean_qp']:.3f} | {100 * r['coverage']:.1f} % | {r['time_s']:.2f} |")
    return "\n".join(lines)


def figure8(scene, problem: Problem, cameras: dict[str, tuple], tile: tuple[int, int] = (150, 220)):
    """Figure 8: each pedestrian (columns) cut from its best camera's rendered view, per method (rows)."""
    from matplotlib.figure import Figure
    from PIL import Image

    from ptz3d.render import render_views

    mesh = problem.site.mesh
    peds = scene.pedestrians
    fig = Figure(figsize=(2.0 * len(peds) + 1.4, 2.9 * len(cameras)), layout="constrained")
    axes = fig.subplots(len(cameras), len(peds), squeeze=False)
    for r, (label, cams) in enumerate(cameras.items()):
        best, qp = _best(problem, cams)
        boxes = problem.pedestrian_views(cams).boxes
        used = sorted({int(b) for b in best if b >= 0})
        views = dict(zip(used, render_views(scene, [cams[i] for i in used], mesh, grid=problem.grid))) if used else {}
        for j, p in enumerate(peds):
            ax = axes[r, j]
            ax.set_xticks([])
            ax.set_yticks([])
            if best[j] < 0:
                ax.imshow(np.full((tile[1], tile[0], 3), 200, np.uint8))
                ax.set_title(f"{p.name}: not seen", fontsize=8)
            else:
                u, v, w, h = boxes[best[j], j]
                side = max(w, h) * 1.4 + 8
                cu, cv = u + w / 2, v + h / 2
                img = views[int(best[j])].color
                x0, y0 = int(max(cu - side * 0.35, 0)), int(max(cv - side / 2, 0))
                x1, y1 = int(min(cu + side * 0.35, img.shape[1])), int(min(cv + side / 2, img.shape[0]))
                crop = Image.fromarray(img[y0:max(y1, y0 + 1), x0:max(x1, x0 + 1)]).resize(tile)
                ax.imshow(np.asarray(crop))
                ax.set_title(f"{p.name} in {cams[best[j]].name}: Q_p {qp[j]:.2f}", fontsize=8)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
    return fig


def hog_table(scene, cameras: dict[str, tuple], mesh, grid=None) -> str | None:
    """How OpenCV's HOG people detector does on each method's views (None without OpenCV).

    Default detector settings and a permissive one (SVM threshold -1, no
    grouping); a detection counts when its IoU with the pedestrian's analytic
    box is at least 0.3.
    """
    import importlib.util

    if importlib.util.find_spec("cv2") is None:
        return None
    from ptz3d.render.detectors import detection_report

    lines = ["| method | settings | pedestrian views in an image | found | recall | detections | unmatched |",
             "|---|---|---|---|---|---|---|"]
    for label, cams in cameras.items():
        for name, params in (("default", {}), ("permissive", {"hitThreshold": -1.0, "groupThreshold": 0})):
            r = detection_report(scene, list(cams), mesh, grid=grid, **params)
            lines.append(f"| {label} | {name} | {r.n_in_image} | {r.n_found} | {r.recall:.3f} | {r.n_detections} | {r.n_unmatched} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------
# crowds
# --------------------------------------------------------------------------

def run_crowds(sizes=(50, 100), iterations=CROWD_ITERATIONS, seed: int = 0) -> list[dict[str, Any]]:
    """pq-vpf with pedestrians on each crowd, stopped after each number of iterations (both stages)."""
    rows = []
    for n in sizes:
        scene = crowd_scene(n, seed)
        for it in iterations:
            t0 = time.perf_counter()
            # Each timed run from scratch: its site, then the solve (line of sight cast as it needs).
            problem = Problem.from_scene(scene)
            r = solve(problem, "pq-vpf", iterations=it, pedestrian_iterations=it, seed=seed, **papers_options("pq-vpf"))
            seconds = time.perf_counter() - t0
            seen = problem.pedestrian_views(r.cameras).seen.any(axis=0)
            rows.append({"pedestrians": n, "iterations": it, "coverage": r.evaluation.coverage,
                         "overlap": r.evaluation.overlap, "pedestrian_coverage": r.evaluation.pedestrian_coverage,
                         "pedestrians_seen": float(seen.mean()), "time_s": seconds,
                         "_scene": scene, "_problem": problem, "_cameras": r.cameras})
    return rows


def crowd_table(rows: list[dict]) -> str:
    lines = ["| pedestrians | iterations | scene coverage | overlap | pedestrian coverage (eq. 4) | seen by a camera | time (s) |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['pedestrians']} | {r['iterations']} | {100 * r['coverage']:.1f} % | {100 * r['overlap']:.1f} % | "
                     f"{100 * r['pedestrian_coverage']:.1f} % | {100 * r['pedestrians_seen']:.1f} % | {r['time_s']:.2f} |")
    return "\n".join(lines)


def figure9(rows: list[dict]):
    """Figure 9: the coverage map of each crowd (rows) after each number of iterations (columns)."""
    from matplotlib.figure import Figure

    from ptz3d.viz import plot_coverage

    sizes = sorted({r["pedestrians"] for r in rows})
    its = sorted({r["iterations"] for r in rows})
    fig = Figure(figsize=(3.4 * len(its), 3.3 * len(sizes)), layout="constrained")
    axes = fig.subplots(len(sizes), len(its), squeeze=False)
    for r in rows:
        ax = axes[sizes.index(r["pedestrians"]), its.index(r["iterations"])]
        scene = r["_scene"].with_cameras(r["_cameras"])
        plot_coverage(ax, scene, r["_problem"].grid, r["_problem"].coverage(r["_cameras"]))
        ax.get_legend().remove()
        ax.set_title(f"{r['pedestrians']} pedestrians, {r['iterations']} it.: {100 * r['coverage']:.0f} % / "
                     f"{100 * r['pedestrian_coverage']:.0f} %, {r['time_s']:.2f} s", fontsize=8)
        ax.set_xlabel("")
        ax.set_ylabel("")
    return fig


# --------------------------------------------------------------------------
# tracking
# --------------------------------------------------------------------------

def write_track(site: Site, options, out: Path, animation: bool = True, every: int = 2,
                progress: Callable[[int, int], None] | None = None, box_source=None,
                boxes: str = "analytic") -> dict[str, Any]:
    """Run :func:`ptz3d.sim.tracking.track` on a site and write ``steps.jsonl``, ``summary.json`` (and ``animation.gif``).

    ``box_source`` (named ``boxes`` in the summary) is what the pedestrian
    stage reads (:func:`ptz3d.render.sources.make_box_source`); a detector's
    recall and precision over the run go into the summary's ``detector``.
    """
    from ptz3d.files.results import to_jsonable
    from ptz3d.render.sources import source_tally
    from ptz3d.sim.tracking import track

    t0 = time.perf_counter()
    result = track(site, options, progress=progress, box_source=box_source)
    summary = dict(result.summary, time_s=time.perf_counter() - t0, dt=options.dt, duration=options.duration,
                   alpha=list(options.alpha), boxes=boxes, detector=source_tally(box_source))
    atomic_write_text(out / "steps.jsonl", "".join(json.dumps(to_jsonable(s)) + "\n" for s in result.steps))
    atomic_write_text(out / "summary.json", json.dumps(to_jsonable(summary), indent=2) + "\n")
    if animation:
        from ptz3d.animation import write_animation

        write_animation(Problem(site), result, out / "animation.gif", mesh=site.mesh, every=every)
    return summary


def tracking_table(summaries: dict[str, dict]) -> str:
    lines = ["| run | boxes | steps | pedestrian | covered | covered when visible | hand-offs | mean Q_p | min Q_p "
             "| mean scene coverage | scene only | detector recall | detector precision | time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for run, s in summaries.items():
        det = s.get("detector") or {}
        for p in s["pedestrians"]:
            lines.append(f"| {run} | {s.get('boxes', 'analytic')} | {s['steps']} | {p['name']} | {100 * p['covered_fraction']:.1f} % | "
                         f"{100 * p['covered_when_visible']:.1f} % | {p['handoffs']} | {p['mean_qp']:.3f} | {p['min_qp']:.3f} | "
                         f"{100 * s['mean_scene_coverage']:.1f} % | {100 * s['scene_only_coverage']:.1f} % | "
                         f"{_share(det.get('recall'))} | {_share(det.get('precision'))} | {s['time_s']:.1f} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------
# every part
# --------------------------------------------------------------------------

def run(out: Path, parts=PARTS, reduced: bool = False, progress=print, boxes=BOX_KINDS) -> dict[str, Any]:
    """Run the chosen parts into ``out``; ``reduced`` shrinks every part for tests.

    ``boxes``: the box sources the static and tracking parts run pq-vpf's
    pedestrian stage with, each into its own rows (``static/boxes.md``, the
    tracking table); the first one's tracking runs also get an animation.
    """
    from ptz3d.viz import save_figure

    report: dict[str, Any] = {}
    if "static" in parts:
        progress("static pedestrians...")
        st = run_static(scene_iterations=20 if reduced else 150, pedestrian_iterations=10 if reduced else 50)
        names = [p.name for p in st["scene"].pedestrians]
        table = static_table(st["rows"], names)
        atomic_write_text(out / "static" / "static.md", "# Static pedestrians (2026 section 4.2)\n\n" + table + "\n")
        atomic_write_text(out / "static" / "static.csv", _csv(st["rows"]))
        from ptz3d.viz import comparison_figure

        panels = [(label, st["problem"].coverage(cams), list(cams)) for label, cams in st["cameras"].items()]
        save_figure(comparison_figure(st["scene"], st["problem"].grid, panels), out / "static" / "maps.png")
        save_figure(figure8(st["scene"], st["problem"], st["cameras"]), out / "static" / "figure8.png")
        cams_doc = {label: [{"name": c.name, "pan": float(np.degrees(c.pan)), "tilt": float(np.degrees(c.tilt)),
                             "zoom": float(c.zoom)} for c in cams] for label, cams in st["cameras"].items()}
        atomic_write_text(out / "static" / "cameras.json", json.dumps(cams_doc, indent=2) + "\n")
        # Reduced: the detector on one method's views only (rendering 1960 x 1080 views is the cost).
        hog = hog_table(st["scene"], dict(list(st["cameras"].items())[:1]) if reduced else st["cameras"],
                        st["problem"].site.mesh, st["problem"].grid)
        if hog:
            atomic_write_text(out / "static" / "hog.md", "# OpenCV HOG on the rendered proxies\n\n" + hog + "\n")
        progress(f"static pedestrians, per box source ({', '.join(boxes)})...")
        box_rows = run_static_boxes(st, boxes, pedestrian_iterations=10 if reduced else 50)
        atomic_write_text(out / "static" / "boxes.md", "# Static pedestrians: pq-vpf's pedestrian stage per box source\n\n"
                          + static_boxes_table(box_rows, names) + "\n")
        atomic_write_text(out / "static" / "boxes.csv", _csv(box_rows))
        report["static"] = st["rows"]
        report["static_boxes"] = box_rows
    if "crowds" in parts:
        progress("crowds...")
        rows = run_crowds(sizes=(20,) if reduced else (50, 100), iterations=(0, 5) if reduced else CROWD_ITERATIONS)
        atomic_write_text(out / "crowds" / "crowds.md", "# Crowds (2026 section 4.2, Figure 9)\n\n" + crowd_table(rows) + "\n")
        plain = [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]
        atomic_write_text(out / "crowds" / "crowds.csv", _csv(plain))
        save_figure(figure9(rows), out / "crowds" / "figure9.png")
        report["crowds"] = plain
    if "tracking" in parts:
        from ptz3d.sim.tracking import TrackOptions

        from ptz3d.render.sources import make_box_source

        summaries = {}
        for trajectory, duration in (("line", 118.0), ("circle", 120.0)):
            site = Site.from_scene(street_scene(trajectory))
            for n, kind in enumerate(boxes):
                run_name = trajectory if n == 0 else f"{trajectory}-{kind}"
                progress(f"tracking, {trajectory}, {kind} boxes...")
                # Reduced: the rendering sources on a few steps only (each step renders the following cameras);
                # the detector (seconds a view) on the first HOG_TRACK_SECONDS.
                seconds = (8.0 if n == 0 else 3.0) if reduced else duration
                if kind == "hog":
                    seconds = min(seconds, HOG_TRACK_SECONDS)
                summaries[run_name] = write_track(site, TrackOptions(duration=seconds), out / "tracking" / run_name,
                                                  animation=n == 0, every=4 if reduced else 2,
                                                  box_source=make_box_source(kind, site), boxes=kind)
        atomic_write_text(out / "tracking" / "tracking.md", "# Tracking with hand-off (2026 Appendix E)\n\n"
                          + tracking_table(summaries) + "\n")
        report["tracking"] = summaries
    return report
