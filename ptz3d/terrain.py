"""Heightmap scenes: a raster of cell heights, its blocky mesh, and the ROI mask.

A heightmap scene describes a place as a grid of square cells (the scene's
``interval``, 5 m in the ALUL paper's campus), each with one height, read from
a ``.npy`` array or an 8/16-bit greyscale PNG times ``height_scale`` (metres per
unit of the file; 0.01 for a 16-bit PNG in centimetres). Its occluders are the
blocky surface of :func:`heightmap_mesh`; the grid then finds the terrain and
the buildings in it with the same rule as for any mesh
(:func:`ptz3d.mesh.heightmap`), so every metric and controller runs unchanged.
An optional ROI mask (flat, mesh and heightmap scenes) marks the cells that
matter: nonzero = in the region of interest.

Raster orientation (stated once; every raster file in ptz3d follows it)
------------------------------------------------------------------------
* Files are images: **file row 0 is the north edge** (the top, as an image
  viewer shows it), file column 0 the west edge.
* In memory, ptz3d rasters are ``(ny, nx)`` with **row 0 at the south**
  (y = 0, like :class:`ptz3d.grid.GroundGrid`), so loading flips the rows:
  ``array = file[::-1]``, and writing flips them back.
* Cell ``(r, c)`` of an in-memory raster covers x in ``[c * cell, (c + 1) * cell)``
  and y in ``[r * cell, (r + 1) * cell)``; its sample is the cell centre.

Heights are world z in metres (z up), not heights above some ground: the
terrain and the roofs are both in the file, and the grid tells them apart.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from ptz3d.errors import RasterError

if TYPE_CHECKING:  # only for annotations: terrain sits below the grid
    from ptz3d.grid import GroundGrid
    from ptz3d.scene import Scene

RASTER_SUFFIXES = (".npy", ".png")
# Pillow modes of greyscale PNGs: 8-bit, 16-bit (either byte order) and 32-bit integer.
GREY_MODES = ("L", "I;16", "I;16B", "I;16L", "I")
# A mask may also be bilevel.
MASK_MODES = ("1", *GREY_MODES)
_MODE_TEXT = {"RGB": "colour", "RGBA": "colour", "P": "palette (colour)", "LA": "greyscale + alpha",
              "PA": "palette + alpha", "CMYK": "colour", "YCbCr": "colour", "F": "32-bit float"}


# --------------------------------------------------------------------------
# reading raster files
# --------------------------------------------------------------------------

def _read_raster(path: str | Path, what: str, modes: tuple[str, ...]) -> np.ndarray:
    """The raw 2-D array of a ``.npy`` or PNG file, in file orientation (row 0 north)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in RASTER_SUFFIXES:
        raise RasterError(f"{path.name}: a {what} is a .npy array or a greyscale .png, not {suffix or 'a file without suffix'}; convert it")
    if not path.is_file():
        raise RasterError(f"{path.name}: no such {what} file (looked at {path}); fix the path")
    if suffix == ".npy":
        try:
            raw = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as err:
            raise RasterError(f"{path.name}: cannot read it as a .npy array ({type(err).__name__}: {err}); "
                              f"save the {what} with numpy.save") from None
        if not isinstance(raw, np.ndarray) or raw.dtype.kind not in "biuf":
            raise RasterError(f"{path.name}: holds {getattr(raw, 'dtype', type(raw).__name__)}, not numbers; save a 2-D array of numbers")
    else:
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(path) as img:
                fmt, mode = img.format, img.mode
                if fmt != "PNG":
                    raise RasterError(f"{path.name}: is a {fmt} file, not a PNG; save the {what} as a greyscale PNG")
                if mode not in modes:
                    kind = _MODE_TEXT.get(mode, f"mode {mode}")
                    raise RasterError(f"{path.name}: is a {kind} PNG (Pillow mode {mode}); "
                                      f"save the {what} as an 8- or 16-bit greyscale PNG")
                raw = np.asarray(img)
        except RasterError:
            raise
        except (OSError, UnidentifiedImageError, ValueError, SyntaxError, Image.DecompressionBombError) as err:
            raise RasterError(f"{path.name}: cannot read it as a PNG image ({type(err).__name__}: {err}); "
                              f"give a greyscale PNG or a .npy array") from None
    if raw.ndim != 2:
        raise RasterError(f"{path.name}: has shape {raw.shape}, not (rows, columns); give a 2-D {what}")
    if raw.size == 0:
        raise RasterError(f"{path.name}: is empty (shape {raw.shape}); give at least one cell")
    if raw.dtype.kind == "f":
        bad = ~np.isfinite(raw)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise RasterError(f"{path.name}: holds {int(bad.sum())} NaN or infinite values (the first at file row {r}, "
                              f"column {c}); give a finite value in every cell")
    return raw


def load_heightmap(path: str | Path, scale: float = 1.0) -> np.ndarray:
    """Cell heights of a heightmap file, world z in metres.

    Parameters
    ----------
    path : str or Path
        A ``.npy`` 2-D array of numbers, or an 8- or 16-bit greyscale PNG.
        File row 0 is the north edge (module docstring).
    scale : float
        Metres per unit of the file (``height_scale``), > 0.

    Returns
    -------
    (ny, nx) float64
        Row 0 at the south (y = 0): the file's rows flipped.

    Raises
    ------
    RasterError
        Unreadable, colour, non-2-D, empty or non-finite input, or a bad scale.
    """
    if not (np.isfinite(scale) and scale > 0):
        raise RasterError(f"{Path(path).name}: height scale {scale} is not a positive number; give metres per file unit > 0")
    raw = _read_raster(path, "heightmap", GREY_MODES)
    if raw.dtype.kind == "b":
        raise RasterError(f"{Path(path).name}: holds true/false values, not heights; save the heights as numbers")
    return np.ascontiguousarray(raw[::-1], dtype=np.float64) * float(scale)


def load_roi_mask(path: str | Path, shape: tuple[int, int]) -> np.ndarray:
    """The region of interest of a mask file: nonzero cells are in it.

    Parameters
    ----------
    path : str or Path
        A ``.npy`` 2-D array (bool or numbers) or a greyscale / bilevel PNG;
        file row 0 is the north edge (module docstring).
    shape : (ny, nx)
        The grid's shape; the mask must have it.

    Returns
    -------
    (ny, nx) bool
        Row 0 at the south.
    """
    raw = _read_raster(path, "ROI mask", MASK_MODES)
    if tuple(raw.shape) != tuple(shape):
        raise RasterError(f"{Path(path).name}: is {raw.shape[0]} x {raw.shape[1]} cells (rows x columns) but the grid is "
                          f"{shape[0]} x {shape[1]}; give one mask value per grid cell")
    return np.ascontiguousarray(raw[::-1] != 0)


def write_png(path: str | Path, raster: np.ndarray, bits: int = 16) -> None:
    """Write an in-memory raster (row 0 south) as a greyscale PNG (row 0 north).

    raster : (ny, nx) int, values within ``[0, 2**bits - 1]``; ``bits`` is 8 or 16.
    """
    from PIL import Image

    raster = np.asarray(raster)
    top = (1 << bits) - 1
    if raster.ndim != 2 or raster.size == 0 or raster.min() < 0 or raster.max() > top:
        raise ValueError(f"a {bits}-bit PNG holds a non-empty 2-D raster of integers 0..{top}")
    dtype = np.uint16 if bits == 16 else np.uint8
    image = Image.fromarray(np.ascontiguousarray(raster[::-1]).astype(dtype))  # mode I;16 or L
    image.save(path, format="PNG", optimize=True)


def grid_shape(size: tuple[float, float], interval: float) -> tuple[int, int]:
    """``(ny, nx)`` cells of a scene's grid, the same count as :func:`ptz3d.grid.make_grid`."""
    return int(np.floor(size[1] / interval + 1e-9)), int(np.floor(size[0] / interval + 1e-9))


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


# --------------------------------------------------------------------------
# the region of interest
# --------------------------------------------------------------------------

def roi_mask(scene: "Scene", grid: "GroundGrid") -> np.ndarray:
    """(ny, nx) bool, the scene's region of interest on its grid.

    The cells of the scene's ``roi_mask`` file (every cell when it has none),
    and always only ground cells: building and obstacle cells are not ROI.
    """
    if scene.roi_mask is None:
        mask = np.ones(grid.shape, dtype=bool)
    else:
        mask = load_roi_mask(scene.roi_mask, grid.shape)
    return mask & grid.ground
