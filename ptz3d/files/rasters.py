"""Raster files: heightmaps and region-of-interest masks (``.npy`` or greyscale PNG).

A heightmap scene (:mod:`ptz3d.terrain`) reads its cell heights from a
``.npy`` array or an 8/16-bit greyscale PNG times ``height_scale`` (metres per
unit of the file; 0.01 for a 16-bit PNG in centimetres). An optional ROI mask
(flat, mesh and heightmap scenes) marks the cells that matter: nonzero = in
the region of interest. Every problem with a file is a
:class:`~ptz3d.errors.RasterError` naming the file, the problem and the fix.

Raster orientation (stated once; every raster file in ptz3d follows it)
------------------------------------------------------------------------
* Files are images: **file row 0 is the north edge** (the top, as an image
  viewer shows it), file column 0 the west edge.
* In memory, ptz3d rasters are ``(ny, nx)`` with **row 0 at the south**
  (y = 0, like :class:`ptz3d.grid.GroundGrid`), so loading flips the rows:
  ``array = file[::-1]``, and writing flips them back.
* Cell ``(r, c)`` of an in-memory raster covers x in ``[c * cell, (c + 1) * cell)``
  and y in ``[r * cell, (r + 1) * cell)``; its sample is the cell centre.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ptz3d.errors import RasterError

if TYPE_CHECKING:  # only for annotations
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
# reading and writing raster files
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
# the region of interest
# --------------------------------------------------------------------------

def roi_mask(scene: Scene, grid: GroundGrid) -> np.ndarray:
    """(ny, nx) bool, the scene's region of interest on its grid.

    The cells of the scene's ``roi_mask`` file (every cell when it has none),
    and always only ground cells: building and obstacle cells are not ROI.
    """
    if scene.roi_mask is None:
        mask = np.ones(grid.shape, dtype=bool)
    else:
        mask = load_roi_mask(scene.roi_mask, grid.shape)
    return mask & grid.ground
