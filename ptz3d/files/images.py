"""Image files as 8-bit RGB: photos, rendered views and equirectangular panoramas.

Every image a command reads becomes ``(H, W, 3)`` uint8 here, whatever its
bit depth, so that the rest of ptz3d sees one kind of pixel:

* 8-bit images (RGB, RGBA, palette, greyscale) as Pillow converts them;
* 16-bit images are scaled by 1/257 (65535 -> 255), not clipped;
* float images (a TIFF of mode ``F``) in [0, 1] are scaled by 255; any other
  range is stretched from its minimum to its maximum.

A missing file says "no such file"; an unreadable one names the formats. A
panorama is also checked to be 360 x 180 degrees (width twice the height,
within a pixel) and at least :data:`PANORAMA_MIN` pixels: anything else is
refused, not guessed at.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ptz3d.errors import UsageError

# The smallest panorama read, (width, height) pixels: 64 x 32 is 5.6 degrees a pixel,
# coarser than any camera view could use.
PANORAMA_MIN = (64, 32)
# Pillow modes of 16-bit greyscale images (either byte order).
MODES_16BIT = ("I;16", "I;16B", "I;16L", "I;16N")


def to_rgb8(pixels: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` uint8 of an image array of any depth: ``(H, W)`` grey or ``(H, W, C)``, C = 1, 3 or 4.

    uint8 is kept; uint16 (and wider integers) are divided by 257 when they fit
    16 bits, else stretched from 0 to their maximum; floats in [0, 1] are times
    255, other float ranges are stretched from their minimum to their maximum
    (NaN is 0). An alpha channel is dropped.
    """
    a = np.asarray(pixels)
    if a.ndim == 3 and a.shape[2] in (2, 4):
        a = a[..., :-1]  # drop alpha
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.dtype == np.uint8:
        out = a
    elif a.dtype.kind in "ui" or a.dtype == bool:
        a = a.astype(np.int64)
        top = int(a.max(initial=0))
        lo = min(int(a.min(initial=0)), 0)
        if lo == 0 and top <= 0xFFFF:
            out = np.round(a / 257.0).astype(np.uint8)  # 65535 / 257 = 255 exactly
        else:
            out = np.round((a - lo) * (255.0 / max(top - lo, 1))).astype(np.uint8)
    elif a.dtype.kind == "f":
        a = np.where(np.isfinite(a), a, np.nan).astype(np.float64)
        lo, hi = (float(np.nanmin(a)), float(np.nanmax(a))) if np.isfinite(a).any() else (0.0, 1.0)
        if lo >= 0.0 and hi <= 1.0:
            lo, hi = 0.0, 1.0
        scaled = (np.nan_to_num(a, nan=lo) - lo) * (255.0 / (hi - lo) if hi > lo else 0.0)
        out = np.clip(np.round(scaled), 0, 255).astype(np.uint8)
    else:
        raise ValueError(f"cannot make 8-bit colour of dtype {a.dtype}")
    if out.ndim == 2:
        out = np.repeat(out[..., None], 3, axis=2)
    return np.ascontiguousarray(out)


def read_rgb8(path: str | Path, what: str = "image") -> np.ndarray:
    """An image file as ``(H, W, 3)`` uint8 RGB (:func:`to_rgb8`); a problem is one :class:`UsageError` line.

    ``what`` names the file in the message ("panorama", "image").
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.exists():
        raise UsageError(f"{path}: no such file; check the path of the {what}")
    if not path.is_file():
        raise UsageError(f"{path}: not a file; give the {what}'s image file (PNG, JPEG or TIFF)")
    try:
        with Image.open(path) as im:
            if im.mode in MODES_16BIT or im.mode in ("I", "F"):
                pixels = np.asarray(im)
            else:
                pixels = np.asarray(im.convert("RGB"))
    except (OSError, UnidentifiedImageError, ValueError, SyntaxError, Image.DecompressionBombError) as err:
        raise UsageError(f"{path}: cannot read the {what} ({type(err).__name__}); give a PNG or JPEG (or TIFF) file") from None
    return to_rgb8(pixels)


def read_panorama(path: str | Path) -> np.ndarray:
    """An equirectangular panorama as ``(H, W, 3)`` uint8, checked: width twice the height, at least :data:`PANORAMA_MIN`."""
    pano = read_rgb8(path, "panorama")
    h, w = pano.shape[:2]
    if abs(w - 2 * h) > 1:
        raise UsageError(f"{path}: {w}x{h} is not an equirectangular panorama (its width must be twice its height); "
                         "give a full 360 x 180 degree panorama")
    if w < PANORAMA_MIN[0] or h < PANORAMA_MIN[1]:
        raise UsageError(f"{path}: a {w}x{h} panorama is too small to cut views from; give one of at least "
                         f"{PANORAMA_MIN[0]}x{PANORAMA_MIN[1]} pixels")
    return pano
