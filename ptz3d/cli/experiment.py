"""``ptz3d experiment scene-coverage|pedestrians|acquisition|requirements``: the papers' experiments, from the command line.

Each command checks its values (a bad one is a one-line
:class:`~ptz3d.errors.UsageError`), then calls the experiment's plain runner
in :mod:`ptz3d.experiments` and prints its tables.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from ptz3d.cli.common import non_negative_int, output_folder, parse_options, positive_float, positive_int, print_json
from ptz3d.control import options_for
from ptz3d.errors import UsageError
from ptz3d.experiments import acquisition, pedestrians
from ptz3d.experiments.protocol import KINDS, N_CAMERAS, SIZE
from ptz3d.experiments.scene_coverage import (DEFAULT_METHODS, check_kinds, check_methods, run_alpha_sweep,
                                              run_runtime_table, run_scene_coverage, scene_coverage_files, summarise)


def add_parser(sub) -> None:
    """Add ``experiment`` (scene-coverage, pedestrians, acquisition, requirements) to the ``ptz3d`` subcommands."""
    exp = sub.add_parser("experiment", help="reproduce the papers' experiments: runs, tables and figures")
    esub = exp.add_subparsers(dest="experiment", required=True, metavar="EXPERIMENT")
    sc = esub.add_parser(
        "scene-coverage", help="2026 paper section 4.1: every method on the protocol scenes (Table 2, Figures 4-6)",
        description="Run every method on every protocol scene and write OUT/runs.csv, OUT/tables.md and the figures.")
    sc.add_argument("--kinds", default=",".join(KINDS), help=f"comma-separated scene kinds (default {','.join(KINDS)})")
    sc.add_argument("--seeds", type=int, default=20, help="scenes per kind: seeds 0..N-1 (default 20)")
    sc.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                    help=f"comma-separated methods, in table order (default {','.join(DEFAULT_METHODS)})")
    sc.add_argument("--iterations", type=int, default=50, help="iterations of every method (default 50)")
    sc.add_argument("--interval", type=float, default=1.0, help="sampling step in metres (default 1)")
    sc.add_argument("--size", type=float, default=SIZE, help=f"ROI side in metres (default {SIZE:g})")
    sc.add_argument("--cameras", type=int, default=N_CAMERAS, help=f"cameras per scene (default {N_CAMERAS})")
    sc.add_argument("--workers", type=int, default=1, help="worker processes, one scene each at a time (default 1)")
    sc.add_argument("--dask", metavar="ADDRESS", help="run the scenes on the Dask scheduler at ADDRESS instead")
    sc.add_argument("-o", "--output", required=True, type=output_folder, metavar="OUT", help="folder for runs.csv, tables.md and figures")
    sc.add_argument("--runtime", action="store_true", help="also write Table D1 (runtime.md, runtime.csv) at intervals 1-4")
    sc.add_argument("--alpha-sweep", action="store_true", help="also write Figure C1 (alpha_sweep.csv, alpha_sweep.png)")
    sc.add_argument("--set", action="append", default=[], metavar="METHOD.KEY=VALUE",
                    help="an option of one method, for example --set milp.time_limit=20 (repeatable)")
    sc.add_argument("--json", action="store_true", help="print one JSON summary object")
    sc.set_defaults(func=cmd_experiment_scene_coverage)
    _add_pedestrians(esub)
    _add_acquisition(esub)
    _add_requirements(esub)


def _add_pedestrians(esub) -> None:
    """Add ``pedestrians`` to the ``experiment`` command's sub-parsers."""
    pe = esub.add_parser("pedestrians", help="2026 paper section 4.2 and Appendix E: static pedestrians, crowds, tracking",
                         description="Run the pedestrian experiments and write their tables, figures and tracking logs.")
    pe.add_argument("--parts", default=",".join(pedestrians.PARTS), help=f"comma-separated parts (default {','.join(pedestrians.PARTS)})")
    pe.add_argument("--reduced", action="store_true", help="small sizes and few iterations (what the tests run)")
    pe.add_argument("--boxes", default=",".join(pedestrians.BOX_KINDS),
                    help=f"comma-separated box sources of the static and tracking parts (default {','.join(pedestrians.BOX_KINDS)})")
    pe.add_argument("-o", "--output", required=True, type=output_folder, metavar="OUT", help="folder for static/, crowds/ and tracking/")
    pe.set_defaults(func=cmd_experiment_pedestrians)


def _add_requirements(esub) -> None:
    """Add ``requirements`` to the ``experiment`` command's sub-parsers."""
    rq = esub.add_parser("requirements", help="operational requirements as the objective: local-search against today's "
                         "pointing, greedy and pq-vpf on the intersection and the protocol scenes with zones")
    rq.add_argument("--kinds", default=",".join(KINDS), help=f"comma-separated protocol scene kinds (default {','.join(KINDS)})")
    rq.add_argument("--seeds", type=non_negative_int, default=5, help="protocol scenes per kind: seeds 0..N-1 (default 5)")
    rq.add_argument("--no-intersection", action="store_true", help="leave out the bundled intersection")
    rq.add_argument("--iterations", type=int, default=50, help="iterations of every method (default 50)")
    rq.add_argument("--repeats", type=positive_int, default=1, help="runs of every method per scene, the least time kept (default 1)")
    rq.add_argument("-o", "--output", required=True, type=output_folder, metavar="OUT", help="folder for runs.csv, tables.md and scores.png")
    rq.set_defaults(func=cmd_experiment_requirements)


def cmd_experiment_requirements(args: argparse.Namespace) -> int:
    """``ptz3d experiment requirements``: every method scored under the scenes' requirements."""
    from rich.progress import Progress

    from ptz3d.experiments import requirements
    from ptz3d.files.output_set import output_set

    kinds = _kinds(args.kinds)
    if args.iterations < 1:
        raise UsageError(f"--iterations: {args.iterations} is below 1; give at least 1")
    scenes = requirements.requirement_scenes(kinds, args.seeds, intersection=not args.no_intersection)
    if not scenes:
        raise UsageError("--seeds 0 with --no-intersection leaves no scene; give --seeds 1 or more")
    out = Path(args.output)
    with Progress(transient=True) as bar, output_set(out, "experiment-requirements") as stage:
        task = bar.add_task(f"{len(scenes)} scenes", total=len(scenes))
        rows = requirements.run_requirements(stage, scenes, iterations=args.iterations, repeats=args.repeats,
                                             progress=lambda k, n: bar.update(task, completed=k))
    print(requirements.goal_table(rows))
    print(f"wrote {out}/runs.csv, tables.md, scores.png")
    return 0


def _add_acquisition(esub) -> None:
    """Add ``acquisition`` to the ``experiment`` command's sub-parsers."""
    ac = esub.add_parser("acquisition", help="ALUL paper: static and panning camera sets on the campus (Tables I-IV, Figures 2-5)")
    ac.add_argument("--scene", default=str(acquisition.CAMPUS), help="scene with cameras named A-E and an ROI (default the bundled campus)")
    ac.add_argument("--sets", default=",".join(acquisition.TABLE_I_SETS), help=f"camera sets (default {','.join(acquisition.TABLE_I_SETS)})")
    ac.add_argument("--steps", type=int, default=1000, help="time steps per run (default 1000)")
    ac.add_argument("--targets", type=int, default=100, help="targets per run (default 100)")
    ac.add_argument("--pan-step", type=positive_float, default=10.0, help="pan increment in degrees (default 10)")
    ac.add_argument("--seed", type=non_negative_int, default=0, help="seed of the targets' trajectories, 0 or more (default 0)")
    ac.add_argument("--workers", type=int, default=1, help="processes, one camera set each (default 1)")
    ac.add_argument("-o", "--output", required=True, type=output_folder, metavar="OUT",
                    help="folder for tables.md, runs.csv, results.json and alul_per_step.png")
    ac.set_defaults(func=cmd_experiment_acquisition)


# --------------------------------------------------------------------------
# ptz3d experiment scene-coverage
# --------------------------------------------------------------------------

def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _kinds(text: str) -> tuple[str, ...]:
    """The ``--kinds`` of a command, checked: a bad one is a usage error."""
    try:
        return check_kinds(_names(text))
    except ValueError as err:
        raise UsageError(f"--kinds: {err} (comma-separated)") from None


def _importable(method: str) -> bool:
    """Whether a method's module imports (its options are checked elsewhere)."""
    try:
        options_for(method)
    except ImportError:
        return False
    except Exception:
        return True
    return True


def cmd_experiment_scene_coverage(args: argparse.Namespace) -> int:
    """``ptz3d experiment scene-coverage``; bad values raise a one-line :class:`~ptz3d.errors.UsageError`."""
    method_options: dict[str, dict[str, Any]] = {}
    for key, value in parse_options(args.set).items():
        method, dot, option = key.partition(".")
        if not dot or not option:
            raise UsageError(f"--set: {key!r} does not name METHOD.KEY; write for example --set milp.time_limit=20")
        method_options.setdefault(method, {})[option] = value
    kinds = _kinds(args.kinds)
    if args.seeds < 1:
        raise UsageError(f"--seeds: {args.seeds} is below 1; give the number of scenes per kind (seeds 0..N-1), at least 1")
    if args.workers < 1:
        raise UsageError(f"--workers: {args.workers} is below 1; give the number of worker processes, at least 1")
    if args.dask is not None and args.workers != 1:
        raise UsageError("--workers: cannot be combined with --dask (the Dask cluster sets the parallelism); drop one")
    if args.iterations < 1:
        raise UsageError(f"--iterations: {args.iterations} is below 1; give at least 1")
    for flag, value in (("--interval", args.interval), ("--size", args.size)):
        if not (value > 0 and math.isfinite(value)):
            raise UsageError(f"{flag}: {value} is not a positive finite number; give metres > 0")
    if args.cameras < 1:
        raise UsageError(f"--cameras: {args.cameras} is below 1; give at least 1 camera")
    try:
        methods = check_methods(_names(args.methods), method_options, iterations=args.iterations)
    except (ValueError, TypeError) as err:
        raise UsageError(f"--methods: {err} (comma-separated)") from None
    except ImportError as err:
        bad = next((m for m in _names(args.methods) if not _importable(m)), "?")
        raise UsageError(f"--methods: method {bad!r} cannot be loaded ({err}); leave it out of --methods") from None
    if args.alpha_sweep and not _importable("pq-vpf"):
        raise UsageError("--alpha-sweep: method 'pq-vpf' cannot be loaded; leave --alpha-sweep out")
    from ptz3d import budget

    # Every worker holds one scene's site: each gets its share of the budget.
    share = budget.memory_budget() // (args.workers if args.dask is None else 1)
    budget.check_cameras(args.cameras, field="--cameras")
    budget.check_samples((args.size, args.size), args.interval, field="--interval", budget=share, cameras=args.cameras)

    from ptz3d.files.output_set import output_set

    seeds = range(args.seeds)
    common = dict(workers=args.workers, dask_address=args.dask, size=args.size, n_cameras=args.cameras)
    with_options = dict(common, method_options=method_options)
    try:
        with output_set(args.output, "experiment-scene-coverage") as stage:  # every table and figure, or none
            rows = run_scene_coverage(kinds, seeds, methods, stage, iterations=args.iterations,
                                      interval=args.interval, **with_options)
            runtime = run_runtime_table(seeds, methods, stage, kind=kinds, iterations=args.iterations,
                                        **with_options) if args.runtime else None
            sweep = run_alpha_sweep(kinds, seeds, stage, iterations=args.iterations, interval=args.interval,
                                    **common) if args.alpha_sweep else None
    except ConnectionError as err:
        if args.dask is None:
            raise
        raise UsageError(f"--dask: {err}; start a scheduler there or leave --dask out") from None

    out = Path(args.output)
    files = [str(out / n) for n in scene_coverage_files(kinds, args.runtime, args.alpha_sweep)]
    summary = {k: [s._asdict() for s in summarise(rows, k, methods)] for k in kinds}
    if args.json:
        doc = {"experiment": "scene-coverage", "output": str(out), "kinds": list(kinds), "seeds": args.seeds,
               "methods": list(methods), "iterations": args.iterations, "interval": args.interval,
               "size": args.size, "cameras": args.cameras, "runs": len(rows), "files": files, "summary": summary}
        if runtime is not None:
            doc["runtime"] = runtime
        if sweep is not None:
            doc["alpha_sweep"] = sweep
        print_json(doc)
        return 0
    for k in kinds:
        print(f"{k}: {args.seeds} scenes")
        for s in summarise(rows, k, methods):
            succ = f"   targets {s.target_successes}/{s.targets}" if s.targets else ""
            print(f"  {s.method:12s} coverage {100 * s.coverage:6.2f} % ({100 * s.of_reachable:6.2f} % of reachable)"
                  f"   overlap {100 * s.overlap:6.2f} %{succ}   median {s.median_time_s:.3f} s")
    print(f"wrote {len(files)} files to {out}: {', '.join(Path(f).name for f in files)}")
    return 0


# --------------------------------------------------------------------------
# ptz3d experiment pedestrians
# --------------------------------------------------------------------------

def cmd_experiment_pedestrians(args: argparse.Namespace) -> int:
    """``ptz3d experiment pedestrians``: the chosen parts, then their tables."""
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    bad = [p for p in parts if p not in pedestrians.PARTS]
    if bad or not parts:
        raise UsageError(f"--parts: unknown part {bad[0] if bad else '(none)'!r}; use some of: {', '.join(pedestrians.PARTS)}")
    boxes = [b.strip() for b in args.boxes.split(",") if b.strip()]
    bad = [b for b in boxes if b not in pedestrians.BOX_KINDS]
    if bad or not boxes:
        raise UsageError(f"--boxes: unknown box source {bad[0] if bad else '(none)'!r}; use some of: {', '.join(pedestrians.BOX_KINDS)}")
    import importlib.util

    if "hog" in boxes and importlib.util.find_spec("cv2") is None:
        raise UsageError("--boxes hog: the HOG detector needs OpenCV: pip install 'ptz3d[detect]', or leave hog out of --boxes")
    from ptz3d.files.output_set import output_set

    out = Path(args.output)
    with output_set(out, "experiment-pedestrians") as stage:  # every part's files, or none
        report = pedestrians.run(stage, parts, reduced=args.reduced, progress=lambda msg: print(msg, flush=True),
                                 boxes=tuple(boxes))
    if "static" in report:
        names = [k[:-3] for k in report["static"][0] if k.endswith("_qp") and k != "mean_qp"]
        print(pedestrians.static_table(report["static"], names))
        print(pedestrians.static_boxes_table(report["static_boxes"], names))
    if "crowds" in report:
        print(pedestrians.crowd_table(report["crowds"]))
    if "tracking" in report:
        print(pedestrians.tracking_table(report["tracking"]))
    print(f"wrote {out}/ ({', '.join(parts)})")
    return 0


# --------------------------------------------------------------------------
# ptz3d experiment acquisition
# --------------------------------------------------------------------------

def cmd_experiment_acquisition(args: argparse.Namespace) -> int:
    """``ptz3d experiment acquisition``: the camera sets on the campus, then Tables I-IV."""
    from rich.progress import Progress

    sets = tuple(s.strip().upper() for s in args.sets.split(",") if s.strip())
    if not sets or any(not s or any(ch not in "ABCDE" for ch in s) for s in sets):
        raise UsageError(f"--sets: {args.sets!r} is not a list of camera sets such as D,AD,ABCDE; use the letters A-E")
    for name, v, low in (("--steps", args.steps, 2), ("--targets", args.targets, 1), ("--workers", args.workers, 1)):
        if v < low:
            raise UsageError(f"{name}: {v} is below {low}; give {low} or more")
    from ptz3d.files.output_set import output_set

    out = Path(args.output)
    with Progress(transient=True) as bar, output_set(out, "experiment-acquisition") as stage:  # tables, runs and figure, or none
        task = bar.add_task(f"{len(sets)} camera sets", total=len(sets))
        rows = acquisition.run(stage, args.scene, steps=args.steps, n_targets=args.targets, pan_step=args.pan_step,
                               seed=args.seed, workers=args.workers, sets=sets,
                               progress=lambda k, n: bar.update(task, completed=k))
    print(acquisition.table_i(rows))
    print(acquisition.table_ii(rows))
    print(acquisition.table_dynamic(rows, "mean_steps_to_acquire", "Table III"))
    print(acquisition.table_dynamic(rows, "mean_steps_tracked", "Table IV"))
    print(f"wrote {out}/tables.md, runs.csv, results.json, alul_per_step.png")
    return 0
