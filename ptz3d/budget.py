"""The resource budget: how much memory a job may take, and the checks that refuse one before it starts.

Every command estimates what its job needs from what it knows before the work
starts (the scene file, the options), and refuses a job that cannot fit with
a :class:`~ptz3d.errors.BudgetError`: one line with the estimate, the budget,
the field or option to change, a value that would fit, and "or raise
--max-memory". The per-unit costs and the count limits are in
:mod:`ptz3d.defaults` (resource budgets), measured as ``docs/budget.md``
shows; the estimates are upper bounds, so a job that fits runs.

The budget is ``defaults.MEMORY_BUDGET_BYTES`` unless the environment variable
``PTZ3D_MAX_MEMORY`` or the CLI option ``ptz3d --max-memory`` says otherwise
(``32G``, ``512M``, plain bytes); :func:`configure` applies the option.

This module works on plain numbers (sizes, counts, ranges), so the base layer
can hold it; :mod:`ptz3d.site` turns a scene into those numbers.
"""

from __future__ import annotations

import math
import os
import re
from typing import Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.errors import BudgetError, UsageError

ENV_VAR = "PTZ3D_MAX_MEMORY"
RAISE = "or raise --max-memory"

_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
_SIZE = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*([KMGT]?)(?:I?B)?\s*$", re.IGNORECASE)

# Set by configure() from --max-memory; None: the environment or the default.
_option: int | None = None


# --------------------------------------------------------------------------
# the budget
# --------------------------------------------------------------------------

def parse_bytes(text: str) -> int:
    """``"32G"``, ``"512M"``, ``"1.5G"``, ``"64k"`` or plain bytes to bytes (binary units); ValueError otherwise."""
    m = _SIZE.match(str(text))
    if not m:
        raise ValueError(f"{text!r} is not a memory size")
    n = float(m.group(1)) * _UNITS[m.group(2).upper()]
    if not math.isfinite(n) or n < 1 << 20:
        raise ValueError(f"{text!r} is below 1M")
    return int(n)


def _from_env() -> int | None:
    text = os.environ.get(ENV_VAR)
    if text is None or not text.strip():
        return None
    try:
        return parse_bytes(text)
    except ValueError as err:
        raise UsageError(f"{ENV_VAR}: {err}; give for example {ENV_VAR}=16G (or 512M, or bytes)") from None


def configure(max_memory: str | None) -> None:
    """Set the budget of this process from ``--max-memory`` (None: the environment or the default).

    Also checks ``PTZ3D_MAX_MEMORY``, so a bad value is refused before any work.

    Raises
    ------
    UsageError
        A value that is not a memory size.
    """
    global _option
    _option = None
    if max_memory is not None:
        try:
            _option = parse_bytes(max_memory)
        except ValueError as err:
            raise UsageError(f"--max-memory: {err}; give for example --max-memory 32G (or 512M, or bytes)") from None
    _from_env()


def memory_budget() -> int:
    """Bytes a job may take: ``--max-memory``, else ``PTZ3D_MAX_MEMORY``, else ``defaults.MEMORY_BUDGET_BYTES``."""
    if _option is not None:
        return _option
    env = _from_env()
    return env if env is not None else defaults.MEMORY_BUDGET_BYTES


def human(n: float) -> str:
    """Bytes as ``12.3 GiB``, ``456 MiB`` or, below one MiB, ``78 KiB`` (past 10^15 GiB, as a power of ten)."""
    if n >= 2**30 * 10**15:
        return f"10^{len(str(int(n) // 2**30)) - 1} GiB"      # an interval next to 0: past any float
    if n >= 2**30:
        return f"{n / 2**30:.1f} GiB"
    return f"{n / 2**20:.0f} MiB" if n >= 2**20 else f"{max(n, 0) / 2**10:.0f} KiB"


def _where(source) -> str:
    return f"{source}: " if source else ""


def _over(need: int, budget: int) -> str:
    return f"needs about {human(need)}, over the {human(budget)} budget"


# --------------------------------------------------------------------------
# samples: the grid of a scene
# --------------------------------------------------------------------------

def grid_cells(size: Sequence[float], interval: float) -> int:
    """Cells of the ground grid of an ROI ``size`` (metres) sampled every ``interval`` metres."""
    nx, ny = size[0] / interval + 1e-9, size[1] / interval + 1e-9
    if not (math.isfinite(nx) and math.isfinite(ny)):
        return 10 ** 400                  # an interval next to 0 (1e-320 m): more cells than any budget holds
    return int(math.floor(nx)) * int(math.floor(ny))


def site_bytes(size: Sequence[float], interval: float, faces: int = 0, cameras: int | None = None,
               window: int = 0) -> int:
    """Peak memory of a job on a site, bytes: the process, the grid and maps per cell, the mesh, the cameras.

    The line-of-sight cache holds at most a byte per cell per camera
    position, and never more than ``defaults.VISIBILITY_CACHE_BYTES``
    (``cameras=None``: the cap, and no camera counted). ``window``: the
    cells of the largest camera footprint window (:func:`footprint_windows`);
    the batched coverage holds the windows of many cameras in one pass, up to
    ``defaults.COVERAGE_BATCH_CELLS`` cells (or one window, when larger).
    """
    cells = grid_cells(size, interval)
    n = 0 if cameras is None else cameras
    cache = defaults.VISIBILITY_CACHE_BYTES if cameras is None else min(defaults.VISIBILITY_CACHE_BYTES, n * cells)
    batch = min(max(window, n * window), max(window, defaults.COVERAGE_BATCH_CELLS))
    return (defaults.BASE_BYTES + cells * defaults.BYTES_PER_CELL + batch * defaults.BYTES_PER_WINDOW_CELL
            + faces * defaults.BYTES_PER_FACE + n * defaults.BYTES_PER_CAMERA + cache)


def check_samples(size: Sequence[float], interval: float, faces: int = 0, source=None,
                  field: str = "scene.interval", budget: int | None = None, cameras: int | None = None,
                  window: int = 0) -> None:
    """Refuse a site (grid, mesh, cameras) that cannot fit; the line names what to change and a value that fits.

    Raises
    ------
    BudgetError
    """
    budget = memory_budget() if budget is None else budget
    need = site_bytes(size, interval, faces, cameras, window)
    if need <= budget:
        return
    n = cameras or 0
    grid = grid_cells(size, interval) * defaults.BYTES_PER_CELL + window * defaults.BYTES_PER_WINDOW_CELL
    mesh, cams = faces * defaults.BYTES_PER_FACE, n * defaults.BYTES_PER_CAMERA
    # What does not shrink with the interval; the whole cache, as a finer step fills it sooner.
    fixed = defaults.BASE_BYTES + mesh + cams + defaults.VISIBILITY_CACHE_BYTES
    spare = budget - fixed
    where = _where(source)
    if spare > 0 and grid > spare:
        # From the ROI's area, not the cell count: an interval of 1e-300 m has 10^600 cells, past any float.
        fits = math.sqrt((size[0] * size[1] * defaults.BYTES_PER_CELL + window * defaults.BYTES_PER_WINDOW_CELL) / spare)
        factor = fits / interval
        cells = grid_cells(size, interval)
        count = f"{cells:,}" if cells < 10 ** 15 else f"about 10^{len(str(cells)) - 1}"
        shrink = f" or shrink the ROI (size) by {factor:.3g}x per side" if factor < 1e6 else ""
        raise BudgetError(f"{where}{field}: {interval:g} m over {size[0]:g} m x {size[1]:g} m "
                          f"({count} cells) {_over(need, budget)}; raise interval to at least "
                          f"{fits * 1.001:.3g} m{shrink}, {RAISE}")
    if mesh > max(grid, cams) and mesh > budget - defaults.BASE_BYTES - defaults.VISIBILITY_CACHE_BYTES:
        raise BudgetError(f"{where}scene.mesh: its {faces:,} triangles {_over(need, budget)}; "
                          f"simplify the mesh or cut it to the ROI, {RAISE}")
    if cams > max(grid, mesh) and cams > budget - defaults.BASE_BYTES - defaults.VISIBILITY_CACHE_BYTES:
        fits = max(0, (budget - fixed + cams) // defaults.BYTES_PER_CAMERA)
        raise BudgetError(f"{where}cameras: {n:,} cameras {_over(need, budget)}; keep at most {fits:,}, {RAISE}")
    raise BudgetError(f"{where}{field}: {interval:g} m over {size[0]:g} m x {size[1]:g} m {_over(need, budget)}, "
                      f"{human(defaults.BASE_BYTES)} of it the process itself; raise --max-memory to at least "
                      f"{-(-need // 2**20)}M")


# --------------------------------------------------------------------------
# cameras and rays
# --------------------------------------------------------------------------

def check_cameras(n: int, source=None, field: str = "cameras") -> None:
    """Refuse more cameras than ``defaults.MAX_CAMERAS``: a limit on time (their memory is in :func:`site_bytes`).

    Raises
    ------
    BudgetError
    """
    if n > defaults.MAX_CAMERAS:
        seconds = n * defaults.SECONDS_PER_CAMERA
        raise BudgetError(f"{_where(source)}{field}: {n:,} cameras would take about {seconds:,.0f} s per evaluation "
                          f"({defaults.SECONDS_PER_CAMERA * 1e3:g} ms each), over the limit of {defaults.MAX_CAMERAS:,} "
                          f"cameras; split the network into scene files of at most {defaults.MAX_CAMERAS:,} cameras")


def footprint_windows(ranges: np.ndarray, interval: float, size: Sequence[float]) -> np.ndarray:
    """(n,) float, the cells of each camera's footprint window: the square of its range ``R(L)``, within the grid.

    ranges : (n,) float
        Each camera's range at its current zoom, metres (the coverage model
        covers nothing farther, so its footprint lies inside).
    """
    r = np.asarray(ranges, dtype=float)
    with np.errstate(over="ignore"):          # an interval next to 0: capped below inf, so that int() of it holds
        sx = np.minimum(2.0 * r / interval + 1.0, size[0] / interval)
        sy = np.minimum(2.0 * r / interval + 1.0, size[1] / interval)
        return np.minimum(sx * sy, 1e300)


def footprint_rays(ranges: np.ndarray, interval: float, size: Sequence[float]) -> int:
    """Rays one evaluation casts at most: every cell of every camera's footprint window."""
    return int(min(footprint_windows(ranges, interval, size).sum(), 1e300))


def check_rays(ranges: np.ndarray, interval: float, size: Sequence[float], source=None) -> None:
    """Refuse cameras whose first evaluation alone would cast more than ``defaults.MAX_RAYS`` rays.

    The cache keeps their answers within ``defaults.VISIBILITY_CACHE_BYTES``
    (counted in :func:`site_bytes`), so the limit is on time.

    Raises
    ------
    BudgetError
    """
    rays = footprint_rays(ranges, interval, size)
    if rays <= defaults.MAX_RAYS:
        return
    factor = math.sqrt(rays / defaults.MAX_RAYS)
    raise BudgetError(f"{_where(source)}cameras: their footprints hold {rays:,} cells, rays that would take about "
                      f"{rays / defaults.RAYS_PER_SECOND:,.0f} s to cast, over the limit of {defaults.MAX_RAYS:,} rays; "
                      f"raise scene.interval to at least {interval * factor * 1.001:.3g} m, lower the cameras' zoom "
                      f"or use fewer cameras")


# --------------------------------------------------------------------------
# pixels: rendered views, panoramas, extracted views
# --------------------------------------------------------------------------

def view_bytes(sizes: Sequence[tuple[int, int]], depth: bool = False, segmentation: bool = False) -> int:
    """Peak memory of rendering views of these (width, height), bytes, beside the site.

    Every view's images are held until they are written (colour, and depth
    and labels when asked); the GL framebuffer holds one view at a time.
    """
    held = defaults.COLOR_BYTES_PER_PIXEL + depth * defaults.DEPTH_BYTES_PER_PIXEL \
        + segmentation * defaults.SEGMENTATION_BYTES_PER_PIXEL
    pixels = [int(w) * int(h) for w, h in sizes]
    return sum(pixels) * held + max(pixels, default=0) * defaults.FRAMEBUFFER_BYTES_PER_PIXEL


def check_views(sizes: Sequence[tuple[int, int]], fields: Sequence[str], depth: bool = False,
                segmentation: bool = False, source=None, budget: int | None = None, base: int = 0) -> None:
    """Refuse views larger than the GL framebuffer allows, or whose pixels do not fit beside ``base`` bytes.

    ``fields`` names each size in the error (``cameras[0].resolution``).

    Raises
    ------
    BudgetError
    """
    budget = memory_budget() if budget is None else budget
    side = defaults.RENDER_MAX_SIDE
    for (w, h), field in zip(sizes, fields):
        if max(w, h) > side:
            raise BudgetError(f"{_where(source)}{field}: [{w}, {h}] is larger than the {side} x {side} pixels an "
                              f"offscreen GL framebuffer holds; give at most {side} pixels a side, for example "
                              f"{list(_fit_side(w, h, side))}")
    need = base + view_bytes(sizes, depth, segmentation)
    if need > budget:
        k = int(np.argmax([w * h for w, h in sizes]))
        scale = math.sqrt(max(budget - base, 0) / max(need - base, 1))
        w, h = sizes[k]
        raise BudgetError(f"{_where(source)}{fields[k]}: {len(sizes)} views of up to {w} x {h} pixels "
                          f"{_over(need, budget)}; lower the resolution to about {list(_scaled(w, h, scale))}, "
                          f"render fewer cameras, {RAISE}")


def _fit_side(w: int, h: int, side: int) -> tuple[int, int]:
    s = side / max(w, h)
    return max(1, int(w * s)), max(1, int(h * s))


def _scaled(w: int, h: int, s: float) -> tuple[int, int]:
    return max(1, int(w * s * 0.99)), max(1, int(h * s * 0.99))


def check_panorama_render(width: int, field: str = "--width", base: int = 0, budget: int | None = None,
                          rendered: bool = True) -> None:
    """Refuse a panorama ``width`` x ``width / 2`` (rendered: its six cube faces, and the blend) that cannot fit.

    ``rendered=False``: a panorama stitched from images (no GL framebuffer).

    Raises
    ------
    BudgetError
    """
    budget = memory_budget() if budget is None else budget
    face = math.ceil(width / math.pi * defaults.CUBE_FACE_OVERSIZE)
    if rendered and face > defaults.RENDER_MAX_SIDE:
        most = int(defaults.RENDER_MAX_SIDE * math.pi / defaults.CUBE_FACE_OVERSIZE) // 2 * 2
        raise BudgetError(f"{field}: {width} needs cube faces of {face} pixels, larger than the "
                          f"{defaults.RENDER_MAX_SIDE} an offscreen GL framebuffer holds; give at most {most}")
    need = base + width * (width // 2) * defaults.PANORAMA_BYTES_PER_PIXEL
    if need > budget:
        fits = int(math.sqrt(2 * max(budget - base, 0) / defaults.PANORAMA_BYTES_PER_PIXEL)) // 2 * 2
        raise BudgetError(f"{field}: a {width} x {width // 2} panorama {_over(need, budget)}; "
                          f"give at most {fits}, {RAISE}")


def extract_bytes(sizes: Sequence[tuple[int, int]], pano_pixels: int = 0) -> int:
    """Peak memory of cutting views of these (width, height) from a panorama of ``pano_pixels``, bytes."""
    return (defaults.BASE_BYTES + pano_pixels * defaults.PANORAMA_INPUT_BYTES_PER_PIXEL
            + sum(int(w) * int(h) for w, h in sizes) * defaults.EXTRACT_BYTES_PER_PIXEL)


def check_extract(sizes: Sequence[tuple[int, int]], field: str, pano_pixels: int = 0,
                  budget: int | None = None, source=None) -> None:
    """Refuse extracted views (all held until written) that cannot fit; the line names ``field``.

    Raises
    ------
    BudgetError
    """
    budget = memory_budget() if budget is None else budget
    need = extract_bytes(sizes, pano_pixels)
    if need <= budget:
        return
    fixed = extract_bytes([], pano_pixels)
    k = int(np.argmax([w * h for w, h in sizes])) if sizes else 0
    w, h = sizes[k] if sizes else (0, 0)
    scale = math.sqrt(max(budget - fixed, 0) / max(need - fixed, 1))
    fit = _scaled(w, h, scale)
    raise BudgetError(f"{_where(source)}{field}: {len(sizes)} view(s) of up to {w} x {h} pixels {_over(need, budget)}; "
                      f"give at most about {fit[0]}x{fit[1]}, {RAISE}")


# --------------------------------------------------------------------------
# time steps: tracking runs
# --------------------------------------------------------------------------

def track_steps(duration: float, dt: float) -> int:
    """Steps of a tracking run: ``floor(duration / dt) + 1`` (step 0 included)."""
    return int(math.floor(duration / dt + 1e-9)) + 1


def track_bytes(steps: int, cameras: int, pedestrians: int, frames: int = 0) -> int:
    """Memory of a run's records (held, then written as ``steps.jsonl``) and animation frames, bytes."""
    per_step = defaults.TRACK_STEP_BYTES + (cameras + pedestrians) * defaults.TRACK_RECORD_BYTES
    return steps * per_step + frames * defaults.ANIMATION_FRAME_BYTES


def check_track(duration: float, dt: float, cameras: int, pedestrians: int, every: int | None = None,
                base: int = 0, budget: int | None = None) -> None:
    """Refuse a run of more than ``defaults.MAX_TRACK_STEPS`` steps, or whose records and frames cannot fit.

    ``every``: an animation frame every that many steps (None: no animation).

    Raises
    ------
    BudgetError
    """
    budget = memory_budget() if budget is None else budget
    steps = track_steps(duration, dt)
    if steps > defaults.MAX_TRACK_STEPS:
        raise BudgetError(f"--duration: {duration:g} s at --dt {dt:g} s is {steps:,} steps, over the limit of "
                          f"{defaults.MAX_TRACK_STEPS:,}; give --duration at most "
                          f"{(defaults.MAX_TRACK_STEPS - 1) * dt:g} or a larger --dt")
    frames = 0 if every is None else -(-steps // every)
    need = base + track_bytes(steps, cameras, pedestrians, frames)
    if need > budget:
        per_frame = frames * defaults.ANIMATION_FRAME_BYTES
        hint = (f"use --every {-(-every * per_frame // max(budget - need + per_frame, 1))} or --no-animation"
                if frames and budget - need + per_frame > 0 else "a shorter --duration or a larger --dt")
        raise BudgetError(f"--duration: {steps:,} steps of {cameras} cameras and {pedestrians} pedestrians"
                          + (f" with {frames:,} animation frames" if frames else "")
                          + f" {_over(need, budget)}; {hint}, {RAISE}")
