"""Benchmark of the mesh, rendering and panorama paths on the sample intersection.

Run as ``ptz3d bench --render``. It times, in one process:

* mesh load + heightmap + visibility: reading ``intersection.glb``, the
  ground grid with its heightmap, and every camera's line of sight;
* one camera view at 1280 x 960, and all four cameras' views in one call
  (:func:`ptz3d.render.render_views`: the pyrender scene built, each view
  rasterised and read back). The goal is all four in under 1 s; the first
  call in a process also pays OpenGL's start-up, reported on its own;
* a panorama render (six cube faces, stitched) at ``pano_width``;
* perspective extraction from that panorama, one view and twenty, against
  py360convert's ``e2p`` in the same run
  (:func:`ptz3d.bench.core.run_extraction_benchmark`).

Times are medians over ``repeat`` runs after one warm-up, in milliseconds.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ptz3d.bench.core import median_ms, run_extraction_benchmark
from ptz3d.coverage import covered_samples
from ptz3d.files.scene_file import read_scene
from ptz3d.site import Site

INTERSECTION = Path(__file__).resolve().parents[2] / "assets" / "intersection.toml"


def run_render_benchmark(repeat: int = 5, pano_width: int = 4096, n_views: int = 20,
                         scene_file: str | Path = INTERSECTION) -> dict[str, Any]:
    """Time the mesh, render and panorama paths; returns a JSON-ready dict (milliseconds)."""
    from ptz3d.render import render_views
    from ptz3d.render.views import render_panorama

    scene = read_scene(scene_file)
    cams = list(scene.cameras)

    def prepare():
        site = Site.from_scene(scene)
        covered_samples(cams, site.grid, site.visibility)
        return site.mesh, site.grid

    t0 = time.perf_counter()
    mesh, grid = prepare()
    first_prepare = 1000.0 * (time.perf_counter() - t0)
    t0 = time.perf_counter()
    views = render_views(scene, cams, mesh, grid=grid)
    first_views = 1000.0 * (time.perf_counter() - t0)
    out: dict[str, Any] = {
        "scene": scene.name,
        "cameras": len(cams),
        "samples": grid.n_samples,
        "triangles": len(mesh.faces),
        "resolution": list(cams[0].resolution),
        "backend": views[0].backend,
        "repeat": repeat,
        "prepare_first_ms": first_prepare,
        "prepare_ms": median_ms(prepare, repeat),
        "all_views_first_ms": first_views,
        "one_view_ms": median_ms(lambda: render_views(scene, cams[:1], mesh, grid=grid), repeat),
        "all_views_ms": median_ms(lambda: render_views(scene, cams, mesh, grid=grid), repeat),
        "pano_width": pano_width,
    }
    pano = render_panorama(scene, cams[0], mesh, width=pano_width, grid=grid)
    out["pano_render_ms"] = median_ms(lambda: render_panorama(scene, cams[0], mesh, width=pano_width, grid=grid),
                                      max(1, repeat // 2))
    out["extraction"] = run_extraction_benchmark(pano.color, n_views=n_views, size=tuple(cams[0].resolution), repeat=repeat)
    return out
