"""Scale benchmark: box cities of 250 m to 1 km, built, evaluated and solved (``ptz3d bench --scale``).

Each city (:func:`ptz3d.procedural.box_city`: one camera per 1,000 m^2 on a
10 m pole, one building per 3,300 m^2, interval 1 m, seeded) runs in a fresh
process, so that its peak resident set is its own. In it are timed:

* the site set-up (:meth:`Site.from_scene`: box mesh, raycaster, grid, ROI);
* one evaluation of the cameras as the city installs them, from a cold
  line-of-sight cache (every ray it needs is cast here), metrics included:
  the median of five;
* ``pq-vpf`` at 50 iterations on the same site.

The growth ratios are taken from the smallest city, in the same run; for
the evaluation, from evaluations of all cities timed in turn in one process
(:func:`interleaved_evaluations`), so that a slow spell of the machine does
not land on one city only. The
same cameras are also timed on empty sites of the smallest and largest size:
a cost that grows with what they see stays flat there. With
``baseline`` (a checkout of an earlier ptz3d), ``ptz3d evaluate`` of one
city is also timed end to end with both versions, in this run.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

SIZES = (250.0, 500.0, 1000.0)


def run_city(size: float, seed: int = 0, iterations: int = 50, n_cameras: int | None = None,
             repeat: int = 5) -> dict[str, Any]:
    """Build, evaluate and solve one city in this process; seconds and bytes.

    The evaluation is the median of ``repeat``, each from a cold line-of-sight
    cache (every ray it needs cast again), so that the small city's few
    milliseconds are not one noisy sample.
    """
    from ptz3d.bench.core import median_ms
    from ptz3d.control import Problem, solve
    from ptz3d.procedural import box_city
    from ptz3d.site import Site

    scene = box_city(size, seed, n_cameras=n_cameras)
    t0 = time.perf_counter()
    site = Site.from_scene(scene)
    t1 = time.perf_counter()
    problem = Problem(site)
    def cold_evaluation():
        site.visibility.clear_cache()
        return problem.evaluate(problem.cameras)

    ev = cold_evaluation()
    rays_evaluate = site.visibility.rays_cast
    evaluate_s = median_ms(cold_evaluation, repeat) / 1000.0
    t2 = time.perf_counter()
    result = solve(problem, "pq-vpf", iterations=iterations, seed=seed)
    t3 = time.perf_counter()
    return {
        "size_m": size, "samples": site.grid.n_samples, "cameras": len(scene.cameras),
        "buildings": len(scene.buildings), "site_s": t1 - t0, "evaluate_s": evaluate_s,
        "evaluate_repeat": repeat, "evaluate_rays": rays_evaluate, "evaluate_coverage": ev.coverage,
        "pq_vpf_s": t3 - t2, "pq_vpf_iterations": result.iterations, "pq_vpf_coverage": result.evaluation.coverage,
        "rays_total": site.visibility.rays_cast, "cache_bytes": site.visibility.cached_bytes,
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    }


def _in_fresh_process(fn: Callable, *args) -> Any:
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        return pool.submit(fn, *args).result()


def _time_evaluate_command(code_root: Path | None, scene_file: Path) -> float:
    """Wall seconds of ``ptz3d evaluate FILE --json`` run from ``code_root`` (None: this ptz3d)."""
    env = dict(os.environ)
    cwd = None
    if code_root is not None:
        env["PYTHONPATH"] = str(code_root)
        cwd = str(code_root)
    cmd = [sys.executable, "-c", "import sys; from ptz3d.cli import main; sys.exit(main(sys.argv[1:]))",
           "evaluate", str(scene_file), "--json"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"ptz3d evaluate from {code_root or 'this ptz3d'} failed: {done.stderr.strip()[-300:]}")
    return elapsed


def compare_with_baseline(baseline: Path, size: float = 300.0, n_cameras: int = 180, seed: int = 0) -> dict[str, Any]:
    """``ptz3d evaluate`` of one city with this ptz3d and with the one at ``baseline``, in this run."""
    from ptz3d.files.scene_writer import write_scene
    from ptz3d.procedural import box_city

    with tempfile.TemporaryDirectory() as tmp:
        path = write_scene(box_city(size, seed, n_cameras=n_cameras), Path(tmp) / "city.toml")
        ours = _time_evaluate_command(None, path)
        theirs = _time_evaluate_command(Path(baseline).resolve(), path)
    return {"size_m": size, "cameras": n_cameras, "baseline": str(baseline), "ours_s": ours, "baseline_s": theirs,
            "speedup": theirs / ours}


def same_cameras_on_sites(sizes=(250.0, 1000.0), n_cameras: int = 62, seed: int = 0, repeat: int = 15) -> dict[str, Any]:
    """The same cameras near the centre of flat sites of each size: microseconds per camera per coverage.

    What the cameras see is the same on every site, so a cost that grows with
    what they see stays flat while the site grows.
    """
    import numpy as np

    from ptz3d.bench.core import median_ms
    from ptz3d.camera import PTZCamera
    from ptz3d.coverage import covered_in_frames
    from ptz3d.scene import Scene
    from ptz3d.site import Site

    out = {}
    for size in sizes:
        rng = np.random.default_rng(seed)
        centre = size / 2.0
        cams = [PTZCamera(f"C{i + 1}", (centre + rng.uniform(-50, 50), centre + rng.uniform(-50, 50), 10.0),
                          pan=rng.uniform(0.0, 2.0 * np.pi), tilt=np.radians(rng.uniform(15.0, 60.0)))
                for i in range(n_cameras)]
        site = Site.from_scene(Scene("flat", (size, size), 1.0, cameras=tuple(cams)))
        # median_ms runs it once first: the line of sight is cast then, and every timed run is warm.
        out[f"{size:g}"] = 1e3 * median_ms(lambda: covered_in_frames(cams, site.grid, site.visibility), repeat) / n_cameras
    return {"cameras": n_cameras, "us_per_camera": out}


def interleaved_evaluations(sizes, seed: int = 0, rounds: int = 7) -> dict[str, float]:
    """Median seconds of one cold-cache evaluation of each city, the cities taken in turn in one process.

    Timing the cities in turn, round after round, keeps a slow spell of the
    machine from landing on one city only: the growth ratios come from these.
    """
    import statistics

    from ptz3d.control import Problem
    from ptz3d.procedural import box_city
    from ptz3d.site import Site

    problems = {f"{size:g}": Problem(Site.from_scene(box_city(float(size), seed))) for size in sizes}
    times: dict[str, list[float]] = {k: [] for k in problems}
    for _ in range(rounds):
        for key, problem in problems.items():
            problem.visibility.clear_cache()
            t0 = time.perf_counter()
            problem.evaluate(problem.cameras)
            times[key].append(time.perf_counter() - t0)
    return {key: statistics.median(t) for key, t in times.items()}


def run_scale_benchmark(sizes=SIZES, seed: int = 0, iterations: int = 50, baseline: str | Path | None = None,
                        progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every city in its own process, the growth ratios from the first, and the baseline comparison."""
    rows = []
    for size in sizes:
        if progress is not None:
            progress(f"city {size:g} m")
        rows.append(_in_fresh_process(run_city, float(size), seed, iterations))
    if progress is not None:
        progress("evaluations of every city in turn")
    turns = _in_fresh_process(interleaved_evaluations, tuple(float(s) for s in sizes), seed)
    for r in rows:
        r["evaluate_interleaved_s"] = turns[f"{r['size_m']:g}"]
    first = rows[0]
    for r in rows:
        r["growth"] = {key: r[key] / first[key] if first[key] else float("nan")
                       for key in ("samples", "cameras", "evaluate_s", "evaluate_interleaved_s", "pq_vpf_s",
                                   "peak_rss_bytes")}
    out: dict[str, Any] = {"seed": seed, "iterations": iterations, "cities": rows,
                           "same_cameras": same_cameras_on_sites((sizes[0], sizes[-1]), seed=seed)}
    if baseline is not None:
        if progress is not None:
            progress("ptz3d evaluate beside the baseline")
        out["baseline"] = compare_with_baseline(Path(baseline), seed=seed)
    return out


def scale_table(res: dict[str, Any]) -> str:
    """The benchmark as a Markdown table (and the baseline line)."""
    lines = [f"| city | samples | cameras | site set-up (s) | evaluate (s) | evaluate, in turn (s) "
             f"| pq-vpf, {res['iterations']} it. (s) | peak RSS (GiB) | growth: evaluate, in turn | growth: pq-vpf "
             "| growth: samples |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["cities"]:
        g = r["growth"]
        lines.append(f"| {r['size_m']:g} m | {r['samples']:,} | {r['cameras']:,} | {r['site_s']:.2f} | {r['evaluate_s']:.3f} "
                     f"| {r['evaluate_interleaved_s']:.3f} | {r['pq_vpf_s']:.2f} | {r['peak_rss_bytes'] / 2**30:.2f} "
                     f"| {g['evaluate_interleaved_s']:.1f}x | {g['pq_vpf_s']:.1f}x | {g['samples']:.1f}x |")
    lines.append("")
    lines.append("evaluate: the median of five in the city's own process; in turn: the median of seven with the "
                 "cities taken in turn in one process (the growth column).")
    same = res.get("same_cameras")
    if same:
        per = ", ".join(f"{size} m: {us:.0f} us" for size, us in same["us_per_camera"].items())
        lines.append("")
        lines.append(f"The same {same['cameras']} cameras near the centre of empty sites, coverage per camera with a "
                     f"warm cache: {per}.")
    if "baseline" in res:
        b = res["baseline"]
        lines.append("")
        lines.append(f"`ptz3d evaluate` of the {b['size_m']:g} m city with {b['cameras']} cameras, whole command, "
                     f"measured in this run: {b['ours_s']:.2f} s with this ptz3d, {b['baseline_s']:.2f} s with the one at "
                     f"{b['baseline']}: {b['speedup']:.1f}x faster.")
    return "\n".join(lines)
