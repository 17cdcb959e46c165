"""The ``ptz3d`` command line: a thin layer over the public functions.

Exit codes: 0 success, 2 bad input (one line on stderr naming the file, the
field and the fix; nothing written). Angles on the command line and in every
output are degrees.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path
from typing import Sequence

from ptz3d import __version__, defaults
from ptz3d.errors import BudgetError, MeshError, RenderError, SceneError, UsageError


def _load(path: str):
    from ptz3d.files.scene_file import read_scene

    return read_scene(path)


def _mesh(scene):
    """The scene's occluder mesh; a mesh file that cannot be used is a scene error."""
    from ptz3d.mesh import scene_mesh

    try:
        return scene_mesh(scene)
    except MeshError as err:
        raise SceneError(scene.source, "scene.mesh", f"{err}; give a mesh trimesh reads (glb, gltf, obj, ply, stl, off)") from None


def _prepare(scene, rho_min: float):
    """Grid and line of sight of a scene, with a spinner while the mesh loads and rays are cast."""
    from rich.console import Console

    from ptz3d.grid import check_cameras, make_grid
    from ptz3d.visibility import Visibility

    with Console(stderr=True).status(f"line of sight for {len(scene.cameras)} cameras..."):
        mesh = _mesh(scene)
        grid = make_grid(scene, mesh)
        check_cameras(scene, grid)
        vis = Visibility(grid, mesh, rho_min)
        vis.precompute(scene.cameras)
    return grid, vis


def _print_json(obj) -> None:
    from ptz3d.files.results import to_jsonable

    print(json.dumps(to_jsonable(obj), indent=2))


def _save_png(image, path: Path) -> None:
    """Write an image array as PNG, atomically."""
    from PIL import Image

    from ptz3d.files.atomic import atomic_path

    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")


def _console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


# --------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------

def cmd_scene_generate(args: argparse.Namespace) -> int:
    from ptz3d.experiments.protocol import protocol_scene
    from ptz3d.files.scene_file import write_scene

    if args.cameras < 0:
        raise UsageError(f"--cameras: {args.cameras} is negative; give a number of cameras >= 0")
    if not args.interval > 0:
        raise UsageError(f"--interval: {args.interval} is not positive; give a sampling step in metres > 0")
    scene = protocol_scene(args.kind, args.seed, n_cameras=args.cameras, interval=args.interval)
    write_scene(scene, args.output)
    print(f"wrote {args.output} ({scene.name}: {len(scene.cameras)} cameras, {len(scene.buildings)} buildings, {len(scene.targets)} targets)")
    return 0


def scene_summary(scene) -> dict:
    """What ``ptz3d scene check`` reports: the scene's contents (the mesh is loaded and its heightmap cast)."""
    from ptz3d.grid import make_grid

    from ptz3d.grid import check_cameras

    mesh = _mesh(scene)
    grid = make_grid(scene, mesh)
    check_cameras(scene, grid)
    cells = grid.shape[0] * grid.shape[1]
    return {
        "file": str(scene.source) if scene.source else None,
        "name": scene.name,
        "size": list(scene.size),
        "interval": scene.interval,
        "grid": [grid.shape[1], grid.shape[0]],
        "samples": grid.n_samples,
        "building_fraction": float(grid.building.sum() / cells),
        "ground_height": [float(grid.height[grid.ground].min()), float(grid.height[grid.ground].max())] if grid.n_samples else None,
        "buildings": len(scene.buildings),
        "targets": len(scene.targets),
        "pedestrians": len(scene.pedestrians),
        "cameras": len(scene.cameras),
        "mesh": str(scene.mesh) if scene.mesh else None,
        "mesh_faces": int(len(mesh.faces)) if mesh is not None else 0,
    }


def cmd_scene_check(args: argparse.Namespace) -> int:
    scene = _load(args.file)
    summary = scene_summary(scene)
    if args.json:
        _print_json(summary | {"valid": True})
        return 0
    print(f"{args.file}: valid scene '{summary['name']}'")
    print(f"  ROI {summary['size'][0]:g} m x {summary['size'][1]:g} m, interval {summary['interval']:g} m: "
          f"{summary['grid'][0]} x {summary['grid'][1]} cells, {summary['samples']} ground samples")
    print(f"  {summary['buildings']} box buildings; buildings and mesh obstacles cover {100 * summary['building_fraction']:.1f} % of the ROI; "
          f"{summary['targets']} targets, {summary['pedestrians']} pedestrians, {summary['cameras']} cameras")
    if summary["mesh"]:
        print(f"  mesh {summary['mesh']}")
    print(f"  {summary['mesh_faces']} occluder triangles (buildings and mesh)")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ptz3d.coverage import covered_samples
    from ptz3d.metrics import evaluate_coverage

    scene = _load(args.file)
    grid, vis = _prepare(scene, args.rho_min)
    cov = covered_samples(scene.cameras, grid, vis)
    ev = evaluate_coverage(scene, grid, cov)
    doc = ev.to_dict()
    if scene.roi_mask is not None:
        # The metrics count every ground sample; with a region of interest, say how much of it is covered too.
        from ptz3d.files.rasters import roi_mask

        in_roi = roi_mask(scene, grid)[grid.ground]
        doc |= {"roi_samples": int(in_roi.sum()),
                "roi_coverage": float((cov.counts[in_roi] > 0).mean()) if in_roi.any() else 0.0}
    if args.json:
        _print_json(doc)
        return 0
    from rich.table import Table

    con = _console()
    con.print(f"[bold]{scene.name}[/bold]: {ev.samples} ground samples, {len(scene.cameras)} cameras")
    con.print(f"  coverage   {100 * ev.coverage:6.2f} %   overlap {100 * ev.overlap:6.2f} %   rho {ev.rho:.4f}")
    if "roi_coverage" in doc:
        con.print(f"  region of interest {100 * doc['roi_coverage']:6.2f} % of its {doc['roi_samples']} samples covered")
    if ev.targets:
        con.print(f"  targets    {100 * ev.target_coverage:6.2f} % covered, {ev.target_successes}/{ev.targets} succeed (>= {100 * defaults.TARGET_SUCCESS:.0f} % of a disk)")
    if ev.pedestrians:
        con.print(f"  pedestrians {100 * ev.pedestrian_coverage:5.1f} % of {ev.pedestrians} covered")
    table = Table("camera", "pan", "tilt", "zoom", "covered", "g", box=None, padding=(0, 2))
    for c in ev.cameras:
        table.add_row(c["name"], f"{c['pan']:.1f}", f"{c['tilt']:.1f}", f"{c['zoom']:.2f}", str(c["covered"]), f"{c['effectiveness']:.4f}")
    con.print(table)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from ptz3d.coverage import covered_samples
    from ptz3d import viz

    scene = _load(args.file)
    if args.layer == "potential":
        if not scene.cameras:
            raise UsageError(f"{args.file}: cameras: the potential layer needs a camera; add one or use --layer coverage")
        names = [c.name for c in scene.cameras]
        if args.camera is not None and args.camera not in names:
            raise UsageError(f"--camera: no camera named {args.camera!r} in {args.file}; use one of: {', '.join(names)}")
    grid, vis = _prepare(scene, args.rho_min)
    cov = covered_samples(scene.cameras, grid, vis)
    if args.layer == "coverage":
        fig = viz.coverage_figure(scene, grid, cov)
    elif args.layer == "quality":
        fig = viz.quality_figure(scene, grid, cov)
    elif args.layer == "overview":
        from ptz3d.render.views import render_overview

        try:
            top = render_overview(scene, _mesh(scene), backend=args.backend)
        except RenderError as err:
            raise UsageError(f"--backend: {err}") from None
        fig = viz.overview_figure(scene, top.color, top.extent, grid=grid, cov=cov, rho_min=args.rho_min)
    else:
        cam = next(c for c in scene.cameras if args.camera in (None, c.name))
        fig = viz.potential_figure(scene, grid, vis, cam)
    viz.save_figure(fig, args.output)
    print(f"wrote {args.output} ({args.layer} layer)")
    return 0


def parse_options(pairs: list[str]) -> dict:
    """``--set key=value`` pairs to a dict; values are TOML literals (numbers, strings, lists, booleans)."""
    import tomllib

    out = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set: {pair!r} is not key=value; write for example --set alpha_g=2")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text  # a bare word, such as --set potential=spm
        out[key.strip()] = tuple(value) if isinstance(value, list) else value
    return out


def _solve(scene, method: str, rho_min: float, options: dict, status: str | None = None):
    """Run one controller on a scene; bad methods and options are usage errors."""
    from rich.console import Console

    from ptz3d.control import CONTROLLERS, Problem, options_for, solve

    if method not in CONTROLLERS:
        raise UsageError(f"--method: unknown method {method!r}; use one of: {', '.join(CONTROLLERS)}")
    try:
        options_for(method, **options)
    except TypeError as err:
        raise UsageError(f"--set: {err}") from None
    with Console(stderr=True).status(status or f"solving with {method}..."):
        problem = Problem.from_scene(scene, rho_min, mesh=_mesh(scene))
        return problem, solve(problem, method, **options)


def versions() -> dict:
    """Versions of ptz3d and the libraries a result depends on."""
    import importlib.metadata as md

    out = {"ptz3d": __version__}
    for name in ("numpy", "scipy", "open3d-cpu", "open3d", "trimesh", "pymoo"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def cmd_solve(args: argparse.Namespace) -> int:
    from ptz3d import viz
    from ptz3d.files.results import to_jsonable, write_result
    from ptz3d.files.scene_file import write_scene

    scene = _load(args.file)
    options = parse_options(args.set) | {"iterations": args.iterations, "seed": args.seed}
    if args.iterations < 0:
        raise UsageError(f"--iterations: {args.iterations} is negative; give 0 or more")
    problem, result = _solve(scene, args.method, args.rho_min, options)
    doc = to_jsonable(result.to_dict() | {"scene_file": str(Path(args.file).resolve()), "versions": versions()})
    if args.output:
        out = Path(args.output)
        solved = scene.with_cameras(result.cameras)
        write_result(out / "result.json", doc)
        write_scene(solved, out / "scene.toml")
        fig = viz.coverage_figure(solved, problem.grid, problem.coverage(result.cameras), f"{scene.name}: {args.method}")
        viz.save_figure(fig, out / "map.png")
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    ev = result.evaluation
    con = _console()
    con.print(f"[bold]{scene.name}[/bold] solved with {args.method} in {result.time_s:.2f} s ({result.iterations} iterations)")
    con.print(f"  coverage {100 * ev.coverage:6.2f} %   overlap {100 * ev.overlap:6.2f} %   rho {ev.rho:.4f}"
              + (f"   targets {ev.target_successes}/{ev.targets}" if ev.targets else ""))
    for key, value in result.extra.items():
        if isinstance(value, (int, float, str, bool)):
            con.print(f"  {key}: {value}")
    if args.output:
        con.print(f"  wrote {args.output}/result.json, scene.toml, map.png")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from ptz3d import viz
    from ptz3d.files.atomic import atomic_write_text

    scene = _load(args.file)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not methods:
        raise UsageError("--methods: no method given; write for example --methods initial,vpf,pq-vpf")
    options = {"iterations": args.iterations, "seed": args.seed}
    rows, panels = [], []
    problem = None
    for m in methods:
        problem, result = _solve(scene, m, args.rho_min, options, f"solving with {m} ({len(rows) + 1}/{len(methods)})...")
        ev = result.evaluation
        rows.append({"method": m, "coverage": ev.coverage, "overlap": ev.overlap, "rho": ev.rho,
                     "target_successes": ev.target_successes, "targets": ev.targets, "time_s": result.time_s,
                     "iterations": result.iterations})
        panels.append((m, result.cameras))
    table = compare_table(rows)
    print(table)
    if args.output:
        out = Path(args.output)
        atomic_write_text(out / "compare.md", f"# {scene.name}\n\n{table}\n")
        atomic_write_text(out / "compare.json", json.dumps(rows, indent=2) + "\n")
        viz.save_figure(viz.comparison_figure(scene, problem.grid, [(m, problem.coverage(c), c) for m, c in panels]),
                        out / "compare.png")
        print(f"wrote {out}/compare.md, compare.json, compare.png")
    return 0


def compare_table(rows: list[dict]) -> str:
    """A Markdown table of methods: coverage, overlap, rho, target successes, time."""
    lines = ["| method | coverage | overlap | rho | targets | time (s) |", "|---|---|---|---|---|---|"]
    for r in rows:
        targets = f"{r['target_successes']}/{r['targets']}" if r["targets"] else "-"
        lines.append(f"| {r['method']} | {100 * r['coverage']:.2f} % | {100 * r['overlap']:.2f} % | {r['rho']:.4f} | {targets} | {r['time_s']:.2f} |")
    return "\n".join(lines)


def cameras_from_result(scene, path: str):
    """The scene's cameras with the pan, tilt and zoom of ``--result``; a bad file is a usage error."""
    from ptz3d.files.results import cameras_from_result as read

    try:
        return read(scene, path)
    except SceneError as err:
        raise UsageError(f"--result: {err}") from None


def cmd_render(args: argparse.Namespace) -> int:
    import numpy as np

    from ptz3d.files.atomic import atomic_path
    from ptz3d.render import render_views

    scene = _load(args.file)
    cams = cameras_from_result(scene, args.result) if args.result else list(scene.cameras)
    if not cams:
        raise UsageError(f"{args.file}: cameras: the scene has no camera to render; add one")
    try:
        with _console().status(f"rendering {len(cams)} camera views..."):
            views = render_views(scene, cams, _mesh(scene), backend=args.backend, depth=args.depth,
                                 segmentation=args.segmentation)
    except RenderError as err:
        raise UsageError(f"--backend: {err}") from None
    out = Path(args.output)
    for view in views:
        _save_png(view.color, out / f"{view.camera}.png")
        if view.depth is not None:
            with atomic_path(out / f"{view.camera}.depth.npy") as tmp:
                with open(tmp, "wb") as fh:
                    np.save(fh, view.depth)
        if view.segmentation is not None:
            _save_png(view.segmentation, out / f"{view.camera}.seg.png")
    print(f"rendered {len(views)} views with {views[0].backend} into {out}/ ({', '.join(v.camera for v in views)})")
    if args.segmentation:
        from ptz3d.render.views import LABELS

        print("segmentation labels: 0 nothing, " + ", ".join(f"{v} {k}" for k, v in LABELS.items()))
    return 0


def cmd_alul(args: argparse.Namespace) -> int:
    import numpy as np

    from ptz3d.alul import uncovered_regions
    from ptz3d.control import Problem
    from ptz3d.sim.acquisition import pan_masks, visible_cells
    from ptz3d.files.rasters import roi_mask

    scene = _load(args.file)
    cams = cameras_from_result(scene, args.result) if args.result else list(scene.cameras)
    if 360.0 / args.pan_step != round(360.0 / args.pan_step):
        raise UsageError(f"--pan-step: {args.pan_step:g} does not divide 360; give for example 5 or 10")
    with _console().status("line of sight and the pan sweep..."):
        problem = Problem.from_scene(scene.with_cameras(cams), args.rho_min, mesh=_mesh(scene))
        grid = problem.grid
        roi = roi_mask(scene, grid)
        seen = np.zeros(grid.shape, dtype=bool)
        seen[grid.ground] = problem.coverage(cams).counts > 0
        regions = uncovered_regions(roi & ~seen, grid.interval)
        pm = pan_masks(problem, cams, roi, pan_step_deg=args.pan_step) if cams else None
        visible = float(visible_cells(pm).mean()) if pm is not None and pm.masks.shape[2] else 0.0
    n_roi = int(roi.sum())
    order = np.argsort(-regions.alul)
    doc = {
        "scene": scene.name, "cell_size": grid.interval, "roi_cells": n_roi,
        "covered_fraction": float((roi & seen).sum() / n_roi) if n_roi else 0.0,
        "visible_fraction": visible, "occluded_fraction": 1.0 - visible if n_roi else 0.0,
        "max_alul": regions.max_alul, "max_alul_cells": regions.max_alul / grid.interval,
        "regions": [{"area": float(regions.area[k]), "perimeter": float(regions.perimeter[k]), "alul": float(regions.alul[k])}
                    for k in order],
    }
    if args.json:
        _print_json(doc)
        return 0
    con = _console()
    con.print(f"[bold]{scene.name}[/bold]: {n_roi} ROI cells of {grid.interval:g} m, {len(cams)} cameras")
    con.print(f"  covered now {100 * doc['covered_fraction']:.1f} %, visible at some pan {100 * visible:.1f} %, "
              f"never visible {100 * doc['occluded_fraction']:.1f} %")
    con.print(f"  {len(order)} uncovered regions; Max-ALUL {doc['max_alul']:.2f} m ({doc['max_alul_cells']:.3f} cells)")
    for r in doc["regions"][:5]:
        con.print(f"    area {r['area']:.0f} m^2, perimeter {r['perimeter']:.1f} m, ALUL {r['alul']:.2f} m")
    return 0


def cmd_track(args: argparse.Namespace) -> int:
    from ptz3d.experiments.pedestrians import write_track
    from ptz3d.sim.tracking import TrackOptions

    scene = _load(args.file)
    if not scene.pedestrians:
        raise UsageError(f"{args.file}: pedestrians: the scene has none to track; add [[pedestrians]] with a path")
    if not scene.cameras:
        raise UsageError(f"{args.file}: cameras: the scene has no camera; add one")
    try:
        alpha = tuple(float(v) for v in args.alpha.split(","))
    except ValueError:
        alpha = ()
    if len(alpha) != 3 or not all(a >= 0 for a in alpha):
        raise UsageError(f"--alpha: {args.alpha!r} is not three non-negative numbers; write for example --alpha 1,1,5")
    if args.every < 1:
        raise UsageError(f"--every: {args.every} is below 1; give a frame interval of 1 or more steps")
    options = TrackOptions(duration=args.duration, dt=args.dt, alpha=alpha, init=args.init)
    from rich.progress import Progress

    with Progress(transient=True) as bar:
        task = bar.add_task(f"tracking {len(scene.pedestrians)} pedestrians", total=None)
        summary = write_track(scene, options, Path(args.output), animation=not args.no_animation, every=args.every,
                              progress=lambda k, n: bar.update(task, completed=k, total=n))
    con = _console()
    con.print(f"[bold]{scene.name}[/bold]: {summary['steps']} steps of {args.dt:g} s, mean scene coverage "
              f"{100 * summary['mean_scene_coverage']:.1f} % (scene only {100 * summary['scene_only_coverage']:.1f} %), "
              f"{summary['time_s']:.1f} s")
    for p in summary["pedestrians"]:
        con.print(f"  {p['name']}: covered {100 * p['covered_fraction']:.1f} % of the time "
                  f"({100 * p['covered_when_visible']:.1f} % when some camera could see it), {p['handoffs']} hand-offs, "
                  f"Q_p mean {p['mean_qp']:.3f} min {p['min_qp']:.3f}")
    con.print(f"  wrote {args.output}/steps.jsonl, summary.json" + ("" if args.no_animation else ", animation.gif"))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from ptz3d.bench import run_benchmark, run_controller_benchmark

    if args.repeat < 1:
        raise UsageError(f"--repeat: {args.repeat} is below 1; give a number of repeats >= 1")
    if args.render:
        return _bench_render(args)
    if args.acquisition:
        from ptz3d.bench import run_acquisition_benchmark

        res = run_acquisition_benchmark()
        if args.json:
            _print_json(res)
        else:
            _console().print(
                f"{res['scene']}: {res['n_cameras']} cameras, {res['n_roi']} ROI cells, {res['n_pans']} pans, "
                f"{res['n_targets']} targets\n"
                f"  pan masks {res['precompute_ms']:.1f} ms, trajectories {res['targets_ms']:.1f} ms\n"
                f"  hill-climb, {res['steps']} steps: {res['run_ms']:.1f} ms (goal < 2000 ms), {res['ms_per_step']:.3f} ms per step; "
                f"recomputing coverage per candidate {res['reference_ms_per_step']:.1f} ms per step, ratio {res['speedup']:.0f}x")
        return 0
    if args.alul:
        from ptz3d.bench import run_alul_benchmark

        res = run_alul_benchmark(repeat=args.repeat)
        if args.json:
            _print_json(res)
        else:
            _console().print(f"Max-ALUL of a {res['size']}x{res['size']} raster ({res['regions']} uncovered regions): "
                             f"{res['alul_ms']:.3f} ms (goal < 5 ms); one pass per region {res['reference_ms']:.3f} ms, "
                             f"ratio {res['speedup']:.1f}x")
        return 0
    con = _console()
    with con.status("benchmarking (visibility, evaluations)...") if not args.json else contextlib.nullcontext():
        res = run_benchmark(repeat=args.repeat, seed=args.seed, interval=args.interval)
        res["controller"] = run_controller_benchmark(args.method, repeat=max(1, args.repeat // 10), seed=args.seed)
    if args.json:
        _print_json(res)
        return 0
    con.print(f"{res['scene']}: {res['samples']} samples, {res['cameras']} cameras, medians of {res['repeat']} runs")
    con.print(f"  visibility precomputation   {res['visibility_ms']:8.2f} ms   (goal <= 100 ms)")
    for label, r in res["configurations"].items():
        con.print(f"  evaluation, {label:5s} cameras  {r['evaluation_ms']:8.3f} ms   (goal <= 5 ms); "
                  f"without culling {r['unculled_ms']:.3f} ms, ratio {r['speedup']:.1f}x")
    for r in res["controller"]:
        con.print(f"  {r['method']}, {r['iterations']} iterations, interval {r['interval']:g} ({r['samples']} samples), "
                  f"visibility included  {r['solve_ms']:8.1f} ms" + ("   (goal <= 300 ms)" if r["interval"] == 1 else ""))
    return 0


def _bench_render(args: argparse.Namespace) -> int:
    from ptz3d.bench_render import run_render_benchmark

    con = _console()
    try:
        with con.status("benchmarking mesh, rendering and panoramas...") if not args.json else contextlib.nullcontext():
            res = run_render_benchmark(repeat=min(args.repeat, 5))
    except RenderError as err:
        raise UsageError(f"--render: {err}") from None
    if args.json:
        _print_json(res)
        return 0
    w, h = res["resolution"]
    con.print(f"{res['scene']}: {res['triangles']} triangles, {res['samples']} samples, {res['cameras']} cameras, "
              f"{res['backend']}, medians of {res['repeat']} runs")
    con.print(f"  mesh load + heightmap + visibility  {res['prepare_ms']:8.1f} ms   (first in this process {res['prepare_first_ms']:.1f} ms)")
    con.print(f"  one view {w}x{h}                  {res['one_view_ms']:8.1f} ms")
    con.print(f"  all {res['cameras']} views                        {res['all_views_ms']:8.1f} ms   (goal < 1000 ms; "
              f"first in this process, OpenGL start-up included, {res['all_views_first_ms']:.1f} ms)")
    con.print(f"  panorama render {res['pano_width']}x{res['pano_width'] // 2}           {res['pano_render_ms']:8.1f} ms")
    ex = res["extraction"]
    peer = ex.get("py360convert_one_ms") is not None
    con.print(f"  extraction, one view                {ex['ptz3d_one_ms']:8.1f} ms"
              + (f"   py360convert {ex['py360convert_one_ms']:.1f} ms, ratio {ex['one_ratio']:.1f}x" if peer else "   (py360convert not installed)"))
    con.print(f"  extraction, {ex['n_views']} views               {ex['ptz3d_batch_ms']:8.1f} ms"
              + (f"   py360convert {ex['py360convert_batch_ms']:.1f} ms, ratio {ex['batch_ratio']:.1f}x" if peer else ""))
    return 0


# --------------------------------------------------------------------------
# the parser
# --------------------------------------------------------------------------

def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive finite number")
    return v


def build_parser() -> argparse.ArgumentParser:
    from ptz3d.experiments.protocol import KINDS
    from ptz3d.viz import LAYERS

    p = argparse.ArgumentParser(prog="ptz3d", description="Point a network of PTZ cameras so it sees what matters.")
    p.add_argument("--version", action="version", version=f"ptz3d {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scene = sub.add_parser("scene", help="generate or check scene files")
    ssub = scene.add_subparsers(dest="scene_command", required=True, metavar="SUBCOMMAND")
    gen = ssub.add_parser("generate", help="a protocol scene of the papers' simulations (2026 Table 1)")
    gen.add_argument("--kind", choices=KINDS, required=True)
    gen.add_argument("--seed", type=int, required=True)
    gen.add_argument("--cameras", type=int, default=20, help="number of cameras (default 20)")
    gen.add_argument("--interval", type=float, default=1.0, help="sampling step in metres (default 1)")
    gen.add_argument("-o", "--output", required=True, help="scene file to write (.toml or .json)")
    gen.set_defaults(func=cmd_scene_generate)
    chk = ssub.add_parser("check", help="validate a scene file and summarise it")
    chk.add_argument("file")
    chk.add_argument("--json", action="store_true", help="print one JSON object")
    chk.set_defaults(func=cmd_scene_check)

    ev = sub.add_parser("evaluate", help="coverage metrics for the cameras as the file sets them")
    ev.add_argument("file")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.add_argument("--rho-min", type=_positive_float, default=defaults.RHO_MIN, help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    ev.set_defaults(func=cmd_evaluate)

    pl = sub.add_parser("plot", help="top-down figure of a scene and its coverage")
    pl.add_argument("file")
    pl.add_argument("-o", "--output", required=True, help="image to write (.png, .pdf, .svg)")
    pl.add_argument("--layer", choices=LAYERS, default="coverage")
    pl.add_argument("--camera", help="camera whose potential map to show (potential layer; default the first)")
    pl.add_argument("--backend", choices=["egl", "osmesa"], default="egl", help="OpenGL platform of the overview layer's top-down render (default egl, osmesa the fallback)")
    pl.add_argument("--rho-min", type=_positive_float, default=defaults.RHO_MIN, help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    pl.set_defaults(func=cmd_plot)

    from ptz3d.control import CONTROLLERS

    so = sub.add_parser("solve", help="choose every camera's pan, tilt and zoom with one method")
    so.add_argument("file")
    so.add_argument("--method", required=True, help=f"one of: {', '.join(CONTROLLERS)}")
    so.add_argument("--iterations", type=int, default=50, help="iteration limit (default 50)")
    so.add_argument("--seed", type=int, default=0, help="seed of the method's randomness (default 0)")
    so.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a method option, for example --set alpha_g=2 (repeatable)")
    so.add_argument("-o", "--output", help="folder for result.json, scene.toml and map.png")
    so.add_argument("--json", action="store_true", help="print the result as one JSON object")
    so.add_argument("--rho-min", type=_positive_float, default=defaults.RHO_MIN, help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    so.set_defaults(func=cmd_solve)

    co = sub.add_parser("compare", help="solve one scene with several methods, side by side")
    co.add_argument("file")
    co.add_argument("--methods", required=True, help="comma-separated, for example initial,vpf,pq-vpf")
    co.add_argument("--iterations", type=int, default=50)
    co.add_argument("--seed", type=int, default=0)
    co.add_argument("-o", "--output", help="folder for compare.md, compare.json and compare.png")
    co.add_argument("--rho-min", type=_positive_float, default=defaults.RHO_MIN)
    co.set_defaults(func=cmd_compare)

    re_ = sub.add_parser("render", help="render what every camera sees (offscreen, pyrender)")
    re_.add_argument("file")
    re_.add_argument("--result", help="a result.json of ptz3d solve: render its pan, tilt and zoom")
    re_.add_argument("-o", "--output", required=True, help="folder for <camera>.png (and <camera>.depth.npy)")
    re_.add_argument("--depth", action="store_true", help="also write depth (float32 metres along the optical axis, NaN where nothing was hit)")
    re_.add_argument("--segmentation", action="store_true", help="also write <camera>.seg.png: 0 nothing, 1 ground, 2 building, 3 pedestrian")
    re_.add_argument("--backend", choices=["egl", "osmesa"], default="egl", help="OpenGL platform to try first (default egl; the other is the fallback)")
    re_.set_defaults(func=cmd_render)

    from ptz3d.cli_pano import add_parsers as add_pano_parsers

    add_pano_parsers(sub)

    from ptz3d.experiments.pedestrians import add_parser as add_pedestrian_experiment
    from ptz3d.experiments.scene_coverage import add_parser as add_experiment_parser

    from ptz3d.experiments.acquisition import add_parser as add_acquisition_experiment

    experiments = add_experiment_parser(sub)
    add_pedestrian_experiment(experiments)
    add_acquisition_experiment(experiments)

    al = sub.add_parser("alul", help="ALUL of the region of interest's uncovered regions, and what no pan can ever see")
    al.add_argument("file")
    al.add_argument("--result", help="a result.json of ptz3d solve: its pan, tilt and zoom")
    al.add_argument("--pan-step", type=_positive_float, default=10.0, help="pan sweep step for the visible cells, degrees (default 10)")
    al.add_argument("--json", action="store_true", help="print one JSON object")
    al.add_argument("--rho-min", type=_positive_float, default=defaults.RHO_MIN)
    al.set_defaults(func=cmd_alul)

    tr = sub.add_parser("track", help="follow the scene's walking pedestrians over time, with camera hand-off")
    tr.add_argument("file")
    tr.add_argument("--duration", type=_positive_float, required=True, help="seconds to simulate")
    tr.add_argument("--dt", type=_positive_float, default=1.0, help="time step in seconds (default 1)")
    tr.add_argument("--alpha", default="1,1,5", help="alpha_g,alpha_q,alpha_p (default 1,1,5 as in the paper's Appendix E)")
    tr.add_argument("--init", choices=["camera", "current"], default="camera",
                    help="first step's scene coverage: the papers' random start (default) or the cameras as the file sets them")
    tr.add_argument("--every", type=int, default=1, help="animation frame every N steps (default 1)")
    tr.add_argument("--no-animation", action="store_true", help="skip animation.gif")
    tr.add_argument("-o", "--output", required=True, help="folder for steps.jsonl, summary.json and animation.gif")
    tr.set_defaults(func=cmd_track)

    be = sub.add_parser("bench", help="time visibility and one evaluation on a protocol scene")
    be.add_argument("--repeat", type=int, default=50, help="runs per median (default 50)")
    be.add_argument("--seed", type=int, default=0)
    be.add_argument("--interval", type=_positive_float, default=1.0)
    be.add_argument("--method", default="pq-vpf", choices=list(CONTROLLERS), help="controller timed end to end (default pq-vpf)")
    be.add_argument("--render", action="store_true", help="instead: mesh, rendering and panorama extraction on the sample intersection")
    be.add_argument("--alul", action="store_true", help="instead: Max-ALUL of a 100 x 100 raster")
    be.add_argument("--acquisition", action="store_true", help="instead: a 1,000-step hill-climb with the campus's five cameras")
    be.add_argument("--json", action="store_true", help="print one JSON object")
    be.set_defaults(func=cmd_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, BudgetError, UsageError) as err:
        print(f"ptz3d: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        where = err.filename or "output"
        print(f"ptz3d: error: {where}: {err.strerror or err}; check the path and its permissions", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
