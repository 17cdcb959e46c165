"""``ptz3d solve`` and ``ptz3d compare``: choose every camera's pan, tilt and zoom with one method, or several side by side."""

from __future__ import annotations

import argparse
import json

from ptz3d import defaults
from ptz3d.cli.common import (
    add_boxes_argument, box_source, console, load, load_site, non_negative_int, output_folder, parse_options, positive_float,
)
from ptz3d.errors import UsageError


# Sizes and timings of a method's model: in result.json's extra, not printed (a user does not act on them).
INTERNAL_EXTRA = frozenset({"poses", "candidates", "nonzeros_raw", "nonzeros", "samples_coverable", "sample_classes",
                            "build_s", "solve_s", "nodes", "variables", "constraints", "bound_source",
                            "candidate_builds", "candidate_peak_bytes", "tiles", "tile_passes"})


def check_method(method: str, options: dict) -> None:
    """A bad method or option is a usage error, found before the site is built."""
    from ptz3d.control import CONTROLLERS, options_for

    if method not in CONTROLLERS:
        raise UsageError(f"--method: unknown method {method!r}; use one of: {', '.join(CONTROLLERS)}")
    try:
        options_for(method, **options)
    except (TypeError, ValueError) as err:
        raise UsageError(f"--set: {err}") from None


def _solve(site, method: str, options: dict, status: str | None = None, box_source=None):
    """Run one controller on the site's installed cameras, with a bar of its iterations."""
    from ptz3d.cli.common import progress_bar
    from ptz3d.control import Problem, solve

    with progress_bar(status or f"solving with {method}", options.get("iterations")) as update:
        problem = Problem(site, box_source=box_source)
        return problem, solve(problem, method, progress=lambda k, cameras: update(k), **options)


def _plan(scene, method: str, tiles_arg: str, options: dict, rho_min: float):
    """The tiles of ``--tiles``, refused before the site is built when the method or the count cannot be tiled."""
    from ptz3d.control import options_for
    from ptz3d.tiling import METHOD, TilingError, plan_tiles

    if method != METHOD:
        raise UsageError(f"--tiles: only {METHOD} solves by tiles (each tile's cameras moved, its halo's held); "
                         f"use --method {METHOD}, or drop --tiles")
    if tiles_arg != "auto" and not (tiles_arg.isdigit() and int(tiles_arg) > 0):
        raise UsageError(f"--tiles {tiles_arg}: give auto or a positive whole number of tiles, for example --tiles 4")
    try:
        return plan_tiles(scene, "auto" if tiles_arg == "auto" else int(tiles_arg), options_for(method, **options),
                          rho_min)
    except TilingError as err:
        raise UsageError(str(err)) from None


def _solve_tiled(site, scene_file, tiles, options: dict, rho_min: float, dask: str | None):
    """Solve by tiles (on Dask with ``dask``), then score the merged cameras on the whole site."""
    import contextlib
    import time

    from ptz3d.cli.common import progress_bar
    from ptz3d.control import Problem, options_for
    from ptz3d.control.base import finish, history_entry
    from ptz3d.tiling import METHOD, ROUNDS, TilingError, dask_client, solve_tiled

    started = time.perf_counter()
    try:
        client = dask_client(dask) if dask is not None else None
    except TilingError as err:
        raise UsageError(str(err)) from None
    with contextlib.ExitStack() as stack:
        if client is not None:
            stack.enter_context(client)
            if client.cluster is not None:
                stack.enter_context(client.cluster)
        with progress_bar(f"solving {len(tiles)} tiles with {METHOD}", ROUNDS * len(tiles), unit="tile run") as update:
            try:
                tiled = solve_tiled(scene_file, site.scene, tiles, options, rho_min, client,
                                    progress=lambda done, total: update(done))
            except Exception as err:
                if client is None:
                    raise
                raise RuntimeError(f"a tile failed on its Dask worker after its retries ({type(err).__name__}: "
                                   f"{err}); nothing was written") from None
    problem = Problem(site, tiled.cameras)
    cov = problem.coverage(tiled.cameras)              # the whole site's, once: the history's last entry and the result
    history = [history_entry(problem.with_cameras(site.cameras), 0, site.cameras),
               history_entry(problem, 1, tiled.cameras, cov=cov)]
    result = finish(METHOD, problem, tiled.cameras, history, started, options_for(METHOD, **options), tiled.passes,
                    cov=cov, tiles=len(tiles), tile_passes=tiled.passes)
    return problem, result, tiled


SHOWN_REQUIREMENTS = 8     # requirements named on the summary line; a city's crossings are hundreds


def cmd_solve(args: argparse.Namespace) -> int:
    from ptz3d import viz
    from ptz3d.files.output_set import output_set
    from ptz3d.files.results import result_document, to_jsonable, versions, write_result
    from ptz3d.files.scene_writer import write_scene

    scene = load(args.file)
    options = parse_options(args.set) | {"iterations": args.iterations, "seed": args.seed}
    check_method(args.method, options)
    if args.boxes != "analytic" and args.method != "pq-vpf":
        raise UsageError(f"--boxes {args.boxes}: only pq-vpf's pedestrian stage reads measured boxes; "
                         "use --method pq-vpf or drop --boxes")
    if args.dask is not None and args.tiles is None:
        raise UsageError("--dask: runs the tiles of a tiled solve; add --tiles auto (or a number of tiles)")
    if args.tiles is not None:
        tiles = _plan(scene, args.method, args.tiles, options, args.rho_min)
    site = load_site(scene, args.rho_min)
    if args.tiles is not None:
        problem, result, tiled = _solve_tiled(site, args.file, tiles, options, args.rho_min, args.dask)
    else:
        source = box_source(args.boxes, site)
        problem, result = _solve(site, args.method, options, box_source=source)
    scores = problem.site_scores(result.cameras, result.coverage)
    doc = to_jsonable(result_document(result.to_dict(), scores, args.file, versions()))
    if args.tiles is not None:
        doc["tiles"] = to_jsonable(tiled.section())
    if args.boxes != "analytic":
        from ptz3d.render.sources import source_tally

        doc["boxes"] = args.boxes
        if source_tally(source) is not None:
            doc["detector"] = to_jsonable(source_tally(source))
    if args.output:
        solved = scene.with_cameras(result.cameras)
        with output_set(args.output, "solve") as out:  # all three files (and the scene's own), or none
            write_result(out / "result.json", doc)
            fig = viz.coverage_figure(solved, problem.grid, result.coverage, f"{scene.name}: {args.method}",
                                      evaluation=result.evaluation)
            viz.save_figure(fig, out / "map.png")
            try:  # last: a file of the scene's that would land on result.json or map.png is refused
                write_scene(solved, out / "scene.toml", folder=args.output)
            except ValueError as err:
                raise UsageError(f"-o: {err}") from None
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    ev = result.evaluation
    con = console()
    con.print(f"[bold]{scene.name}[/bold] solved with {args.method} in {result.time_s:.2f} s ({result.iterations} iterations)")
    con.print(f"  coverage {100 * ev.coverage:6.2f} %   overlap {100 * ev.overlap:6.2f} %   rho {ev.rho:.4f}"
              + (f"   targets {ev.target_successes}/{ev.targets}" if ev.targets else ""))
    if not result.requirements.implicit:
        rows = doc["requirements"]
        shown = rows if len(rows) <= SHOWN_REQUIREMENTS else sorted(rows, key=lambda r: r["share"])[:SHOWN_REQUIREMENTS]
        more = (f"; {len(rows) - len(shown)} more (result.json has them all)" if len(shown) < len(rows) else "")
        lowest = " the lowest" if more else ""
        con.print(f"  requirement score {doc['requirement_score']:.4f}, {sum(r['met'] for r in rows)} of {len(rows)} met;{lowest} "
                  + ", ".join(f"{r['name']} {100 * r['share']:.1f} %{'' if r['met'] else ' (not met)'}" for r in shown)
                  + more)
    for key, value in result.extra.items():
        if isinstance(value, (int, float, str, bool)) and key not in INTERNAL_EXTRA:
            con.print(f"  {key}: {value}")
    if "tiles" in doc:
        t = doc["tiles"]
        slowest = max(r["time_s"] for r in t["runs"])
        con.print(f"  {t['count']} tiles in {t['passes']} passes on {len(t['workers'])} worker(s), "
                  f"{t['time_s']:.1f} s; the slowest tile run {slowest:.1f} s")
    if args.output:
        con.print(f"  wrote {args.output}/result.json, scene.toml (with the files it names), map.png")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from ptz3d import viz
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.files.output_set import output_set

    scene = load(args.file)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not methods:
        raise UsageError("--methods: no method given; write for example --methods initial,vpf,pq-vpf")
    options = {"iterations": args.iterations, "seed": args.seed}
    for m in methods:
        check_method(m, options)
    site = load_site(scene, args.rho_min)
    rows, panels = [], []
    problem = None
    for m in methods:
        problem, result = _solve(site, m, options, f"solving with {m} (method {len(rows) + 1}/{len(methods)})")
        ev = result.evaluation
        rows.append({"method": m, "requirement_score": result.requirements.score, "coverage": ev.coverage,
                     "overlap": ev.overlap, "rho": ev.rho,
                     "target_successes": ev.target_successes, "targets": ev.targets, "time_s": result.time_s,
                     "iterations": result.iterations})
        panels.append((m, result.coverage, result.cameras, ev))
    table = compare_table(rows)
    print(table)
    if args.output:
        with output_set(args.output, "compare") as out:
            atomic_write_text(out / "compare.md", f"# {scene.name}\n\n{table}\n")
            atomic_write_text(out / "compare.json", json.dumps(rows, indent=2) + "\n")
            viz.save_figure(viz.comparison_figure(scene, problem.grid, panels),
                            out / "compare.png")
        print(f"wrote {args.output}/compare.md, compare.json, compare.png")
    return 0


def compare_table(rows: list[dict]) -> str:
    """A Markdown table of methods: requirement score, coverage, overlap, rho, target successes, time."""
    lines = ["| method | requirement score | coverage | overlap | rho | targets | time (s) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        targets = f"{r['target_successes']}/{r['targets']}" if r["targets"] else "-"
        lines.append(f"| {r['method']} | {r['requirement_score']:.4f} | {100 * r['coverage']:.2f} % | {100 * r['overlap']:.2f} % "
                     f"| {r['rho']:.4f} | {targets} | {r['time_s']:.2f} |")
    return "\n".join(lines)


def add_parser(sub) -> None:
    """Add ``solve`` and ``compare`` to the ``ptz3d`` subcommands."""
    from ptz3d.control import CONTROLLERS, DEFAULT_METHOD

    so = sub.add_parser("solve", help="choose every camera's pan, tilt and zoom with one method")
    so.add_argument("file")
    so.add_argument("--method", default=DEFAULT_METHOD, help=f"one of: {', '.join(CONTROLLERS)} (default {DEFAULT_METHOD})")
    so.add_argument("--iterations", type=non_negative_int, default=50, help="iteration limit (default 50)")
    so.add_argument("--seed", type=non_negative_int, default=0, help="seed of the method's randomness, 0 or more (default 0)")
    so.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a method option, for example --set alpha_g=2 (repeatable)")
    add_boxes_argument(so)
    so.add_argument("-o", "--output", type=output_folder, help="folder for result.json, scene.toml and map.png")
    so.add_argument("--json", action="store_true", help="print the result as one JSON object")
    so.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN, help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    so.add_argument("--tiles", metavar="auto|N", help="solve by tiles (local-search): auto, or about N tiles")
    so.add_argument("--dask", metavar="local[:WORKERS]|ADDRESS",
                    help="run the tiles on Dask: a local cluster of WORKERS processes, or the scheduler at ADDRESS")
    so.set_defaults(func=cmd_solve)

    co = sub.add_parser("compare", help="solve one scene with several methods, side by side")
    co.add_argument("file")
    co.add_argument("--methods", required=True, help="comma-separated, for example initial,vpf,pq-vpf")
    co.add_argument("--iterations", type=non_negative_int, default=50)
    co.add_argument("--seed", type=non_negative_int, default=0)
    co.add_argument("-o", "--output", type=output_folder, help="folder for compare.md, compare.json and compare.png")
    co.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN)
    co.set_defaults(func=cmd_compare)
