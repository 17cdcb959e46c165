"""Line of sight from camera positions to ground cells, cast when first needed and cached.

Line of sight depends only on a camera's position and the static mesh, never on
its pan, tilt or zoom. A cell is *visible* from a position when it is ground,
lies within ``R(L_max) = f_px(L_max) / rho_min`` of the camera (the most any
zoom can reach) and the segment to it is clear.

Nothing is cast up front. The coverage model asks for the cells under a
camera's current footprint (:meth:`Visibility.ensure`); only those not tested
before are cast, in bounded chunks, and every answer is kept in a per-position
window of one byte per cell (0 untested, 1 hidden, 2 visible) that grows to
the union of the footprints asked for. A camera that moves re-tests only its
new cells. The windows of all positions together stay under a byte budget:
past it the least recently used positions are dropped (and cast again if
needed). So the cost grows with the cells the cameras look at, not with
cameras x every cell in range (1.6e9 rays for 1,000 cameras over 1 km^2).
"""

from __future__ import annotations

import collections
import dataclasses
from typing import NamedTuple, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.camera import PTZCamera
from ptz3d.grid import GroundGrid
from ptz3d.raycast import line_of_sight

UNTESTED, HIDDEN, VISIBLE = 0, 1, 2


@dataclasses.dataclass(frozen=True, eq=False)
class CameraVisibility:
    """What one camera position can ever see, on a window of the grid.

    rows, cols : slice
        The window.
    visible : (h, w) bool
        Ground cells of the window within ``R(L_max)`` and in line of sight.
    """

    rows: slice
    cols: slice
    visible: np.ndarray

    def indices(self, grid: GroundGrid) -> np.ndarray:
        """Sample numbers of the visible samples, sorted."""
        return grid.index[self.rows, self.cols][self.visible]

    def raster(self, grid: GroundGrid) -> np.ndarray:
        """(ny, nx) bool over the whole grid: the domain D_i of the potential map."""
        out = np.zeros(grid.shape, dtype=bool)
        out[self.rows, self.cols] = self.visible
        return out


class Request(NamedTuple):
    """Cells of a window whose line of sight from a camera is wanted.

    camera : PTZCamera
        Its position and its range at full zoom matter.
    rows, cols : slice
        The window.
    need : (h, w) bool
        The cells asked for (cells off the ground or out of range are never visible).
    """

    camera: PTZCamera
    rows: slice
    cols: slice
    need: np.ndarray


class _Window:
    """The tested cells of one camera position: a byte per cell over a window of the grid."""

    __slots__ = ("r0", "c0", "r1", "c1", "state", "flat")

    def __init__(self, r0: int, c0: int, state: np.ndarray):
        self.r0, self.c0, self.state = r0, c0, state
        self.r1, self.c1 = r0 + state.shape[0], c0 + state.shape[1]
        self.flat = state.reshape(-1)                  # a view: the state's bytes in row-major order

    def holds(self, rows: slice, cols: slice) -> bool:
        return self.r0 <= rows.start and rows.stop <= self.r1 and self.c0 <= cols.start and cols.stop <= self.c1

    def view(self, rows: slice, cols: slice) -> np.ndarray:
        return self.state[rows.start - self.r0:rows.stop - self.r0, cols.start - self.c0:cols.stop - self.c0]


class Visibility:
    """Cached line of sight of a grid, per camera position, cast on demand.

    Parameters
    ----------
    grid : GroundGrid
    raycaster : open3d.t.geometry.RaycastingScene or None
        The site's occluders (:func:`ptz3d.raycast.raycasting_scene`); None when nothing occludes.
    rho_min : float
        Density that bounds the range, px/m.
    cache_bytes : int
        Budget of the windows of every position together.
    grow : int
        Cells a window grows by beyond what is asked, so that a camera that
        moves a little does not re-allocate its window at every step.
    """

    def __init__(self, grid: GroundGrid, raycaster, rho_min: float = defaults.RHO_MIN,
                 cache_bytes: int = defaults.VISIBILITY_CACHE_BYTES, grow: int = 16):
        self.grid = grid
        self.raycaster = raycaster
        self.rho_min = rho_min
        self.cache_bytes = int(cache_bytes)
        self.grow = int(grow)
        self._windows: collections.OrderedDict[tuple, _Window] = collections.OrderedDict()
        self._bytes = 0
        self._ranges: dict[tuple, float] = {}
        self.rays_cast = 0

    @property
    def cached_bytes(self) -> int:
        """Bytes held by the windows of every position now."""
        return self._bytes

    def full_range(self, cam: PTZCamera) -> float:
        """``R(L_max)``: the farthest any zoom of the camera covers, metres (kept per lens: asked for every camera)."""
        lens = (cam.hfov, cam.resolution[0], cam.zoom_range[1])
        found = self._ranges.get(lens)
        if found is None:
            found = self._ranges[lens] = float(cam.range(self.rho_min, zoom=cam.zoom_range[1]))
        return found

    def range_window(self, cam: PTZCamera) -> tuple[slice, slice]:
        """The grid window of the bounding box of the camera's range sphere at full zoom."""
        c, r = cam.center, self.full_range(cam)
        return self.grid.window(c[0] - r, c[0] + r, c[1] - r, c[1] + r)

    # ----------------------------------------------------------------------
    # the cache
    # ----------------------------------------------------------------------

    def _window(self, cam: PTZCamera, rows: slice, cols: slice) -> _Window:
        """The window of the camera's position, grown (and re-allocated) to hold ``rows, cols``."""
        key = tuple(cam.position)
        win = self._windows.get(key)
        if win is not None:
            self._windows.move_to_end(key)
            if win.holds(rows, cols):
                return win
        lim_r, lim_c = self.range_window(cam)
        g = self.grow
        r0, r1 = max(rows.start - g, lim_r.start), min(rows.stop + g, lim_r.stop)
        c0, c1 = max(cols.start - g, lim_c.start), min(cols.stop + g, lim_c.stop)
        # What is asked may reach past the range window (a footprint box): hold it anyway.
        r0, r1 = min(r0, rows.start), max(r1, rows.stop)
        c0, c1 = min(c0, cols.start), max(c1, cols.stop)
        if win is not None:
            r0, r1 = min(r0, win.r0), max(r1, win.r1)
            c0, c1 = min(c0, win.c0), max(c1, win.c1)
        state = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
        new = _Window(r0, c0, state)
        if win is not None:
            new.view(slice(win.r0, win.r1), slice(win.c0, win.c1))[...] = win.state
            self._bytes -= win.state.nbytes
        self._windows[key] = new
        self._windows.move_to_end(key)
        self._bytes += state.nbytes
        self._evict()
        return new

    def _evict(self) -> None:
        """Drop the least recently used windows until the cache fits (never the newest, used now)."""
        while self._bytes > self.cache_bytes and len(self._windows) > 1:
            _, win = self._windows.popitem(last=False)
            self._bytes -= win.state.nbytes

    def clear_cache(self) -> None:
        """Forget every cached line of sight."""
        self._windows.clear()
        self._bytes = 0

    # ----------------------------------------------------------------------
    # asking
    # ----------------------------------------------------------------------

    def ensure(self, requests: Sequence[Request]) -> list[np.ndarray]:
        """Cast what the requests need and have not been tested; return what is visible.

        Returns
        -------
        list of (h, w) bool
            For each request, the cells of ``need`` that are visible.
        """
        if not requests:
            return []
        nx = self.grid.shape[1]
        cells, which = [], []
        for k, q in enumerate(requests):
            r, c = np.nonzero(q.need)
            cells.append((r + q.rows.start) * nx + (c + q.cols.start))
            which.append(np.full(len(r), k, dtype=np.int64))
        cell = np.concatenate(cells)
        visible = self.ensure_cells([q.camera for q in requests], np.concatenate(which), cell // nx, cell % nx)
        out, start = [], 0
        for q, part in zip(requests, cells):
            mask = np.zeros(q.need.shape, dtype=bool)
            mask[q.need] = visible[start:start + len(part)]
            out.append(mask)
            start += len(part)
        return out

    def ensure_cells(self, cameras: Sequence[PTZCamera], which: np.ndarray, rows: np.ndarray,
                     cols: np.ndarray) -> np.ndarray:
        """(m,) bool: whether cell ``(rows[k], cols[k])`` is visible from ``cameras[which[k]]``.

        Casts the cells not tested before from that position, each once
        however many cameras of the batch stand there, in one batch of rays
        for all of them; the answers are kept. ``which`` is non-decreasing.
        Cells off the ground, or beyond ``R(L_max)``, are never visible.
        """
        rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
        which = np.asarray(which, dtype=np.int64)
        m = len(rows)
        if m == 0:
            return np.zeros(0, dtype=bool)
        # Runs of consecutive cameras at one position share a window and one lookup.
        bounds = np.searchsorted(which, np.arange(len(cameras) + 1)).tolist()
        runs: list[list] = []          # [key, camera, first cell, end cell]
        for i, cam in enumerate(cameras):
            a, b = bounds[i], bounds[i + 1]
            if a == b:
                continue
            key = cam.position
            if runs and runs[-1][0] == key and runs[-1][3] == a:
                runs[-1][3] = b
            else:
                runs.append([key, cam, a, b])
        starts = np.array([run[2] for run in runs])
        rmin, rmax = np.minimum.reduceat(rows, starts).tolist(), np.maximum.reduceat(rows, starts).tolist()
        cmin, cmax = np.minimum.reduceat(cols, starts).tolist(), np.maximum.reduceat(cols, starts).tolist()
        # Grow every window first: a window re-allocated later in the batch would leave
        # an earlier run's view pointing at the old array.
        union: dict[tuple, list] = {}
        for k, (key, cam, _, _) in enumerate(runs):
            box = union.get(key)
            if box is None:
                union[key] = [cam, rmin[k], rmax[k] + 1, cmin[k], cmax[k] + 1]
            else:
                box[1], box[2] = min(box[1], rmin[k]), max(box[2], rmax[k] + 1)
                box[3], box[4] = min(box[3], cmin[k]), max(box[4], cmax[k] + 1)
        windows = {key: self._window(b[0], slice(b[1], b[2]), slice(b[3], b[4])) for key, b in union.items()}
        state = np.empty(m, dtype=np.uint8)
        lin = np.empty(m, dtype=np.int64)
        for key, _, a, b in runs:
            win = windows[key]
            lin[a:b] = (rows[a:b] - win.r0) * win.state.shape[1] + (cols[a:b] - win.c0)
            state[a:b] = win.flat[lin[a:b]]
        todo = state == UNTESTED
        if todo.any():
            self._test(runs, windows, lin, todo)
            for key, _, a, b in runs:
                if todo[a:b].any():
                    state[a:b] = windows[key].flat[lin[a:b]]
        return state == VISIBLE

    def _test(self, runs: list, windows: dict, lin: np.ndarray, todo: np.ndarray) -> None:
        """Answer the untested cells of ``todo`` in their windows: off the ground or out of range
        hidden, the rest cast in one batch of rays (each window cell once, however many runs ask)."""
        grid = self.grid
        keys = list(windows)
        number = {key: n for n, key in enumerate(keys)}
        first = {}
        for key, cam, _, _ in runs:
            first.setdefault(key, cam)
        wins = [windows[key] for key in keys]
        # Each untested cell as (window number, position in the window), once.
        idx = np.flatnonzero(todo)
        run_start = np.array([run[2] for run in runs])
        run_key = np.array([number[run[0]] for run in runs])
        key = run_key[np.searchsorted(run_start, idx, side="right") - 1]
        # Marks over every window end to end: linear, where a sort of the cells would not be.
        sizes = np.array([w.state.size for w in wins])
        offset = np.concatenate([[0], np.cumsum(sizes)])
        mark = np.zeros(int(offset[-1]), dtype=bool)
        mark[offset[key] + lin[idx]] = True
        code = np.flatnonzero(mark)
        key = np.searchsorted(offset, code, side="right") - 1
        cell = code - offset[key]
        r0 = np.array([w.r0 for w in wins])
        c0 = np.array([w.c0 for w in wins])
        width = np.array([w.state.shape[1] for w in wins])
        flat = (r0[key] + cell // width[key]) * grid.shape[1] + (c0[key] + cell % width[key])
        centre = np.array([first[k].position for k in keys], dtype=float)
        reach = np.array([self.full_range(first[k]) for k in keys])
        p = grid.cells.reshape(-1, 3)[flat]
        ok = grid.ground_flat[flat] & (np.sum((p - centre[key]) ** 2, axis=-1) <= reach[key] ** 2)
        result = np.where(ok, VISIBLE, HIDDEN).astype(np.uint8)
        if self.raycaster is not None and ok.any():
            clear = line_of_sight(self.raycaster, centre[key[ok]], p[ok], chunk=defaults.RAY_CHUNK)
            self.rays_cast += int(ok.sum())
            result[ok] = np.where(clear, VISIBLE, HIDDEN)
        # The codes are sorted by window: one write per window.
        bounds = np.searchsorted(key, np.arange(len(keys) + 1)).tolist()
        for n, win in enumerate(wins):
            if bounds[n + 1] > bounds[n]:
                win.flat[cell[bounds[n]:bounds[n + 1]]] = result[bounds[n]:bounds[n + 1]]

    def visible(self, cam: PTZCamera, rows: slice, cols: slice, need: np.ndarray) -> np.ndarray:
        """(h, w) bool: the cells of ``need`` in the window that are visible from the camera."""
        return self.ensure([Request(cam, rows, cols, need)])[0]

    def visible_cells(self, cam: PTZCamera, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(m,) bool: visibility of single cells (may lie off the grid); cast, not cached, where not known.

        For a few scattered cells, such as under pedestrians, whose windows
        would be large and mostly empty.
        """
        rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
        grid = self.grid
        out = np.zeros(len(rows), dtype=bool)
        ny, nx = grid.shape
        on = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
        on[on] = grid.ground[rows[on], cols[on]]
        if not on.any():
            return out
        p = grid.cells[rows[on], cols[on]]
        r = self.full_range(cam)
        ok = np.sum((p - cam.center) ** 2, axis=-1) <= r * r
        state = np.full(len(p), UNTESTED, dtype=np.uint8)
        win = self._windows.get(tuple(cam.position))
        if win is not None:
            inside = (rows[on] >= win.r0) & (rows[on] < win.r1) & (cols[on] >= win.c0) & (cols[on] < win.c1)
            state[inside] = win.state[rows[on][inside] - win.r0, cols[on][inside] - win.c0]
        todo = ok & (state == UNTESTED)
        clear = ok & (state == VISIBLE)
        if todo.any():
            clear[todo] = True if self.raycaster is None else line_of_sight(self.raycaster, cam.center, p[todo])
            self.rays_cast += int(todo.sum()) if self.raycaster is not None else 0
        out[on] = clear
        return out

    def domain(self, cam: PTZCamera, radius: float | None = None) -> CameraVisibility:
        """Everything the camera's position can see: the domain D_i of its potential map.

        ``radius`` (metres, horizontal) restricts it to a disk around the camera;
        cells outside are reported hidden. Casts every untested cell of it.
        """
        if radius is None:
            rows, cols = self.range_window(cam)
            need = np.ones((rows.stop - rows.start, cols.stop - cols.start), dtype=bool)
        else:
            c = cam.center
            rows, cols = self.grid.window(c[0] - radius, c[0] + radius, c[1] - radius, c[1] + radius)
            p = self.grid.window_points(rows, cols)
            # A hair wider than asked: callers apply their own exact distance test.
            need = (p[..., 0] - c[0]) ** 2 + (p[..., 1] - c[1]) ** 2 <= radius * radius * (1 + 1e-9)
        return CameraVisibility(rows, cols, self.visible(cam, rows, cols, need))
