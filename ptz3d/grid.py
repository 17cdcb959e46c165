"""The ground sampling grid X and its masks.

Samples sit at cell centres: sample (row r, column c) is the ground point
``((c + 0.5) * interval, (r + 0.5) * interval, z)``, so a 100 m x 100 m ROI at
interval 1 has the papers' 100 x 100 samples. Rasters are ``(ny, nx)`` arrays,
row = y index, column = x index. Building cells are not ground and are not
samples; the ground samples are numbered 0..N-1 in row-major order and every
per-sample array in ptz3d is indexed that way.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.scene import Building, Scene


@dataclasses.dataclass(frozen=True, eq=False)
class GroundGrid:
    """Sampling grid of a scene.

    Attributes
    ----------
    interval : float
        Sample spacing, metres.
    xs : (nx,) float
        Sample x coordinates (column centres), metres.
    ys : (ny,) float
        Sample y coordinates (row centres), metres.
    height : (ny, nx) float
        Ground height at each cell, metres (0 on flat scenes).
    building : (ny, nx) bool
        Cells covered by a building footprint.
    edge : (ny, nx) bool
        The outermost ring of cells of the ROI.
    index : (ny, nx) int64
        Sample number of each ground cell, -1 for non-ground cells.
    points : (N, 3) float
        World coordinates of the N ground samples.
    cells : (ny, nx, 3) float
        World coordinates of every cell centre (ground or not).
    surface : (ny, nx) float
        Height of the top surface, metres: roofs on building and obstacle
        cells, the ground elsewhere.
    """

    interval: float
    xs: np.ndarray
    ys: np.ndarray
    height: np.ndarray
    building: np.ndarray
    edge: np.ndarray
    index: np.ndarray
    points: np.ndarray
    cells: np.ndarray
    surface: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.index.shape

    @functools.cached_property
    def height_range(self) -> tuple[float, float]:
        """Lowest and highest ground cell, metres (the footprint window bounds both)."""
        return float(self.height.min()), float(self.height.max())

    @functools.cached_property
    def ground(self) -> np.ndarray:
        """(ny, nx) bool, cells that are samples (read-only)."""
        out = self.index >= 0
        out.flags.writeable = False
        return out

    @functools.cached_property
    def ground_flat(self) -> np.ndarray:
        """(ny * nx,) bool, :attr:`ground` by flat cell number ``row * nx + col`` (read-only)."""
        return np.ascontiguousarray(self.ground).reshape(-1)

    @functools.cached_property
    def height_flat(self) -> np.ndarray:
        """(ny * nx,) float, the ground height by flat cell number (read-only)."""
        out = np.ascontiguousarray(self.height, dtype=float).reshape(-1)
        out.flags.writeable = False
        return out

    @functools.cached_property
    def index_flat(self) -> np.ndarray:
        """(ny * nx,) int64, the sample number by flat cell number, -1 off the ground (read-only)."""
        out = np.ascontiguousarray(self.index).reshape(-1)
        out.flags.writeable = False
        return out

    @property
    def n_samples(self) -> int:
        return len(self.points)

    def window(self, xmin: float, xmax: float, ymin: float, ymax: float) -> tuple[slice, slice]:
        """Row and column slices of the cells whose centres fall in a box (empty if none)."""
        h = self.interval
        c0 = max(int(np.ceil(xmin / h - 0.5)), 0)
        c1 = min(int(np.floor(xmax / h - 0.5)) + 1, len(self.xs))
        r0 = max(int(np.ceil(ymin / h - 0.5)), 0)
        r1 = min(int(np.floor(ymax / h - 0.5)) + 1, len(self.ys))
        return slice(r0, max(r0, r1)), slice(c0, max(c0, c1))

    def window_points(self, rows: slice, cols: slice) -> np.ndarray:
        """(h, w, 3) world coordinates of the cells of a window (ground or not); a view."""
        return self.cells[rows, cols]

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of the cell containing each point (may lie off the grid).

        xy : (m, 2) float, metres.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        c = np.floor(xy[:, 0] / self.interval).astype(int)
        r = np.floor(xy[:, 1] / self.interval).astype(int)
        # A point on the far ROI border belongs to the last cell.
        c = np.where(c == len(self.xs), c - 1, c)
        r = np.where(r == len(self.ys), r - 1, r)
        return r, c

    def nearest_sample(self, xy: np.ndarray) -> np.ndarray:
        """Sample number of the cell containing each ground point; -1 off the grid or off the ground.

        xy : (m, 2) float, metres.
        """
        r, c = self.cell_of(xy)
        ok = (c >= 0) & (c < len(self.xs)) & (r >= 0) & (r < len(self.ys))
        out = np.full(len(r), -1, dtype=np.int64)
        out[ok] = self.index[r[ok], c[ok]]
        return out

    def cell_under(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of the cell containing each point, the nearest edge cell for a point off the grid.

        xy : (m, 2) float, metres.
        """
        r, c = self.cell_of(xy)
        return np.clip(r, 0, len(self.ys) - 1), np.clip(c, 0, len(self.xs) - 1)

    def ground_height(self, xy: np.ndarray) -> np.ndarray:
        """(m,) the terrain height under each point, metres: the one rule for what stands on the ground.

        The height of the cell under the point (:meth:`cell_under`). On an
        obstacle cell it is the terrain under the obstacle (``height`` never
        holds a roof), and 0 on a flat scene.

        xy : (m, 2) float, metres.
        """
        return self.height[self.cell_under(xy)].astype(float)

    def aim_point(self, cam: PTZCamera, rounds: int = 8) -> np.ndarray | None:
        """Where the camera's optical axis meets the terrain (:meth:`ground_height`), or None above the horizon.

        Fixed-point rounds of the plane intersection: the plane at the height
        under the last point, starting under the camera, until the height no
        longer changes (at once on flat ground).
        """
        z = float(self.ground_height(np.asarray(cam.position[:2], dtype=float)[None])[0])
        point = None
        for _ in range(rounds):
            point = cam.aim_point(z)
            if point is None:
                return None
            z_next = float(self.ground_height(point[None, :2])[0])
            if z_next == z:
                break
            z = z_next
        return point

    def samples_in_disk(self, center: tuple[float, float], radius: float) -> np.ndarray:
        """Sample numbers within ``radius`` of ``center`` (inclusive), sorted."""
        rows, cols = self.window(center[0] - radius, center[0] + radius, center[1] - radius, center[1] + radius)
        p = self.window_points(rows, cols)
        inside = (p[..., 0] - center[0]) ** 2 + (p[..., 1] - center[1]) ** 2 <= radius * radius * (1 + 1e-12)
        idx = self.index[rows, cols][inside]
        return np.sort(idx[idx >= 0])

    def to_raster(self, values: np.ndarray, fill: float = np.nan) -> np.ndarray:
        """Per-sample values ``(N,)`` to a ``(ny, nx)`` raster, ``fill`` off the ground."""
        values = np.asarray(values)
        out = np.full(self.shape, fill, dtype=np.result_type(values.dtype, type(fill)))
        out[self.ground] = values
        return out


def cell_centres_within(bounds: tuple[float, float, float, float], step: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y), flat: the centres of the cells of a grid of side ``step`` from (0, 0) that meet ``bounds`` =
    (x0, y0, x1, y1), metres. Where a grid of that step would put its samples in the box, without building it."""
    x0, y0, x1, y1 = bounds
    cx = (np.arange(np.floor(x0 / step), np.ceil(x1 / step)) + 0.5) * step
    cy = (np.arange(np.floor(y0 / step), np.ceil(y1 / step)) + 0.5) * step
    x, y = np.meshgrid(cx, cy)
    return x.ravel(), y.ravel()


def _footprint(xs: np.ndarray, ys: np.ndarray, b: Building) -> tuple[slice, slice]:
    """Rows and columns of the cell centres inside a building's footprint (borders included)."""
    x0, y0 = b.corner
    cols = slice(int(np.searchsorted(xs, x0, side="left")), int(np.searchsorted(xs, x0 + b.size[0], side="right")))
    rows = slice(int(np.searchsorted(ys, y0, side="left")), int(np.searchsorted(ys, y0 + b.size[1], side="right")))
    return rows, cols


def building_mask(xs: np.ndarray, ys: np.ndarray, buildings: tuple[Building, ...]) -> np.ndarray:
    """(ny, nx) bool: cell centres inside any building footprint (borders included).

    xs, ys : (nx,), (ny,) float, increasing cell centres, metres.
    """
    mask = np.zeros((len(ys), len(xs)), dtype=bool)
    for b in buildings:
        mask[_footprint(xs, ys, b)] = True
    return mask


def make_grid(scene: Scene, mesh=None, raycaster=None) -> GroundGrid:
    """The sampling grid of a scene at its interval.

    A scene without terrain of its own has flat ground at z = 0 and its box
    buildings. With a mesh file or a heightmap, the ground comes from the
    mesh's heightmap (:func:`ptz3d.mesh.heightmap`): cells standing more than
    0.5 m above the terrain are obstacles, like buildings, and every ground
    sample sits on the mesh surface.

    Parameters
    ----------
    mesh : trimesh.Trimesh, optional
        The scene's occluders (:func:`ptz3d.site.scene_mesh`); needed when the
        scene brings its own terrain (``scene.has_terrain``).
    raycaster : open3d.t.geometry.RaycastingScene, optional
        The mesh's, to avoid building it twice.
    """
    h = scene.interval
    nx = int(np.floor(scene.size[0] / h + 1e-9))
    ny = int(np.floor(scene.size[1] / h + 1e-9))
    xs = (np.arange(nx) + 0.5) * h
    ys = (np.arange(ny) + 0.5) * h
    building = building_mask(xs, ys, scene.buildings)
    height = np.zeros((ny, nx))
    surface = np.zeros((ny, nx))
    for b in scene.buildings:
        inside = _footprint(xs, ys, b)
        surface[inside] = np.maximum(surface[inside], b.size[2])
    if scene.has_terrain:
        from ptz3d.mesh import heightmap

        if mesh is None:
            raise ValueError(f"scene {scene.name} brings its own terrain: pass its mesh (ptz3d.site.scene_mesh) to make_grid")
        hm = heightmap(mesh, xs, ys, raycaster=raycaster)
        building |= hm.obstacle
        height = np.where(np.isfinite(hm.top) & ~hm.obstacle, hm.top, hm.ground)
        surface = np.where(np.isfinite(hm.top), np.maximum(hm.top, surface), np.maximum(height, surface))
    edge = np.zeros((ny, nx), dtype=bool)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    ground = ~building
    index = np.full((ny, nx), -1, dtype=np.int64)
    index[ground] = np.arange(int(ground.sum()))
    x, y = np.meshgrid(xs, ys)
    cells = np.stack([x, y, height], axis=-1)
    return GroundGrid(interval=h, xs=xs, ys=ys, height=height, building=building, edge=edge, index=index,
                      points=cells[ground], cells=cells, surface=surface)


