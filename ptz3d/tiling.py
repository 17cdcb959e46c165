"""A site too large for one search: solved tile by tile with ``local-search``, on Dask or in one process.

The ROI is cut into a grid of rectangular *tiles* (``ptz3d solve --tiles``).
Each camera belongs to the tile its mount stands in. The *halo* of a tile is
as wide as the largest reach of the cameras near its border
(:func:`camera_reach`: the farthest a camera's first search moves can
cover), so the tile's cameras cover samples within one halo of its core
only, and every camera that can see one of those samples stands within two.
A tile's *window* is its core grown by two halos: it is solved on a site of
its window alone, with ``local-search`` moving its own cameras while the
other cameras of the window hold their pose (``hold``) and count. Its own
cameras' search then sees every count it can change, as on the whole site.

Tiles go in colour passes (a checkerboard: four colours, or two on a strip
of tiles), in :data:`ROUNDS` rounds: the tiles of a colour are solved at
once, each with its neighbours' cameras held where the earlier passes left
them (or as installed), so that neighbours see each other's result. Tiles
of one colour are at least one tile apart, and a tile is at least twice as
wide as its halo, so no two of them move cameras that see the same sample.

A tile is solved by :func:`solve_tile`, which builds its own site from the
scene file and its window: what crosses the network is the file's path, the
window and the poses of the window's cameras, and back the poses of the
tile's own cameras. No array of the whole city does. ``client`` (a
``distributed.Client``) runs the tiles of a pass on its workers, with Dask's
own retries; without one they run in this process, one after another, with
the same result.

Scenes with a ROI mask raster are not tiled (the mask would have to be cut
too); requirements are cut to each window, so a requirement's share is
scored per tile during the search and over the whole site at the end.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import pickle
import resource
import socket
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import shapely

from ptz3d.camera import PTZCamera
from ptz3d.control import Problem, options_for, solve
from ptz3d.files.scene_file import read_scene
from ptz3d.scene import Building, Scene, Target
from ptz3d.site import Site, scene_mesh

METHOD = "local-search"
# Rounds of the colour passes: in the second, the tiles of the first colours see their
# neighbours' result too (on the 1 km city of ptz3d bench --scale, 16 tiles: coverage 87.4 %
# after one round, 88.4 % after two, against 87.9 % untiled).
ROUNDS = 2
# --tiles auto aims at about this many cameras per tile: a tile's search then takes a few
# seconds, its site (window cells, grid maps, candidate store) some hundred MB, and a city of
# 1,000 cameras has 16 tiles, four to a colour, for the workers to share.
AUTO_TILE_CAMERAS = 64


@dataclasses.dataclass(frozen=True)
class Tile:
    """One tile: where its cameras stand, and the window its site covers.

    index : (int, int)
        Column and row in the grid of tiles.
    colour : int
        Its pass, 0..3: ``(column % 2) + 2 (row % 2)``.
    core : (x0, y0, x1, y1)
        Metres in the ROI frame; a camera whose mount lies here is the tile's
        (the lower bounds inclusive, the upper ones too on the ROI's far border).
    window : (x0, y0, x1, y1)
        The core grown by two halos, on the grid's cell borders, within the ROI.
    halo : float
        Metres.
    """

    index: tuple[int, int]
    colour: int
    core: tuple[float, float, float, float]
    window: tuple[float, float, float, float]
    halo: float

    def to_dict(self) -> dict[str, Any]:
        return {"index": list(self.index), "colour": self.colour, "core": list(self.core), "window": list(self.window),
                "halo_m": self.halo}


def camera_reach(cam: PTZCamera, options, rho_min: float) -> float:
    """Horizontal metres within which ``local-search`` 's first moves of this camera can cover a sample.

    Its range at the largest zoom of the candidate grid or its own, one zoom
    step further (``step_log2_zoom``), within its zoom range.
    """
    zoom = max(cam.zoom, max(options.zooms)) * 2.0 ** options.step_log2_zoom
    return float(cam.range(rho_min, zoom=min(zoom, cam.zoom_range[1])))


class TilingError(ValueError):
    """A tiling that cannot be made; the message says what to change."""


def plan_tiles(scene: Scene, tiles: str | int, options, rho_min: float) -> list[Tile]:
    """Cut the scene's ROI into tiles (``"auto"`` or a count), with each tile's halo and window.

    Raises
    ------
    TilingError
        When the tiles would be narrower than twice the cameras' reach.
    """
    if scene.roi_mask is not None:
        raise TilingError("--tiles: a scene with a roi_mask raster cannot be tiled yet; drop --tiles or the roi_mask")
    w, h = scene.size
    cams = scene.cameras
    reach = np.array([camera_reach(c, options, rho_min) for c in cams]) if cams else np.zeros(0)
    widest = float(reach.max(initial=0.0))
    most = _most_tiles(w, h, widest)
    if tiles == "auto":
        count = min(max(1, round(len(cams) / AUTO_TILE_CAMERAS)), most)
    else:
        count = int(tiles)
        if count < 1:
            raise TilingError(f"--tiles: {count} is not a number of tiles; use auto or a positive whole number")
        if count > most:
            raise TilingError(f"--tiles {count}: tiles would be narrower than twice the cameras' reach "
                              f"({2 * widest:.0f} m); use --tiles {most} or fewer, or auto")
    nx, ny = _layout(w, h, count)
    xs = _cuts(w, nx, scene.interval)
    ys = _cuts(h, ny, scene.interval)
    xy = np.array([c.position[:2] for c in cams], dtype=float).reshape(-1, 2)
    out = []
    for iy in range(ny):
        for ix in range(nx):
            core = (xs[ix], ys[iy], xs[ix + 1], ys[iy + 1])
            # The halo: the largest reach of the cameras within the widest reach of the core's border.
            near = _box_distance(xy, core) <= widest
            inner = _box_distance(xy, (core[0] + widest, core[1] + widest, core[2] - widest, core[3] - widest)) <= 0
            band = near & ~(inner & (core[2] - core[0] > 2 * widest) & (core[3] - core[1] > 2 * widest))
            halo = float(reach[band].max(initial=0.0))
            grow = 2.0 * halo
            window = (_down(max(core[0] - grow, 0.0), scene.interval), _down(max(core[1] - grow, 0.0), scene.interval),
                      _up(min(core[2] + grow, w), scene.interval, w), _up(min(core[3] + grow, h), scene.interval, h))
            out.append(Tile((ix, iy), (ix % 2) + 2 * (iy % 2), core, window, halo))
    return out


def _most_tiles(w: float, h: float, reach: float) -> int:
    """The most tiles whose sides are all at least twice ``reach`` (at least 1)."""
    if reach <= 0.0:
        return 1 << 16
    return max(1, int(w // (2 * reach))) * max(1, int(h // (2 * reach)))


def _layout(w: float, h: float, count: int) -> tuple[int, int]:
    """Columns and rows of about ``count`` tiles, as square as the ROI allows."""
    nx = max(1, min(count, round(math.sqrt(count * w / h))))
    return nx, max(1, math.ceil(count / nx))


def _cuts(length: float, n: int, interval: float) -> list[float]:
    """``n + 1`` borders from 0 to ``length``, inner ones on cell borders."""
    inner = [round(length * k / n / interval) * interval for k in range(1, n)]
    return [0.0] + inner + [float(length)]


def _down(x: float, interval: float) -> float:
    return math.floor(x / interval + 1e-9) * interval


def _up(x: float, interval: float, limit: float) -> float:
    return min(math.ceil(x / interval - 1e-9) * interval, limit)


def _box_distance(xy: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Horizontal distance from each point to a box (0 inside it)."""
    x0, y0, x1, y1 = box
    dx = np.maximum(np.maximum(x0 - xy[:, 0], xy[:, 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - xy[:, 1], xy[:, 1] - y1), 0.0)
    return np.hypot(dx, dy)


def in_core(xy: np.ndarray, tile: Tile, size: tuple[float, float]) -> np.ndarray:
    """(n,) bool: the mounts that belong to the tile (every mount belongs to exactly one)."""
    x0, y0, x1, y1 = tile.core
    right = (xy[:, 0] < x1) | ((x1 >= size[0]) & (xy[:, 0] <= x1))
    top = (xy[:, 1] < y1) | ((y1 >= size[1]) & (xy[:, 1] <= y1))
    return (xy[:, 0] >= x0) & right & (xy[:, 1] >= y0) & top


# --------------------------------------------------------------------------
# one tile's scene, site and search
# --------------------------------------------------------------------------

def tile_scene(scene: Scene, window: tuple[float, float, float, float], mesh=None) -> tuple[Scene, Any]:
    """The scene cut to ``window`` and moved so that the window's corner is the origin, and its occluder mesh.

    Buildings, targets, pedestrians and cameras inside (or, for buildings,
    crossing) the window are kept; requirement polygons are cut to it. A
    scene with its own terrain keeps the mesh faces that reach into the
    window (``mesh``: the whole scene's, :func:`ptz3d.site.scene_mesh`), so
    the line of sight between two points of the window is the same as on
    the whole site; the returned mesh is None for box scenes (the site
    builds their boxes).
    """
    x0, y0, x1, y1 = window
    shift = np.array([x0, y0])

    def inside(p) -> bool:
        return x0 <= p[0] <= x1 and y0 <= p[1] <= y1

    buildings = tuple(Building((b.corner[0] - x0, b.corner[1] - y0), b.size) for b in scene.buildings
                      if b.corner[0] <= x1 and b.corner[0] + b.size[0] >= x0
                      and b.corner[1] <= y1 and b.corner[1] + b.size[1] >= y0)
    targets = tuple(Target((t.position[0] - x0, t.position[1] - y0), t.radius) for t in scene.targets
                    if inside(t.position))
    pedestrians = tuple(dataclasses.replace(p, position=(p.position[0] - x0, p.position[1] - y0),
                                            path=tuple((a - x0, b - y0) for a, b in p.path))
                        for p in scene.pedestrians if inside(p.position))
    cameras = tuple(dataclasses.replace(c, position=(c.position[0] - x0, c.position[1] - y0, c.position[2]))
                    for c in scene.cameras if inside(c.position))
    box = shapely.box(x0, y0, x1, y1)
    requirements = []
    for r in scene.requirements:
        if not r.polygon:
            requirements.append(r)
            continue
        part = shapely.Polygon(r.polygon).intersection(box)
        if part.is_empty or part.area <= 0.0:
            continue
        part = max(getattr(part, "geoms", [part]), key=lambda g: g.area)     # the largest piece of the cut
        ring = np.asarray(part.exterior.coords)[:-1] - shift
        requirements.append(dataclasses.replace(r, polygon=tuple(map(tuple, ring.tolist()))))
    sub = dataclasses.replace(scene, size=(x1 - x0, y1 - y0), buildings=buildings, targets=targets,
                              pedestrians=pedestrians, cameras=cameras, requirements=tuple(requirements))
    if not scene.has_terrain:
        return sub, None
    whole = scene_mesh(scene) if mesh is None else mesh
    return sub, _crop_mesh(whole, window)


def _crop_mesh(mesh, window):
    """The faces of ``mesh`` whose horizontal bounding box meets ``window``, moved to the window's corner."""
    x0, y0, x1, y1 = window
    tri = mesh.vertices[mesh.faces]                        # (f, 3, 3)
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    keep = (lo[:, 0] <= x1) & (hi[:, 0] >= x0) & (lo[:, 1] <= y1) & (hi[:, 1] >= y0)
    part = mesh.submesh([np.flatnonzero(keep)], append=True, repair=False)
    part.apply_translation([-x0, -y0, 0.0])
    return part


@functools.lru_cache(maxsize=1)
def _scene(path: str, mtime: float) -> Scene:
    """The scene file as read, kept per process (keyed by its time of change): a worker solves many tiles of it."""
    return read_scene(path)


@functools.lru_cache(maxsize=1)
def _whole_mesh(path: str, mtime: float):
    """The whole scene's occluder mesh, kept per process like the scene."""
    return scene_mesh(_scene(path, mtime))


def solve_tile(scene_file: str, tile: Tile, poses: Sequence[tuple[str, float, float, float]], options: dict,
               rho_min: float) -> dict[str, Any]:
    """Solve one tile on a site of its own window, built here from the scene file; the tile's cameras' poses back.

    ``poses``: ``(name, pan, tilt, zoom)`` (radians) of every camera in the
    window, as the earlier passes left them. The cameras outside the core
    hold theirs.
    """
    t0 = time.perf_counter()
    mtime = os.path.getmtime(scene_file)
    scene = _scene(str(Path(scene_file).resolve()), mtime)
    by_name = {c.name: c for c in scene.cameras}
    cams = tuple(by_name[name].with_ptz(pan, tilt, zoom) for name, pan, tilt, zoom in poses)
    scene = scene.with_cameras(cams)
    mesh = _whole_mesh(str(Path(scene_file).resolve()), mtime) if scene.has_terrain else None
    sub, cropped = tile_scene(scene, tile.window, mesh)
    xy = np.array([c.position[:2] for c in cams], dtype=float).reshape(-1, 2)
    own = in_core(xy, tile, scene.size)
    fixed = tuple(c.name for c, mine in zip(cams, own) if not mine)
    site = Site.from_scene(sub, rho_min, mesh=cropped)
    t1 = time.perf_counter()
    if own.any():
        result = solve(Problem(site), METHOD, **(options | {"hold": fixed}))
        solved = [(c.name, c.pan, c.tilt, c.zoom) for c in result.cameras if c.name not in fixed]
    else:
        solved = []
    return {"index": list(tile.index), "colour": tile.colour, "cameras": solved, "halo_cameras": len(fixed),
            "samples": site.grid.n_samples, "site_s": t1 - t0, "solve_s": time.perf_counter() - t1,
            "time_s": time.perf_counter() - t0, "worker": _worker_name(),
            "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}


def _worker_name() -> str:
    """The Dask worker's address inside a worker, else this host and process."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


# --------------------------------------------------------------------------
# every tile, pass by pass
# --------------------------------------------------------------------------

@dataclasses.dataclass
class TiledSolve:
    """What :func:`solve_tiled` returns: the merged cameras and each tile's report."""

    cameras: tuple[PTZCamera, ...]
    tiles: list[Tile]
    reports: list[dict[str, Any]]
    passes: int
    time_s: float

    def section(self) -> dict[str, Any]:
        """The ``tiles`` section of result.json: the tiles, and each run of one (its pass, worker and times)."""
        keys = ("pass", "worker", "time_s", "site_s", "solve_s", "samples", "halo_cameras", "peak_rss_bytes",
                "sent_bytes", "returned_bytes")
        return {"count": len(self.tiles), "passes": self.passes, "workers": sorted({r["worker"] for r in self.reports}),
                "time_s": self.time_s, "tiles": [t.to_dict() for t in self.tiles],
                "runs": [{"index": r["index"]} | {k: r[k] for k in keys} | {"cameras": len(r["cameras"])}
                         for r in self.reports]}


def solve_tiled(scene_file: str | Path, scene: Scene, tiles: list[Tile], options: dict, rho_min: float,
                client=None, progress: Callable[[int, int], None] | None = None, rounds: int = ROUNDS) -> TiledSolve:
    """Solve every tile, a colour at a time, each with the poses the earlier passes left; merge the cameras.

    ``client``: a ``distributed.Client`` whose workers run each pass's tiles
    (``retries=2``); None runs them here in turn. ``progress(done, total)``
    hears each finished tile.

    """
    t0 = time.perf_counter()
    options_for(METHOD, **options)                     # a bad option fails here, not on a worker
    path = str(Path(scene_file).resolve())
    poses = {c.name: (c.pan, c.tilt, c.zoom) for c in scene.cameras}
    names = [c.name for c in scene.cameras]
    xy = np.array([c.position[:2] for c in scene.cameras], dtype=float).reshape(-1, 2)
    reports, done = [], 0
    colours = sorted({t.colour for t in tiles})
    for step, colour in enumerate([c for _ in range(rounds) for c in colours]):
        batch = [t for t in tiles if t.colour == colour]
        args = []
        for t in batch:
            x0, y0, x1, y1 = t.window
            inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
            args.append([(names[i], *poses[names[i]]) for i in np.flatnonzero(inside)])
        if client is None:
            results = []
            for t, a in zip(batch, args):
                results.append(solve_tile(path, t, a, options, rho_min))
                done += 1
                if progress is not None:
                    progress(done, rounds * len(tiles))
        else:
            from distributed import as_completed

            futures = [client.submit(solve_tile, path, t, a, options, rho_min, pure=False, retries=2)
                       for t, a in zip(batch, args)]
            for _ in as_completed(futures):
                done += 1
                if progress is not None:
                    progress(done, rounds * len(tiles))
            results = client.gather(futures)
        for r, a, t in zip(results, args, batch):
            for name, pan, tilt, zoom in r["cameras"]:
                poses[name] = (pan, tilt, zoom)
            # What crosses the network for this run, both ways, as Dask pickles it.
            r |= {"pass": step, "sent_bytes": len(pickle.dumps((path, t, a, options, rho_min))),
                  "returned_bytes": len(pickle.dumps(r))}
        reports.extend(results)
    cameras = tuple(c.with_ptz(*poses[c.name]) for c in scene.cameras)
    return TiledSolve(cameras, tiles, reports, rounds * len(colours), time.perf_counter() - t0)


def dask_client(spec: str, timeout_s: float = 10.0):
    """A ``distributed.Client``: ``local`` or ``local:N`` starts a LocalCluster of N workers (default one per core),
    anything else is a scheduler's address, which must answer within ``timeout_s``.

    Raises
    ------
    TilingError
        Without the ``distributed`` package, or when the address does not answer.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise TilingError("--dask: needs the 'distributed' package; pip install 'ptz3d[dask]'") from None
    if spec == "local" or spec.startswith("local:"):
        count = spec.partition(":")[2]
        if count and not (count.isdigit() and int(count) > 0):
            raise TilingError(f"--dask {spec}: the workers after local: must be a positive whole number, for example local:2")
        workers = int(count) if count else (os.cpu_count() or 1)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=50)
        return Client(cluster)
    try:
        return Client(spec, timeout=timeout_s)
    except (OSError, TimeoutError) as err:
        raise TilingError(f"--dask {spec}: no Dask scheduler answered within {timeout_s:g} s ({type(err).__name__}); "
                          "check the address, or use --dask local") from None
