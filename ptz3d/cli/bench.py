"""``ptz3d bench``: time visibility, evaluation and a controller (or rendering, ALUL, acquisition) in one run."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path

from ptz3d.cli.common import console, non_negative_int, output_folder, positive_float, positive_int, print_json
from ptz3d.files.results import to_jsonable
from ptz3d.errors import RenderError, UsageError


def cmd_bench(args: argparse.Namespace) -> int:
    from ptz3d.bench.core import run_benchmark, run_controller_benchmark

    if args.repeat < 1:
        raise UsageError(f"--repeat: {args.repeat} is below 1; give a number of repeats >= 1")
    if args.render:
        return _bench_render(args)
    if args.serve_load:
        return _bench_serve_load(args)
    if args.serve:
        return _bench_serve(args)
    if args.scale:
        return _bench_scale(args)
    if args.acquisition:
        from ptz3d.bench.core import run_acquisition_benchmark

        res = run_acquisition_benchmark()
        if args.json:
            print_json(res)
        else:
            console().print(
                f"{res['scene']}: {res['n_cameras']} cameras, {res['n_roi']} ROI cells, {res['n_pans']} pans, "
                f"{res['n_targets']} targets\n"
                f"  pan masks {res['precompute_ms']:.1f} ms, trajectories {res['targets_ms']:.1f} ms\n"
                f"  hill-climb, {res['steps']} steps: {res['run_ms']:.1f} ms (goal < 2000 ms), {res['ms_per_step']:.3f} ms per step; "
                f"recomputing coverage per candidate {res['reference_ms_per_step']:.1f} ms per step, ratio {res['speedup']:.0f}x")
        return 0
    if args.alul:
        from ptz3d.bench.core import run_alul_benchmark

        res = run_alul_benchmark(repeat=args.repeat)
        if args.json:
            print_json(res)
        else:
            console().print(f"Max-ALUL of a {res['size']}x{res['size']} raster ({res['regions']} uncovered regions): "
                             f"{res['alul_ms']:.3f} ms (goal < 5 ms); one pass per region {res['reference_ms']:.3f} ms, "
                             f"ratio {res['speedup']:.1f}x")
        return 0
    con = console()
    with con.status("step 1/2: visibility and evaluations...") if not args.json else contextlib.nullcontext() as status:
        from ptz3d import budget
        from ptz3d.experiments.protocol import SIZE

        budget.check_samples((SIZE, SIZE), args.interval, field="--interval")  # before the scene is generated
        res = run_benchmark(repeat=args.repeat, seed=args.seed, interval=args.interval)
        if status is not None:
            status.update(f"step 2/2: solving with {args.method}...")
        res["controller"] = run_controller_benchmark(args.method, repeat=max(1, args.repeat // 10), seed=args.seed)
    if args.json:
        print_json(res)
        return 0
    con.print(f"{res['scene']}: {res['samples']} samples, {res['cameras']} cameras, medians of {res['repeat']} runs")
    for label, r in res["configurations"].items():
        con.print(f"  evaluation, {label:5s} cameras, cold cache (its line of sight cast first)  {r['cold_evaluation_ms']:8.3f} ms")
    for label, r in res["configurations"].items():
        con.print(f"  evaluation, {label:5s} cameras  {r['evaluation_ms']:8.3f} ms   (goal <= 5 ms); "
                  f"without culling {r['unculled_ms']:.3f} ms, ratio {r['speedup']:.1f}x")
    con.print(f"  plain evaluation (every camera's line of sight cast to every sample in range, no culling, no cache) "
              f"{res['plain_evaluation_ms']:8.2f} ms")
    for r in res["controller"]:
        con.print(f"  {r['method']}, {r['iterations']} iterations, interval {r['interval']:g} ({r['samples']} samples), "
                  f"site included  {r['solve_ms']:8.1f} ms" + ("   (goal <= 300 ms)" if r["interval"] == 1 else ""))
    first = res["controller"][0]
    if first["interval"] == res["interval"]:
        ratio = first["solve_ms"] / (first["iterations"] * res["plain_evaluation_ms"])
        con.print(f"  {first['method']} at {first['iterations']} iterations / {first['iterations']} plain evaluations: "
                  f"{ratio:.2f}   (goal <= 0.5)")
    return 0


def _bench_scale(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from ptz3d.bench.scale import run_scale_benchmark, scale_table
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.files.output_set import output_set

    try:
        sizes = tuple(float(v) for v in args.sizes.split(","))
    except ValueError:
        sizes = ()
    if not sizes or not all(50.0 <= s <= 5000.0 for s in sizes):
        raise UsageError(f"--sizes: {args.sizes!r} is not a list of city sides in metres (50 to 5000); write for example --sizes 250,500,1000")
    if args.baseline is not None and not (Path(args.baseline) / "ptz3d" / "__init__.py").is_file():
        raise UsageError(f"--baseline: {args.baseline} holds no ptz3d package; give a checkout of an earlier ptz3d (git worktree add DIR COMMIT)")
    with Progress(transient=True, disable=args.json) as bar:
        # Two parts per city (in its process, then its solve commands), the evaluations in turn, the baseline.
        task = bar.add_task("scale benchmark", total=2 * len(sizes) + 1 + (args.baseline is not None))
        started = []

        def progress(what: str) -> None:
            # Called as each part starts: the one before it is done.
            bar.update(task, description=what, advance=1 if started else 0)
            started.append(what)

        res = run_scale_benchmark(sizes, seed=args.seed, iterations=args.iterations, baseline=args.baseline,
                                  progress=progress)
    table = scale_table(res)
    if args.output:
        command = "ptz3d bench --scale " + " ".join(
            f"--{k} {v}" for k, v in (("sizes", args.sizes), ("seed", args.seed), ("iterations", args.iterations),
                                      ("baseline", args.baseline)) if v is not None) + f" -o {args.output}"
        with output_set(args.output, "bench-scale") as out:  # both files, or neither
            atomic_write_text(out / "scale.json", json.dumps(to_jsonable(res | {"command": command}), indent=2) + "\n")
            atomic_write_text(out / "scale.md", f"# Scale benchmark\n\n```bash\n{command}\n```\n\n{table}\n")
    if args.json:
        print_json(res)
        return 0
    print(table)
    if args.output:
        print(f"wrote {args.output}/scale.md, scale.json")
    return 0


def _bench_serve(args: argparse.Namespace) -> int:
    from ptz3d.bench.serve import run_serve_benchmark

    con = console()
    try:
        with con.status("timing the web tool's slider moves and views...") if not args.json else contextlib.nullcontext():
            res = run_serve_benchmark(repeat=min(args.repeat, 30), seed=args.seed)
    except RenderError as err:
        raise UsageError(f"--serve: {err}") from None
    if args.json:
        print_json(res)
        return 0
    for label, r in res["scenes"].items():
        con.print(f"{label}: {r['samples']} samples, {r['cameras']} cameras, medians of {r['repeat']} runs")
        rows = [
            ("slider move (one camera's coverage, the metrics, its footprint)", f"{r['move_ms']:8.2f} ms",
             f"goal <= {res['move_goal_ms']:g} ms"),
            ("the same move on the page (tiles, frustum, footprint, metrics)", f"{r['page_move_ms']:8.2f} ms", ""),
            ("one full evaluation of the same pointing", f"{r['full_evaluation_ms']:8.2f} ms", f"ratio {r['ratio']:.1f}x"),
            ("preview camera view", f"{r['view_ms']:8.1f} ms", f"goal <= {res['view_goal_ms']:g} ms"),
            (f"sample colours sent per move ({r['tiles']} tiles)", f"{r['colour_bytes_per_move'] / 1e3:8.1f} kB",
             f"all samples {r['colour_bytes_all_samples'] / 1e3:.1f} kB"),
        ]
        for what, value, note in rows:
            con.print(f"  {what:<66}{value}   {note}".rstrip())
    return 0


def _bench_serve_load(args: argparse.Namespace) -> int:
    import shlex
    import sys

    from ptz3d.bench.serve_load import load_markdown, run_serve_load
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.files.output_set import output_set

    con = console()
    res = run_serve_load(clients=args.clients, duration=args.duration, flood_s=args.flood_duration, seed=args.seed,
                         views=not args.no_views, progress=(lambda text: None) if args.json else con.print)
    command = "ptz3d " + shlex.join(sys.argv[1:])
    if args.output:
        with output_set(args.output, "bench-serve-load") as out:  # both files, or neither
            atomic_write_text(out / "serve_load.json", json.dumps(to_jsonable(res | {"command": command}), indent=2) + "\n")
            atomic_write_text(out / "serve_load.md", load_markdown(res, command))
    if args.json:
        print_json(res)
        return 0
    for goal, met in res["goals"].items():
        con.print(f"  {goal:<52} {'met' if met else 'MISSED'}")
    if args.output:
        con.print(f"wrote {args.output}/serve_load.md, serve_load.json")
    return 0


def _bench_render(args: argparse.Namespace) -> int:
    from ptz3d.bench.render import run_render_benchmark

    con = console()
    try:
        with con.status("benchmarking mesh, rendering and panoramas...") if not args.json else contextlib.nullcontext():
            res = run_render_benchmark(repeat=min(args.repeat, 5))
    except RenderError as err:
        raise UsageError(f"--render: {err}") from None
    if args.json:
        print_json(res)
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


def add_parser(sub) -> None:
    """Add ``bench`` to the ``ptz3d`` subcommands."""
    from ptz3d.control import CONTROLLERS

    be = sub.add_parser("bench", help="time visibility and one evaluation on a protocol scene")
    be.add_argument("--repeat", type=positive_int, default=50, help="runs per median (default 50)")
    be.add_argument("--seed", type=non_negative_int, default=0)
    be.add_argument("--interval", type=positive_float, default=1.0)
    be.add_argument("--method", default="pq-vpf", choices=list(CONTROLLERS), help="controller timed end to end (default pq-vpf)")
    be.add_argument("--render", action="store_true", help="instead: mesh, rendering and panorama extraction on the sample intersection")
    be.add_argument("--serve", action="store_true", help="instead: ptz3d serve's slider moves and preview views, against a full evaluation")
    be.add_argument("--serve-load", action="store_true",
                    help="instead: ptz3d serve with many websocket clients moving sliders, one flooding, one leaving mid-solve")
    be.add_argument("--clients", type=positive_int, default=20, help="--serve-load: clients (default 20)")
    be.add_argument("--duration", type=positive_float, default=60.0, help="--serve-load: seconds of the load phase (default 60)")
    be.add_argument("--flood-duration", type=positive_float, default=20.0,
                    help="--serve-load: seconds of the phase with a client sending 1,000 moves a second (default 20)")
    be.add_argument("--no-views", action="store_true", help="--serve-load: the page without its camera view")
    be.add_argument("--alul", action="store_true", help="instead: Max-ALUL of a 100 x 100 raster")
    be.add_argument("--acquisition", action="store_true", help="instead: a 1,000-step hill-climb with the campus's five cameras")
    be.add_argument("--scale", action="store_true",
                    help="instead: box cities of 250 m to 2 km (site set-up, evaluation beside its rays, pq-vpf, ptz3d solve by method and by tiles, peak memory)")
    be.add_argument("--sizes", default="250,500,1000,2000", help="--scale: city sides in metres (default 250,500,1000,2000)")
    be.add_argument("--iterations", type=non_negative_int, default=50, help="--scale: pq-vpf iterations (default 50)")
    be.add_argument("--baseline", help="--scale: a checkout of an earlier ptz3d; times its `ptz3d evaluate` of the 300 m city beside this one")
    be.add_argument("-o", "--output", type=output_folder,
                    help="--scale: folder for scale.md and scale.json; --serve-load: for serve_load.md and serve_load.json")
    be.add_argument("--json", action="store_true", help="print one JSON object")
    be.set_defaults(func=cmd_bench)
