"""Scale benchmark: box cities of 250 m to 2 km, built, evaluated and solved (``ptz3d bench --scale``).

Each city (:func:`ptz3d.procedural.box_city`: one camera per 1,000 m^2 on a
10 m pole, one building per 3,300 m^2, interval 1 m, seeded) runs in a fresh
process, so that its peak resident set is its own. In it are timed:

* the site set-up (:meth:`Site.from_scene`: box mesh, raycaster, grid, ROI);
* one evaluation of the cameras as the city installs them, from a cold
  line-of-sight cache (every ray it needs is cast here), metrics included:
  the median of five; beside it Open3D's own time to cast that
  evaluation's rays (the same rays, ``cast_rays`` alone, the median of
  five) and the ratio; then a warm evaluation (the cache full), and both
  again with every camera looking straight down (nadir);
* ``pq-vpf`` at 50 iterations on the same site.

Then, per city, ``ptz3d solve`` as a user runs it (the whole command, in a
child process whose peak resident set is read when it ends): the default
``local-search``, and ``pq-vpf`` at 50 iterations, for the ratio of the
two; and on the largest cities (``tiled_sizes``) the tiled solve
(``--tiles auto``) on a local Dask cluster of 1 and of 2 workers.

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
import math
import multiprocessing
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

SIZES = (250.0, 500.0, 1000.0, 2000.0)
TILED_SIZES = (1000.0, 2000.0)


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
    rays = own_rays(site, problem)
    warm_s = median_ms(lambda: problem.evaluate(problem.cameras), repeat) / 1000.0
    nadir = problem.with_cameras([c.with_ptz(tilt=c.tilt_range[1]) for c in problem.cameras])

    def cold_nadir():
        site.visibility.clear_cache()
        return nadir.evaluate(nadir.cameras)

    nadir_cold_s = median_ms(cold_nadir, repeat) / 1000.0
    nadir_rays = own_rays(site, nadir)
    nadir_warm_s = median_ms(lambda: nadir.evaluate(nadir.cameras), repeat) / 1000.0
    t2 = time.perf_counter()
    result = solve(problem, "pq-vpf", iterations=iterations, seed=seed)
    t3 = time.perf_counter()
    return {
        "size_m": size, "samples": site.grid.n_samples, "cameras": len(scene.cameras),
        "buildings": len(scene.buildings), "site_s": t1 - t0, "evaluate_s": evaluate_s,
        "evaluate_repeat": repeat, "evaluate_rays": rays_evaluate, "evaluate_coverage": ev.coverage,
        "evaluate_rays_s": rays["open3d_s"], "evaluate_ray_ratio": evaluate_s / rays["open3d_s"],
        "evaluate_warm_s": warm_s, "nadir": {"cold_s": nadir_cold_s, "warm_s": nadir_warm_s, "rays": nadir_rays["rays"],
                                             "rays_s": nadir_rays["open3d_s"],
                                             "ray_ratio": nadir_cold_s / nadir_rays["open3d_s"]},
        "pq_vpf_s": t3 - t2, "pq_vpf_iterations": result.iterations, "pq_vpf_coverage": result.evaluation.coverage,
        "rays_total": site.visibility.rays_cast, "cache_bytes": site.visibility.cached_bytes,
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    }


def own_rays(site, problem, repeat: int = 5) -> dict[str, Any]:
    """The rays one cold evaluation casts, and Open3D's time to cast those alone (``cast_rays``, the median).

    The rays are caught on their way to :func:`ptz3d.raycast.line_of_sight`
    (the one call that casts them) and cast again, as Open3D takes them.
    """
    import numpy as np

    from ptz3d import visibility
    from ptz3d.bench.core import median_ms
    from ptz3d.raycast import cast_rays

    caught = []
    real = visibility.line_of_sight

    def catch(raycaster, origins, targets, **kw):
        caught.append((np.array(origins, dtype=float), np.array(targets, dtype=float)))
        return real(raycaster, origins, targets, **kw)

    site.visibility.clear_cache()
    visibility.line_of_sight = catch
    try:
        problem.evaluate(problem.cameras)
    finally:
        visibility.line_of_sight = real
    if not caught or site.raycaster is None:
        return {"rays": 0, "open3d_s": float("nan")}
    o = np.concatenate([np.broadcast_to(a, b.shape) for a, b in caught])
    t = np.concatenate([b for _, b in caught])
    d = t - o
    rays = np.concatenate([o, d / np.linalg.norm(d, axis=1)[:, None]], axis=1).astype(np.float32)
    return {"rays": len(rays), "open3d_s": median_ms(lambda: cast_rays(site.raycaster, rays), repeat) / 1e3}


def time_solve_command(scene_file: Path, *argv: str) -> dict[str, Any]:
    """``ptz3d solve FILE ARGV -o TMP`` as a user runs it: wall seconds, the child's peak RSS, and its result."""
    import json

    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", "import sys; from ptz3d.cli import main; sys.exit(main(sys.argv[1:]))",
               "solve", str(scene_file), *argv, "-o", str(Path(tmp) / "out")]
        t0 = time.perf_counter()
        child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _, status, usage = os.wait4(child.pid, 0)
        elapsed = time.perf_counter() - t0
        err = child.stderr.read()
        child.stderr.close()
        child.returncode = os.waitstatus_to_exitcode(status)
        if child.returncode != 0:
            raise RuntimeError(f"ptz3d solve {' '.join(argv)} failed: {err.strip()[-300:]}")
        doc = json.loads((Path(tmp) / "out" / "result.json").read_text())
    out = {"wall_s": elapsed, "peak_rss_bytes": usage.ru_maxrss * 1024, "coverage": doc["coverage"],
           "overlap": doc["overlap"], "solve_s": doc["time_s"]}
    if "tiles" in doc:
        t = doc["tiles"]
        out["tiles"] = {"count": t["count"], "passes": t["passes"], "workers": len(t["workers"]),
                        "worker_peak_rss_bytes": max(r["peak_rss_bytes"] for r in t["runs"]),
                        "run_s": [r["time_s"] for r in t["runs"]], "site_s": [r["site_s"] for r in t["runs"]],
                        "samples": [r["samples"] for r in t["runs"]], "cameras": [r["cameras"] for r in t["runs"]],
                        "halo_cameras": [r["halo_cameras"] for r in t["runs"]],
                        "sent_bytes": [r["sent_bytes"] for r in t["runs"]],
                        "returned_bytes": [r["returned_bytes"] for r in t["runs"]]}
    return out


def solve_commands(size: float, seed: int = 0, iterations: int = 50, tiled: bool = False) -> dict[str, Any]:
    """The whole ``ptz3d solve`` of one city: local-search, pq-vpf at ``iterations``, and (``tiled``) by tiles."""
    from ptz3d.files.scene_writer import write_scene
    from ptz3d.procedural import box_city

    with tempfile.TemporaryDirectory() as tmp:
        path = write_scene(box_city(size, seed), Path(tmp) / "city.toml")
        out = {"scene_file_bytes": path.stat().st_size, "scene_read_bytes": _read_bytes(path),
               "local_search": time_solve_command(path, "--seed", str(seed)),
               "pq_vpf": time_solve_command(path, "--method", "pq-vpf", "--iterations", str(iterations),
                                            "--seed", str(seed))}
        out["ratio"] = out["local_search"]["wall_s"] / out["pq_vpf"]["wall_s"]
        if tiled:
            for workers in (1, 2):
                out[f"tiled_{workers}"] = time_solve_command(path, "--tiles", "auto", "--dask", f"local:{workers}",
                                                             "--seed", str(seed))
            out["tiled_speedup"] = out["tiled_2"]["wall_s"] / out["tiled_1"]["wall_s"]
    return out


def _read_bytes(path: Path) -> int:
    """Peak bytes Python allocates to read and keep the scene file (tracemalloc): what each worker holds of it."""
    import tracemalloc

    from ptz3d.files.scene_file import read_scene

    tracemalloc.start()
    try:
        scene = read_scene(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    del scene
    return peak


def city_on_paper(res: dict[str, Any], area_km2: float = 100.0, cameras: int = 100_000,
                  workers=(10, 100)) -> dict[str, Any] | None:
    """A city of ``area_km2`` with ``cameras`` solved by tiles, extrapolated from this run's largest tiled city.

    At the same density of cameras and buildings the tiles are the same size,
    so each tile run costs what it cost here (the median run of the 1-worker
    solve), holds what a worker held here plus the larger scene file it keeps,
    and sends and returns what it did here. The tiles multiply with the
    cameras; a pass runs its colour's tiles on every worker at once.
    """
    from ptz3d.tiling import ROUNDS

    measured = [r for r in res["cities"] if r.get("commands", {}).get("tiled_1")]
    if not measured:
        return None
    city = measured[-1]
    c = city["commands"]
    t = c["tiled_1"]["tiles"]
    scale = cameras / city["cameras"]
    tiles = math.ceil(t["count"] * scale)
    colours = 4
    run_s = statistics.median(t["run_s"])
    per_pass = math.ceil(tiles / colours)
    scene_bytes = c["scene_read_bytes"] * scale
    worker = t["worker_peak_rss_bytes"] + scene_bytes - c["scene_read_bytes"]
    sent = statistics.mean(t["sent_bytes"]) * tiles * ROUNDS
    returned = statistics.mean(t["returned_bytes"]) * tiles * ROUNDS
    out = {"area_km2": area_km2, "cameras": cameras, "from_city_m": city["size_m"], "from_cameras": city["cameras"],
           "from_tiles": t["count"], "tiles": tiles, "rounds": ROUNDS, "passes": ROUNDS * colours,
           "tile_run_s": run_s, "tile_samples": statistics.median(t["samples"]),
           "tile_cameras": statistics.median(t["cameras"]), "tile_halo_cameras": statistics.median(t["halo_cameras"]),
           "worker_bytes": worker, "scene_file_bytes": c["scene_file_bytes"] * scale, "scene_read_bytes": scene_bytes,
           "sent_bytes": sent, "returned_bytes": returned,
           "sent_per_run_bytes": statistics.mean(t["sent_bytes"]), "wall_s": {}}
    for w in workers:
        out["wall_s"][str(w)] = ROUNDS * colours * math.ceil(per_pass / w) * run_s
    return out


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
                        progress: Callable[[str], None] | None = None, tiled_sizes=TILED_SIZES) -> dict[str, Any]:
    """Every city in its own process, its ``ptz3d solve`` commands, the growth ratios from the first, the baseline."""
    rows = []
    for size in sizes:
        if progress is not None:
            progress(f"city {size:g} m")
        rows.append(_in_fresh_process(run_city, float(size), seed, iterations))
        if progress is not None:
            progress(f"ptz3d solve of the {size:g} m city")
        rows[-1]["commands"] = solve_commands(float(size), seed, iterations, tiled=float(size) in tiled_sizes)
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
    out["on_paper"] = city_on_paper(out)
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
    lines += ["", "Evaluation against the ray-casting limit: a cold evaluation (its site built, every ray it needs "
              "cast), Open3D's time to cast those same rays alone (`cast_rays`), the ratio, and a warm evaluation; "
              "as installed, and with every camera looking straight down.", "",
              "| city | cameras | rays | cold (s) | its rays alone (s) | ratio | warm (s) | nadir: rays | cold (s) "
              "| its rays alone (s) | ratio | warm (s) |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["cities"]:
        n = r["nadir"]
        lines.append(f"| {r['size_m']:g} m | {r['cameras']:,} | {r['evaluate_rays']:,} | {r['evaluate_s']:.3f} "
                     f"| {r['evaluate_rays_s']:.4f} | {r['evaluate_ray_ratio']:.1f}x | {r['evaluate_warm_s']:.3f} "
                     f"| {n['rays']:,} | {n['cold_s']:.3f} | {n['rays_s']:.4f} | {n['ray_ratio']:.1f}x "
                     f"| {n['warm_s']:.3f} |")
    lines += ["", "`ptz3d solve` as a user runs it (the whole command; peak RSS of the command, and of the "
              "busiest Dask worker for the tiled solves): the default local-search, pq-vpf at "
              f"{res['iterations']} iterations, and local-search by tiles (`--tiles auto --dask local:N`).", "",
              "| city | method | wall (s) | peak RSS (GiB) | worker peak (GiB) | coverage | overlap | note |",
              "|---|---|---|---|---|---|---|---|"]
    for r in res["cities"]:
        c = r.get("commands")
        if not c:
            continue
        rows = [("local-search", c["local_search"], f"{c['ratio']:.2f}x pq-vpf's wall"), ("pq-vpf", c["pq_vpf"], "")]
        for workers in (1, 2):
            t = c.get(f"tiled_{workers}")
            if t:
                note = f"{t['tiles']['count']} tiles, {t['tiles']['passes']} passes"
                if workers == 2:
                    note += f"; {c['tiled_speedup']:.2f}x the wall of 1 worker"
                rows.append((f"tiled, {workers} worker{'s' if workers > 1 else ''}", t, note))
        for name, t, note in rows:
            worker = t.get("tiles", {}).get("worker_peak_rss_bytes")
            lines.append(f"| {r['size_m']:g} m | {name} | {t['wall_s']:.1f} | {t['peak_rss_bytes'] / 2**30:.2f} "
                         f"| {worker / 2**30:.2f} |" if worker else
                         f"| {r['size_m']:g} m | {name} | {t['wall_s']:.1f} | {t['peak_rss_bytes'] / 2**30:.2f} | - |")
            lines[-1] += f" {100 * t['coverage']:.2f} % | {100 * t['overlap']:.2f} % | {note} |"
    paper = res.get("on_paper")
    if paper:
        walls = ", ".join(f"{w} workers: {s / 3600:.2f} h ({s:,.0f} s)" for w, s in paper["wall_s"].items())
        lines += ["", f"**On paper: {paper['area_km2']:g} km² with {paper['cameras']:,} cameras**, extrapolated from "
                  f"the {paper['from_city_m']:g} m city's tiled solve in this run ({paper['from_cameras']:,} cameras, "
                  f"{paper['from_tiles']} tiles). At the same density the tiles are the same size, so each tile "
                  "run costs what it cost here:", "",
                  f"- tiles: {paper['tiles']:,} (about {paper['tile_cameras']:.0f} cameras each, with "
                  f"{paper['tile_halo_cameras']:.0f} held in the window), in {paper['passes']} passes "
                  f"({paper['rounds']} rounds of 4 colours);",
                  f"- one tile run: {paper['tile_run_s']:.2f} s (the median here), on a site of "
                  f"{paper['tile_samples']:,.0f} samples;",
                  f"- memory per worker: {paper['worker_bytes'] / 2**30:.2f} GiB (the busiest worker here, with the "
                  f"{paper['scene_read_bytes'] / 2**20:,.0f} MiB that the parsed scene file of {paper['cameras']:,} "
                  "cameras takes instead of this one's);",
                  f"- across the network: {paper['sent_per_run_bytes'] / 1024:.1f} KiB to each tile run, "
                  f"{paper['sent_bytes'] / 2**20:,.1f} MiB out and {paper['returned_bytes'] / 2**20:,.1f} MiB back in "
                  f"all, and the scene file ({paper['scene_file_bytes'] / 2**20:,.1f} MiB) once to each worker;",
                  f"- wall time: {walls}."]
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
