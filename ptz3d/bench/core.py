"""Benchmark of the core: visibility precomputation and one metric evaluation.

Run as ``ptz3d bench``. On a protocol scene (100 m x 100 m, interval 1,
20 cameras, 3 buildings) it times, as medians over repeats:

* one evaluation from a fresh cache: the line of sight it needs cast (the
  cameras' footprint cells only: nothing is cast up front any more), then
  the evaluation;
* one evaluation with a warm cache: all cameras' covered sets, coverage and overlap, with the
  footprint-window culling of :func:`~ptz3d.coverage.covered_samples`, and
  the same without culling (every camera tests every sample) as the
  straightforward reference, both measured in this run; their ratio is the
  number to compare across machines.

Two camera configurations are timed: the protocol's nadir start, and every
camera aimed at a random ground point (tilted views with large footprints,
like a solved network).

Then a controller end to end (default ``pq-vpf``, 50 iterations) at sampling
intervals 1-4, the site included: ``Problem.from_scene`` plus ``solve``; and,
as the reference it is held to, one *plain* evaluation (every camera's line of
sight cast to every sample in range with no cache, every sample tested with
no culling): 50 iterations should cost at most half of 50 plain evaluations.
"""

from __future__ import annotations

import statistics
import time
from typing import Any, Callable

import numpy as np

from ptz3d.control import Problem, solve
from ptz3d.coverage import covered_samples
from ptz3d.experiments.protocol import papers_options, protocol_scene
from ptz3d.metrics import coverage_rate, overlap_rate
from ptz3d.site import Site
from ptz3d.visibility import Visibility


def median_ms(fn: Callable[[], Any], repeat: int) -> float:
    fn()  # warm-up: imports, caches, allocator
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def aimed_cameras(scene, seed: int = 0, reach: float = 30.0):
    """Every camera aimed at a random ground point within ``reach`` metres (seeded)."""
    rng = np.random.default_rng(seed)
    out = []
    for cam in scene.cameras:
        angle = rng.uniform(0, 2 * np.pi)
        dist = rng.uniform(5.0, reach)
        aim = np.array([cam.position[0] + dist * np.cos(angle), cam.position[1] + dist * np.sin(angle), 0.0])
        out.append(cam.aimed_at(aim))
    return out


def run_benchmark(repeat: int = 50, seed: int = 0, interval: float = 1.0) -> dict[str, Any]:
    """Time the core on one protocol scene; returns a JSON-ready dict (milliseconds)."""
    scene = protocol_scene("buildings", seed, interval=interval)
    site = Site.from_scene(scene)
    grid = site.grid
    out: dict[str, Any] = {
        "scene": scene.name,
        "samples": grid.n_samples,
        "cameras": len(scene.cameras),
        "repeat": repeat,
        "configurations": {},
    }
    for label, cams in (("nadir", list(scene.cameras)), ("aimed", aimed_cameras(scene, seed))):
        def evaluate(cull: bool, cams=cams, vis=site.visibility):
            cov = covered_samples(cams, grid, vis, cull=cull)
            return coverage_rate(cov), overlap_rate(cov)

        def cold():
            # A fresh cache: the line of sight this configuration needs, cast, then the evaluation.
            return evaluate(True, vis=Visibility(grid, site.raycaster, site.rho_min))

        culled = median_ms(lambda: evaluate(True), repeat)
        full = median_ms(lambda: evaluate(False), repeat)
        out["configurations"][label] = {
            "cold_evaluation_ms": median_ms(cold, max(5, repeat // 5)),
            "evaluation_ms": culled,
            "unculled_ms": full,
            "speedup": full / culled,
            "coverage": evaluate(True)[0],
        }
    out["interval"] = interval
    out["plain_evaluation_ms"] = median_ms(lambda: plain_evaluation(site, list(scene.cameras)), max(3, repeat // 10))
    return out


def plain_evaluation(site: Site, cameras) -> tuple[float, float]:
    """Coverage and overlap as the straightforward code computes them, for the benchmark's reference.

    A fresh line of sight for every camera to every sample within its full
    range (no cache), then every camera tests every sample (no culling).
    """
    vis = Visibility(site.grid, site.raycaster, site.rho_min)
    for cam in cameras:
        vis.domain(cam)
    cov = covered_samples(cameras, site.grid, vis, cull=False)
    return coverage_rate(cov), overlap_rate(cov)


def run_controller_benchmark(method: str = "pq-vpf", intervals=(1.0, 2.0, 3.0, 4.0), repeat: int = 5,
                             seed: int = 0, iterations: int = 50) -> list[dict[str, Any]]:
    """Median wall time of one full solve (visibility included) per sampling interval, milliseconds."""
    out = []
    for interval in intervals:
        scene = protocol_scene("buildings", seed, interval=interval)

        def run():
            return solve(Problem.from_scene(scene), method, iterations=iterations, seed=seed, **papers_options(method))

        result = run()
        out.append({"method": method, "interval": interval, "samples": int(result.evaluation.samples),
                    "iterations": result.iterations, "solve_ms": median_ms(run, repeat),
                    "coverage": result.evaluation.coverage})
    return out


def run_extraction_benchmark(pano: np.ndarray, n_views: int = 20, size=(1280, 960), repeat: int = 3,
                             seed: int = 0) -> dict[str, Any]:
    """Perspective extraction from one panorama: ptz3d against py360convert, milliseconds.

    Views have seeded random pan in [0, 2 pi), tilt in [-20, 60] degrees and
    zoom in [1, 4] (hfov 60 degrees at zoom 1), at ``size`` (width, height).
    Every timing starts cold: ptz3d's caches (pixel offsets, maps) and
    py360convert's sampler cache are cleared before it, so a timing includes
    building the map. Reported as medians over ``repeat``, after one warm-up:

    * ``ptz3d_one_ms``: :func:`~ptz3d.render.panorama.extract_view` of the first view;
    * ``py360convert_one_ms``: ``py360convert.e2p(..., mode="bilinear")`` of the same
      view (arguments from :func:`~ptz3d.render.panorama.e2p_kwargs`, the same rays);
    * ``ptz3d_batch_ms``: :func:`~ptz3d.render.panorama.extract_views` of all ``n_views``;
    * ``py360convert_batch_ms``: ``n_views`` calls of ``e2p``;
    * ``one_ratio``, ``batch_ratio``: py360convert time over ptz3d time (> 1: ptz3d faster).

    The py360convert entries are None when it is not importable.
    """
    import math

    from ptz3d.render import panorama

    rng = np.random.default_rng(seed)
    views = [panorama.pinhole(rng.uniform(0.0, 2.0 * np.pi), math.radians(rng.uniform(-20.0, 60.0)),
                              rng.uniform(1.0, 4.0), size=size) for _ in range(n_views)]
    try:
        import py360convert
        from py360convert.utils import EquirecSampler
    except ImportError:
        py360convert = None

    def coldmedian_ms(fn: Callable[[], Any]) -> float:
        def clear():
            panorama.clear_caches()
            if py360convert is not None:
                EquirecSampler.from_perspective.cache_clear()
        clear()
        fn()  # warm-up: imports, thread pool, allocator
        times = []
        for _ in range(repeat):
            clear()
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return 1000.0 * statistics.median(times)

    out: dict[str, Any] = {"pano": [int(pano.shape[1]), int(pano.shape[0])], "size": list(size),
                           "n_views": n_views, "repeat": repeat}
    out["ptz3d_one_ms"] = coldmedian_ms(lambda: panorama.extract_view(pano, views[0]))
    out["ptz3d_batch_ms"] = coldmedian_ms(lambda: panorama.extract_views(pano, views))
    if py360convert is None:
        out.update(py360convert_one_ms=None, py360convert_batch_ms=None, one_ratio=None, batch_ratio=None)
        return out
    args = [panorama.e2p_kwargs(v) for v in views]
    out["py360convert_one_ms"] = coldmedian_ms(lambda: py360convert.e2p(pano, mode="bilinear", **args[0]))
    out["py360convert_batch_ms"] = coldmedian_ms(lambda: [py360convert.e2p(pano, mode="bilinear", **a) for a in args])
    out["one_ratio"] = out["py360convert_one_ms"] / out["ptz3d_one_ms"]
    out["batch_ratio"] = out["py360convert_batch_ms"] / out["ptz3d_batch_ms"]
    return out


def _alul_per_region_reference(uncovered: np.ndarray) -> float:
    """Max-ALUL the straightforward way: one full-raster pass per region (the benchmark's reference)."""
    from scipy import ndimage

    from ptz3d.alul import CONCAVE_CORRECTION, FOUR_CONNECTED

    labels, n = ndimage.label(uncovered, structure=FOUR_CONNECTED)
    best = 0.0
    for k in range(1, n + 1):
        m = np.pad(labels == k, 1)
        edges = np.count_nonzero(m[1:, :] != m[:-1, :]) + np.count_nonzero(m[:, 1:] != m[:, :-1])
        window = m[:-1, :-1].astype(int) + m[:-1, 1:] + m[1:, :-1] + m[1:, 1:]
        perimeter = edges - CONCAVE_CORRECTION * np.count_nonzero(window == 3)
        best = max(best, np.pi * m.sum() / perimeter)
    return best


def alul_test_raster(size: int = 100, seed: int = 0) -> np.ndarray:
    """A seeded ``size x size`` uncovered raster: the holes left by 120 random footprint-like disks."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[:size, :size]
    seen = np.zeros((size, size), dtype=bool)
    k = 120
    for cx, cy, r in zip(rng.uniform(0, size, k), rng.uniform(0, size, k), rng.uniform(3, 8, k)):
        seen |= (x - cx) ** 2 + (y - cy) ** 2 <= r * r
    return ~seen


def run_alul_benchmark(size: int = 100, repeat: int = 50, seed: int = 0) -> dict[str, Any]:
    """Max-ALUL of a ``size x size`` raster (goal under 5 ms at 100 x 100), against the per-region reference."""
    from ptz3d.alul import max_alul, uncovered_regions

    raster = alul_test_raster(size, seed)
    ours = median_ms(lambda: max_alul(raster), repeat)
    ref = median_ms(lambda: _alul_per_region_reference(raster), max(3, repeat // 10))
    return {"size": size, "regions": int(len(uncovered_regions(raster).alul)), "max_alul": max_alul(raster),
            "reference_max_alul": _alul_per_region_reference(raster), "alul_ms": ours, "reference_ms": ref,
            "speedup": ref / ours}


def run_acquisition_benchmark(steps: int = 1000, reference_steps: int = 10, seed: int = 0) -> dict[str, Any]:
    """A ``steps``-step hill-climb with the five campus cameras (goal under 2 s), and the per-step
    cost of the straightforward version that recomputes every candidate's coverage (measured over
    ``reference_steps`` steps in the same run)."""
    from ptz3d.alul import UnmonitoredTime
    from ptz3d.coverage import covered_by_camera
    from ptz3d.experiments.acquisition import CAMPUS
    from ptz3d.files.rasters import roi_mask
    from ptz3d.files.scene_file import read_scene
    from ptz3d.sim.acquisition import run_benchmark

    scene = read_scene(CAMPUS)
    problem = Problem.from_scene(scene)
    roi = roi_mask(scene, problem.grid)
    ours = run_benchmark(problem, list(scene.cameras), roi, steps=steps, seed=seed)

    # Reference: the same decisions, but each candidate pan's covered set from the coverage model.
    step = np.radians(10.0)
    cams = list(scene.cameras)
    in_roi = roi[problem.grid.ground]
    unseen = UnmonitoredTime(problem.grid.n_samples)

    def seen_by(cs) -> np.ndarray:
        out = np.zeros(problem.grid.n_samples, dtype=bool)
        for c in cs:
            out[covered_by_camera(c, problem.grid, problem.visibility, problem.rho_min)] = True
        return out & in_roi

    t0 = time.perf_counter()
    for _ in range(reference_steps):
        for i, cam in enumerate(cams):
            options = [cam.with_ptz(pan=(cam.pan + d) % (2 * np.pi)) for d in (step, -step)]
            utility = [unseen.log2_utility(seen_by(cams[:i] + [o] + cams[i + 1:])) for o in options]
            cams[i] = options[0] if utility[0] >= utility[1] else options[1]
        unseen.step(seen_by(cams))
    reference_ms_per_step = 1e3 * (time.perf_counter() - t0) / reference_steps
    return ours | {"scene": scene.name, "reference_ms_per_step": reference_ms_per_step,
                   "speedup": reference_ms_per_step / ours["ms_per_step"]}
