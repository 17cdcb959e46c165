"""``ptz3d bench --serve``: the server-side cost of the web tool's interactions, against one full evaluation.

On the sample intersection and on a protocol scene (the papers' 100 m square
with buildings and 20 cameras), it times, as medians:

* a slider move: :meth:`ServeState.move` of one camera (its coverage alone),
  the metrics of the new pointing, and the moved camera's footprint outline,
  which is what the server computes before it pushes the update to the page;
* the same move on the page (:meth:`ServeApp.move`, no browser connected):
  the above, and the sample tiles, frustum, footprint and metrics text
  serialised for the browsers;
* one full evaluation of the same pointing on the same site (every camera's
  coverage recomputed), the ratio's base;
* the selected camera's preview view, rendered offscreen at the page's size;
* the sample colours a move sends to the page: those of the tiles whose
  colours changed (:class:`~ptz3d.serve.samples.SampleTiles`), against all
  samples' colours, the cost of one point cloud for the whole site.

A third scene, the 1 km box city of ``ptz3d bench --scale`` (810,913
samples, 1,000 cameras), shows what a move costs on a large site.

Each move turns the camera to a pan it has not had yet, so no move is a
no-op; line of sight stays cached per camera position, as in the tool.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from ptz3d.bench.core import median_ms
from ptz3d.control import Problem
from ptz3d.experiments.protocol import protocol_scene
from ptz3d.files.scene_file import read_scene
from ptz3d.procedural import box_city
from ptz3d.serve.app import PREVIEW_WIDTH, ServeApp, footprint_segments, free_port
from ptz3d.serve.samples import SampleTiles
from ptz3d.serve.state import ServeState
from ptz3d.site import Site

INTERSECTION = Path(__file__).resolve().parents[2] / "assets" / "intersection.toml"
MOVE_GOAL_MS = 100.0
VIEW_GOAL_MS = 500.0


def _scenes(seed: int, large: bool):
    yield "sample intersection", read_scene(INTERSECTION)
    yield "protocol buildings (100 m, 20 cameras)", protocol_scene("buildings", seed)
    if large:
        yield "box city (1 km, 1,000 cameras)", box_city(1000.0, seed)


def serve_timings(scene, repeat: int = 30, render: bool = True) -> dict[str, Any]:
    """The medians of one scene (see the module header), milliseconds."""
    site = Site.from_scene(scene)
    state = ServeState(site)
    name = state.names[0]
    ground_z = float(site.grid.ground_height(state.camera(name).center[None, :2])[0])
    steps = iter(range(1, 10**9))
    tiles = SampleTiles(site.grid)
    tiles.changed(state.coverage().counts)
    sent: list[int] = []

    def move() -> None:
        cam = state.move(name, pan=(37.0 * next(steps)) % 360.0)
        state.evaluation()
        footprint_segments(cam, ground_z, site.rho_min)
        sent.append(sum(3 * len(tiles.members[t]) for t in tiles.changed(state.coverage().counts)))

    problem = Problem(site)
    out = {
        "samples": site.grid.n_samples, "cameras": len(state.cameras), "repeat": repeat,
        "move_ms": median_ms(move, repeat),
        "full_evaluation_ms": median_ms(lambda: problem.evaluate(state.cameras), repeat),
    }
    out["ratio"] = out["full_evaluation_ms"] / out["move_ms"]
    out["page_move_ms"] = _page_move_ms(site, repeat)
    out["tiles"] = len(tiles)
    out["colour_bytes_per_move"] = int(np.median(sent))
    out["colour_bytes_all_samples"] = 3 * site.grid.n_samples
    if render:
        from ptz3d.render import render_views

        cam = state.camera(name)
        small = dataclasses.replace(cam, resolution=(PREVIEW_WIDTH, round(PREVIEW_WIDTH * cam.resolution[1] / cam.resolution[0])))
        out["view_ms"] = median_ms(lambda: render_views(scene, [small], site.mesh, grid=site.grid), max(3, repeat // 10))
    return out


def _page_move_ms(site: Site, repeat: int) -> float:
    """The median of :meth:`ServeApp.move` (pan turns) on a page of ``site`` served on a free loopback port."""
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        app = ServeApp(ServeState(site), Path(out), port=free_port(), views=False)
        try:
            app.select(app.state.names[0])
            steps = iter(range(1, 10**9))
            return median_ms(lambda: app.move(pan=(37.0 * next(steps)) % 360.0), repeat)
        finally:
            app.close()


def run_serve_benchmark(repeat: int = 30, seed: int = 0, render: bool = True, large: bool = True) -> dict[str, Any]:
    """:func:`serve_timings` of every scene of the benchmark, by name (the 1 km city unless ``large`` is False)."""
    return {"scenes": {label: serve_timings(scene, repeat, render) for label, scene in _scenes(seed, large)},
            "move_goal_ms": MOVE_GOAL_MS, "view_goal_ms": VIEW_GOAL_MS}
