"""Heightmap scenes: the blocky mesh of a raster of cell heights.

A heightmap scene describes a place as a grid of square cells (the scene's
``interval``, 5 m in the ALUL paper's campus), each with one height (the file
is read by :func:`ptz3d.files.rasters.load_heightmap`). Its occluders are the
blocky surface of :func:`heightmap_mesh`; the grid then finds the terrain and
the buildings in it with the same rule as for any mesh
(:func:`ptz3d.mesh.heightmap`), so every metric and controller runs unchanged.

In memory a heightmap is ``(ny, nx)`` with row 0 at the south (y = 0), and
cell ``(r, c)`` covers x in ``[c * cell, (c + 1) * cell)``, y in
``[r * cell, (r + 1) * cell)`` (the raster orientation of
:mod:`ptz3d.files.rasters`). Heights are world z in metres (z up), not heights
above some ground: the terrain and the roofs are both in the raster, and the
grid tells them apart.
"""

from __future__ import annotations

import numpy as np
import trimesh


# --------------------------------------------------------------------------
# the mesh of a heightmap
# --------------------------------------------------------------------------

def _quads(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(4k, 3)`` and triangles ``(2k, 3)`` of ``k`` quads ``(k, 4, 3)`` (corners counter-clockwise)."""
    k = len(corners)
    base = 4 * np.arange(k)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return corners.reshape(-1, 3), faces


def heightmap_mesh(heights: np.ndarray, cell: float) -> trimesh.Trimesh:
    """The blocky surface of a heightmap: a flat top per cell, vertical walls between.

    Every cell is a square at its height; wherever two neighbouring cells
    differ, a vertical wall joins them, and around the border walls run down to
    the lowest height, so the surface is closed from above. Tops face up, walls
    face the lower side. The mesh has no bottom (a ray cast up from below meets
    the cell tops, which :func:`ptz3d.mesh.heightmap` relies on to keep raised
    terrain as terrain).

    Parameters
    ----------
    heights : (ny, nx) float
        World z of each cell, metres; row 0 at the south (module docstring).
    cell : float
        Cell side, metres: cell ``(r, c)`` spans x in ``[c cell, (c+1) cell]``,
        y in ``[r cell, (r+1) cell]``.

    Returns
    -------
    trimesh.Trimesh
        ``2 nx ny`` top triangles plus 2 per wall, world metres, z up.
    """
    z = np.asarray(heights, dtype=np.float64)
    if z.ndim != 2 or z.size == 0 or not np.isfinite(z).all():
        raise ValueError(f"heights must be a non-empty finite (ny, nx) array, got shape {z.shape}")
    if not cell > 0:
        raise ValueError(f"cell must be positive metres, got {cell}")
    ny, nx = z.shape
    x = np.arange(nx + 1) * float(cell)
    y = np.arange(ny + 1) * float(cell)
    # Tops: corners (x0, y0), (x1, y0), (x1, y1), (x0, y1) counter-clockwise from above.
    r, c = np.mgrid[0:ny, 0:nx]
    r, c, h = r.ravel(), c.ravel(), z.ravel()
    tops = np.stack([
        np.stack([x[c], y[r], h], -1), np.stack([x[c + 1], y[r], h], -1),
        np.stack([x[c + 1], y[r + 1], h], -1), np.stack([x[c], y[r + 1], h], -1),
    ], axis=1)
    # Walls: pad with the lowest height, so that the border is a wall down to it.
    p = np.pad(z, 1, constant_values=z.min())
    # Between columns: boundary k (x = x[k]) of row r separates p[r+1, k] (west) and p[r+1, k+1] (east).
    west, east = p[1:-1, :-1], p[1:-1, 1:]
    rr, kk = np.nonzero(west != east)
    lo, hi = np.minimum(west, east)[rr, kk], np.maximum(west, east)[rr, kk]
    # Corners (y0, lo), (y1, lo), (y1, hi), (y0, hi) at x = x[k] face +x; flipped when the east is higher.
    xs = x[kk]
    cols = np.stack([
        np.stack([xs, y[rr], lo], -1), np.stack([xs, y[rr + 1], lo], -1),
        np.stack([xs, y[rr + 1], hi], -1), np.stack([xs, y[rr], hi], -1),
    ], axis=1)
    flip = east[rr, kk] > west[rr, kk]
    cols[flip] = cols[flip][:, ::-1]
    # Between rows: boundary k (y = y[k]) of column c separates p[k, c+1] (south) and p[k+1, c+1] (north).
    south, north = p[:-1, 1:-1], p[1:, 1:-1]
    kk, cc = np.nonzero(south != north)
    lo, hi = np.minimum(south, north)[kk, cc], np.maximum(south, north)[kk, cc]
    # Corners (x0, lo), (x1, lo), (x1, hi), (x0, hi) at y = y[k] face -y; flipped when the south is higher.
    ys = y[kk]
    rows = np.stack([
        np.stack([x[cc], ys, lo], -1), np.stack([x[cc + 1], ys, lo], -1),
        np.stack([x[cc + 1], ys, hi], -1), np.stack([x[cc], ys, hi], -1),
    ], axis=1)
    flip = south[kk, cc] > north[kk, cc]
    rows[flip] = rows[flip][:, ::-1]
    vertices, faces = _quads(np.concatenate([tops, cols, rows]))
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
