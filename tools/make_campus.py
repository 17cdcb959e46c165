#!/usr/bin/env python3
"""Write the bundled campus, a heightmap scene after the ALUL paper's Figure 1.

    .venv/bin/python tools/make_campus.py [-o assets/campus] [--report]

Writes campus.toml, campus_heights.png (16-bit, centimetres: height_scale 0.01)
and campus_roi.png (8-bit, 255 = in the region of interest). Deterministic:
the same files every run (tests/test_terrain.py compares them with the
committed ones).

The campus (Veluchamy & Anderson, section IV: "cells of 5x5 meters ... an ROI
of 1708 cells of the 7957 cells in the entire map ... five cameras A-E"),
synthetic, in cells of 5 m, 109 x 73 = 7957 of them (545 m x 365 m):

* ground on terraces: 0 m in the south, 0.75 m and 1.5 m further north, and an
  upper terrace at 6 m in the east behind a retaining wall 5.25-6 m high (which
  a target may not climb: more than 5 m between neighbouring cells), reached
  by a ramp road of 16 cells (4 % to 6 % slope) north of the wall; the ground
  rises to the north and east only, so the grid's terrain rule (a 60 m grey
  opening) keeps every terrace as terrain;
* office buildings of 8-30 m, none holding a 60 m x 60 m square (so the rule
  sees each as a building), flat roofs at whole quarter metres;
* the ROI: walkways, plazas and lawns between the buildings, not the roads,
  parking lots or building footprints;
* five PTZ cameras A-E on building corners and poles, 6-15 m above the
  ground, each with a fixed tilt and zoom (``tilt_range``, ``zoom_range``
  pinned) so that only the pan moves, as in the paper. They are wide-angle
  (110 degrees) 8K cameras: the paper's ROI "requir[es] a wide-field of view",
  and at 7680 px they still reach about 108 m at 25 px/m. One camera at its
  best pan then covers 47-81 % of what it can see over all its pans (the
  paper's Table I: 59-95 %).

Heights are whole quarter metres: exact in centimetres and in the float32
raycaster, so the grid reproduces them exactly.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.files.atomic import atomic_path, atomic_write_text
from ptz3d.files.rasters import write_png
from ptz3d.files.scene_writer import scene_to_dict, toml_dumps
from ptz3d.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
NAME = "campus"
CELL = 5.0                 # metres, the paper's cells
NX, NY = 109, 73           # 7957 cells
HEIGHT_SCALE = 0.01        # metres per unit of the 16-bit PNG
RESOLUTION = (7680, 4320)  # 8K wide-angle cameras: 110 degrees and still about 110 m of range at 25 px/m

# Ground, metres: terraces rising north (by row) ...
TERRACES = ((0, 0.0), (24, 0.75), (40, 1.5))          # (first row, height)
# ... and the upper terrace in the east, behind a wall south of RAMP_ROW.
UPPER_COL, UPPER = 80, 6.0
RAMP_COLS, RAMP_ROW = (64, 80), 40                    # ramp road up to the upper terrace

# Buildings: (first column, first row, columns, rows, height above the highest ground under it, m).
BUILDINGS = (
    (4, 4, 12, 10, 12.0),     # SW offices
    (20, 3, 10, 8, 8.0),      # annex
    (34, 8, 8, 12, 22.0),     # south tower
    (47, 6, 12, 9, 15.0),     # south-east offices
    (4, 24, 9, 14, 18.0),     # west wing
    (18, 26, 8, 9, 10.0),     # cafeteria
    (50, 30, 6, 6, 26.0),     # central tower, on the quad
    (58, 22, 5, 14, 14.0),    # east wing
    (4, 48, 10, 10, 16.0),    # north-west labs
    (20, 50, 12, 7, 9.0),     # library
    (36, 52, 10, 10, 30.0),   # headquarters
    (52, 56, 9, 8, 12.0),     # north offices
    (84, 8, 10, 11, 20.0),    # terrace offices south
    (98, 20, 8, 10, 10.0),    # terrace annex
    (84, 58, 12, 8, 18.0),    # terrace offices north
    (100, 44, 6, 9, 24.0),    # terrace tower
)

# Region of interest: rectangles (first column, first row, columns, rows), buildings taken out.
ROI_PARTS = (
    (26, 20, 30, 20),   # the central quad: plaza and lawns
    (14, 38, 66, 6),    # the promenade, west to east, up the ramp and along the wall's foot
    (47, 15, 12, 5),    # the south lawn
    (42, 6, 5, 14),     # the south mall
    (64, 41, 16, 6),    # the ramp road's walkway
    (80, 38, 20, 20),   # the upper terrace plaza
    (13, 20, 5, 18),    # west walk
    (36, 44, 10, 8),    # headquarters forecourt
    (46, 44, 6, 10),    # north lawn
)

# Cameras: name, (x, y) metres, height above the ground there (m), pan, tilt, hfov (degrees).
CAMERAS = (
    ("A", (67.0, 192.0), 8.0, 20.0, 20.0, 110.0),     # pole at the west wing's north-east corner
    ("B", (247.0, 146.0), 12.0, 170.0, 20.0, 110.0),  # corner of the central tower
    ("C", (318.0, 196.0), 8.0, 160.0, 25.0, 110.0),    # pole at the foot of the ramp and the wall
    ("D", (428.0, 253.0), 10.0, 330.0, 30.0, 110.0),  # pole on the upper terrace plaza
    ("E", (222.0, 103.0), 10.0, 110.0, 20.0, 110.0),  # pole where the south mall meets the quad
)


HEADER = """\
# A synthetic corporate campus after the ALUL paper's Figure 1 (Veluchamy & Anderson):
# 109 x 73 cells of 5 m (interval), heights in centimetres in campus_heights.png
# (file row 0 = north), the region of interest in campus_roi.png, five PTZ cameras
# A-E whose tilt and zoom are pinned by their ranges (only the pan moves).
# Written by tools/make_campus.py; edit that and run it again rather than this file.
"""


def ground() -> np.ndarray:
    """(NY, NX) ground height, metres, row 0 south: non-decreasing north and east."""
    z = np.zeros((NY, NX))
    for row, h in TERRACES:
        z[row:] = h
    c0, c1 = RAMP_COLS
    ramp = TERRACES[-1][1] + 0.25 * (np.arange(c0, c1) - (c0 - 1))
    z[RAMP_ROW:, c0:c1] = np.maximum(z[RAMP_ROW:, c0:c1], ramp)
    z[:, UPPER_COL:] = UPPER
    return z


def building_mask() -> np.ndarray:
    """(NY, NX) bool, the buildings' cells."""
    mask = np.zeros((NY, NX), dtype=bool)
    for c, r, w, h, _ in BUILDINGS:
        mask[r:r + h, c:c + w] = True
    return mask


def heights() -> np.ndarray:
    """(NY, NX) top of each cell, metres, row 0 south: ground, or a building's flat roof."""
    z = ground()
    for c, r, w, h, tall in BUILDINGS:
        z[r:r + h, c:c + w] = z[r:r + h, c:c + w].max() + tall
    return z


def roi() -> np.ndarray:
    """(NY, NX) bool, the region of interest (no building cell)."""
    mask = np.zeros((NY, NX), dtype=bool)
    for c, r, w, h in ROI_PARTS:
        mask[r:r + h, c:c + w] = True
    return mask & ~building_mask()


def cameras() -> tuple[PTZCamera, ...]:
    """The five cameras, tilt and zoom pinned by their ranges (only the pan moves)."""
    z = ground()
    out = []
    for name, (x, y), up, pan, tilt, hfov in CAMERAS:
        base = z[int(y // CELL), int(x // CELL)]
        t = math.radians(tilt)
        out.append(PTZCamera(name, (x, y, base + up), pan=math.radians(pan), tilt=t, zoom=1.0, hfov=math.radians(hfov),
                             resolution=RESOLUTION, zoom_range=(1.0, 1.0), tilt_range=(t, t)))
    return tuple(out)


def write_campus(folder: str | Path) -> Path:
    """Write campus_heights.png, campus_roi.png and campus.toml into ``folder``; return the scene file."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    units = np.rint(heights() / HEIGHT_SCALE).astype(np.int64)
    for name, raster, bits in (("campus_heights.png", units, 16), ("campus_roi.png", np.where(roi(), 255, 0), 8)):
        with atomic_path(folder / name) as tmp:
            write_png(tmp, raster, bits)
    scene = Scene(NAME, (NX * CELL, NY * CELL), CELL, cameras=cameras(), heightmap=(folder / "campus_heights.png").resolve(),
                  height_scale=HEIGHT_SCALE, roi_mask=(folder / "campus_roi.png").resolve())
    path = folder / f"{NAME}.toml"
    atomic_write_text(path, HEADER + toml_dumps(scene_to_dict(scene, relative_to=folder.resolve())))
    return path


# --------------------------------------------------------------------------
# the report: how much of the ROI each camera covers
# --------------------------------------------------------------------------

def coverage_report(scene_path: str | Path, pan_step: float = 10.0) -> dict:
    """Per camera: ROI cells covered at its best pan and over all pans (every ``pan_step`` degrees).

    Uses the one coverage model (:func:`ptz3d.coverage.covered_samples`) on
    :meth:`ptz3d.control.Problem.from_scene`.
    """
    from ptz3d.alul import max_alul
    from ptz3d.control import Problem
    from ptz3d.coverage import covered_samples
    from ptz3d.files.rasters import roi_mask
    from ptz3d.files.scene_file import read_scene

    scene = read_scene(scene_path)
    p = Problem.from_scene(scene)
    grid = p.grid
    in_roi = roi_mask(scene, grid)[grid.ground]  # (N,) per sample
    n_roi = int(in_roi.sum())
    pans = np.radians(np.arange(0.0, 360.0, pan_step))
    out = {"cells": grid.shape[0] * grid.shape[1], "roi_cells": n_roi, "buildings": None, "cameras": []}
    seen_any = np.zeros(grid.n_samples, dtype=bool)
    best_cams = []
    for cam in scene.cameras:
        variants = [cam.with_ptz(pan=float(a)) for a in pans]
        cov = covered_samples(variants, grid, p.visibility)
        counts = np.array([np.count_nonzero(in_roi[idx]) for idx in cov.indices])
        union = cov.covered & in_roi
        seen_any |= union
        best = int(np.argmax(counts))
        best_cams.append(variants[best])
        out["cameras"].append({
            "name": cam.name, "height": cam.position[2], "tilt": round(math.degrees(cam.tilt), 6),
            "hfov": round(math.degrees(cam.hfov), 6), "range_m": round(cam.range(p.rho_min), 1),
            "best_pan": float(np.degrees(pans[best])), "best_pan_cells": int(counts[best]),
            "best_pan_fraction": counts[best] / n_roi, "union_cells": int(union.sum()),
            "union_fraction": union.sum() / n_roi, "best_of_union": counts[best] / max(1, union.sum()),
        })
    at_best = covered_samples(best_cams, grid, p.visibility).covered & in_roi
    hole = grid.to_raster(in_roi & ~at_best, fill=False).astype(bool)
    out.update(
        never_covered=int((in_roi & ~seen_any).sum()),
        all_best_cells=int(at_best.sum()), all_best_fraction=at_best.sum() / n_roi,
        all_best_max_alul_cells=max_alul(hole, 1.0),
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "assets" / "campus")
    ap.add_argument("--report", action="store_true", help="also print each camera's coverage of the ROI")
    args = ap.parse_args()
    toml = write_campus(args.output)
    for p in sorted(args.output.iterdir()):
        print(f"wrote {p} ({p.stat().st_size} bytes)")
    if args.report:
        r = coverage_report(toml)
        print(f"{r['cells']} cells, {r['roi_cells']} in the ROI, {len(BUILDINGS)} buildings")
        for c in r["cameras"]:
            print(f"  {c['name']}: {c['height']:.2f} m, tilt {c['tilt']:g}, hfov {c['hfov']:g}, range {c['range_m']} m; "
                  f"best pan {c['best_pan']:g}: {c['best_pan_cells']} cells ({100 * c['best_pan_fraction']:.1f} % of the ROI, "
                  f"{100 * c['best_of_union']:.1f} % of what it sees over all pans); "
                  f"over all pans {c['union_cells']} ({100 * c['union_fraction']:.1f} %)")
        print(f"  never covered by any camera at any pan: {r['never_covered']} ROI cells")
        print(f"  every camera at its best pan: {r['all_best_cells']} cells ({100 * r['all_best_fraction']:.1f} %), "
              f"Max-ALUL {r['all_best_max_alul_cells']:.2f} cells")


if __name__ == "__main__":
    main()
