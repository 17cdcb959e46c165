"""A draft scene file for a mesh: what ``ptz3d scene init MESH`` writes.

A newcomer has a mesh and no scene file. :func:`draft_scene` reads the mesh
once and guesses what a scene file needs, saying each guess in a ``#``
comment of the TOML it writes:

* ``up``: the axis (z or y) that the most face area faces along (ground and
  roofs face up; walls face sideways);
* ``units``: metres per mesh unit, 1 unless the mesh's span as metres is
  implausible for a scene (:data:`~ptz3d.defaults.DRAFT_EXTENT`), then
  centimetres or millimetres;
* ``origin``: the min corner of the bounds (metres), so that the ROI starts at
  (0, 0) and the lowest point is z = 0; ``size``: the extent along x and y;
* ``interval``: the finest step of :data:`~ptz3d.defaults.DRAFT_INTERVALS`
  whose sample count stays under :data:`~ptz3d.defaults.DRAFT_MAX_SAMPLES`
  and whose site fits the memory budget (:func:`ptz3d.site.estimate_bytes`
  against :func:`ptz3d.budget.memory_budget`);
* cameras on poles :data:`~ptz3d.defaults.POLE_HEIGHT` above the ground at
  the centres of the open space (street corners, squares): cells of the
  site's ground grid where the distance to the nearest obstacle peaks, spread
  by farthest-point sampling.

The draft is validated as the scene file it will be (read back, site built,
mounts checked) before it is returned, so it passes ``ptz3d scene check``.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ptz3d import __version__, defaults
from ptz3d.budget import memory_budget
from ptz3d.errors import MeshError, SceneError, UsageError
from ptz3d.files.scene_file import scene_from_dict
from ptz3d.files.scene_writer import toml_dumps
from ptz3d.mesh import MESH_EXTENT, READABLE, Y_UP_TO_Z_UP, load_mesh, read_mesh_file
from ptz3d.mounts import PoleSpot, open_ground_mounts
from ptz3d.scene import Scene
from ptz3d.site import Site, estimate_bytes

# Metres per unit that the units guess tries, in order, with their names.
UNIT_GUESSES = ((1.0, "metres"), (0.01, "centimetres"), (0.001, "millimetres"), (1000.0, "kilometres"))


class Draft(NamedTuple):
    """What :func:`draft_scene` found, and the commented TOML text of the scene file.

    up, units, origin, size, interval
        The scene keys (``origin`` and ``size`` in metres).
    samples : int
        Cells of the grid at ``interval`` (the ground samples are those not under a building).
    estimate_bytes : int
        Memory of the site, bytes (:func:`ptz3d.site.estimate_bytes`).
    mounts : list of PoleSpot
    text : str
        The scene file.
    """

    up: str
    units: float
    origin: tuple[float, float, float]
    size: tuple[float, float]
    interval: float
    samples: int
    estimate_bytes: int
    mounts: list[PoleSpot]
    text: str


def guess_up(vertices: np.ndarray, faces: np.ndarray) -> tuple[str, str]:
    """``("z" or "y", reason)``: the axis that the larger share of face area faces along.

    vertices : (n, 3) float, file units; faces : (m, 3) int.
    """
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # |cross| is twice the area, along the normal
    cross = cross[np.isfinite(cross).all(axis=1)]
    share = np.abs(cross).sum(axis=0) / max(float(np.linalg.norm(cross, axis=1).sum()), 1e-300)
    up = "y" if share[1] > share[2] else "z"
    other = "z" if up == "y" else "y"
    k, o = "xyz".index(up), "xyz".index(other)
    return up, (f"faces facing along {up} hold {100 * share[k]:.0f} % of the mesh's area, along {other} "
                f"{100 * share[o]:.0f} % (ground and roofs face up, walls sideways)")


def guess_units(span: float, height: float = 0.0) -> tuple[float, str]:
    """``(metres per unit, reason)`` for a mesh ``span`` file units across and ``height`` units tall.

    The first of metres, centimetres, millimetres (then kilometres) in which the
    span lies within :data:`~ptz3d.defaults.DRAFT_EXTENT` and the height is at
    most :data:`~ptz3d.defaults.DRAFT_MAX_HEIGHT` (a centimetre block of
    buildings reads as metres 1,200 m tall).
    """
    lo, hi = defaults.DRAFT_EXTENT
    tall = defaults.DRAFT_MAX_HEIGHT
    for units, name in UNIT_GUESSES:
        if lo <= span * units <= hi and height * units <= tall:
            why = (f"the mesh spans {span:.4g} units across and {height:.4g} up; as {name} that is "
                   f"{span * units:.4g} m and {height * units:.4g} m, a plausible scene")
            if units != 1.0:
                why += (f"; as metres it would be {span:.4g} m across and {height:.4g} m tall, "
                        f"{'too large' if span > hi or height > tall else 'too small'}")
            return units, why
    return 1.0, (f"the mesh spans {span:.4g} units across and {height:.4g} up, implausible as metres, centimetres or "
                 "millimetres; set units to the metres per mesh unit")


def pick_interval(size: tuple[float, float], faces: int, budget: int) -> tuple[float, int, int, str]:
    """``(interval, samples, bytes, reason)``: the finest draft step under the sample target and the budget."""
    tried = []
    for interval in defaults.DRAFT_INTERVALS:
        nx, ny = (int(math.floor(s / interval + 1e-9)) for s in size)
        if nx < 1 or ny < 1:
            break
        need = estimate_bytes(Scene("draft", size, interval), faces)
        if nx * ny <= defaults.DRAFT_MAX_SAMPLES and need <= budget:
            why = (f"{interval:g} m gives {nx * ny:,} grid cells, about {need / 2**30:.2f} GiB of the "
                   f"{budget / 2**30:.3g} GiB budget")
            if tried:
                finer, cells = tried[-1]
                why += f"; {finer:g} m would give {cells:,} (over the draft's {defaults.DRAFT_MAX_SAMPLES:,}: a slow solve)"
            return interval, nx * ny, need, why
        tried.append((interval, nx * ny))
    smallest = min(size)
    return smallest, 1, estimate_bytes(Scene("draft", size, smallest), faces), "the ROI is small: one cell"


def _line(key: str, value) -> str:
    return toml_dumps({key: value}).strip()


def _floor(v: float, step: float = 0.01) -> float:
    """``v`` rounded down to ``step`` (a clean number that never cuts off the mesh's minimum)."""
    return round(math.floor(v / step + 1e-6) * step, 6)


def draft_scene(mesh_path: str | Path, output: str | Path, cameras: int | None = None,
                budget: int | None = None) -> Draft:
    """The commented draft scene file for a mesh, to be written at ``output``; validated, not written.

    ``cameras`` is the number of suggested mounts (default: :func:`ptz3d.mounts.open_ground_mounts`'s);
    ``budget`` the memory budget in bytes (default :func:`ptz3d.budget.memory_budget`).

    Raises
    ------
    UsageError
        When the mesh lies outside ``output``'s folder, which a scene file cannot name.
    SceneError
        When the mesh cannot be read, or the draft fails the scene file's own checks.
    """
    mesh_path, output = Path(mesh_path), Path(output)
    if not mesh_path.is_file():
        raise UsageError(f"{mesh_path}: no such file; give the path of a mesh file ({READABLE})")
    folder = output.resolve().parent
    real = mesh_path.resolve()
    if not real.is_relative_to(folder):
        followed = " (symlinks followed)" if Path(os.path.abspath(mesh_path)).is_relative_to(Path(os.path.abspath(output)).parent) else ""
        raise UsageError(f"{mesh_path}: lies outside the folder of {output}{followed} ({folder}), and a scene file names "
                         "only files in its folder or below; write the draft into the mesh's folder or a folder above it "
                         "(or copy the mesh beside it)")
    try:
        raw = read_mesh_file(real)  # its resources only from its folder, as any scene's mesh
    except MeshError as err:
        raise SceneError(mesh_path, "", str(err)) from None
    vertices = np.asarray(raw.vertices, dtype=float)
    up, up_why = guess_up(vertices, np.asarray(raw.faces))
    z_up = vertices @ Y_UP_TO_Z_UP[:3, :3].T if up == "y" else vertices  # every vertex is finite (read_mesh_file)
    lo, hi = z_up.min(axis=0), z_up.max(axis=0)
    units, units_why = guess_units(float(np.max(hi[:2] - lo[:2])), float(hi[2] - lo[2]))
    lo_m, hi_m = lo * units, hi * units
    origin = tuple(_floor(v) for v in lo_m)
    size = tuple(_floor(b - a) for a, b in zip(origin[:2], hi_m[:2]))
    if max(hi_m - lo_m) > MESH_EXTENT[1] or min(size) <= 0:
        raise SceneError(mesh_path, "", f"spans {np.round(hi_m - lo_m, 3).tolist()} m at units = {units:g}; "
                         "a scene mesh needs an extent along x and y; check the mesh")
    try:
        mesh = load_mesh(real, up, units, origin, raw=raw)  # the file read once
    except MeshError as err:
        raise SceneError(mesh_path, "", f"{err}") from None
    budget = memory_budget() if budget is None else budget
    interval, samples, need, interval_why = pick_interval(size, len(mesh.faces), budget)
    rel = os.path.relpath(real, folder)
    scene = Scene(output.stem, size, interval, mesh=real, up=up, units=units, origin=origin, source=output)
    site = Site.from_scene(scene, mesh=mesh)
    mounts = open_ground_mounts(site, cameras)

    dims = np.round(hi - lo, 2).tolist()
    lines = [
        f"# Draft scene for {mesh_path.name}, written by `ptz3d scene init` (ptz3d {__version__}).",
        "# Check every GUESS below, then: ptz3d scene check FILE; ptz3d plot FILE --layer overview -o overview.png",
        "version = 1",
        "",
        "[scene]",
        _line("name", output.stem),
        "# The mesh, relative to this file (a scene file names only files in its folder or below).",
        _line("mesh", rel),
        f"# GUESS: {up_why}.",
        _line("up", up),
        f"# GUESS: {units_why}.",
        _line("units", units),
        f"# Mesh bounds {dims[0]:g} x {dims[1]:g} x {dims[2]:g} units, in metres: "
        f"x {lo_m[0]:.2f} .. {hi_m[0]:.2f}, y {lo_m[1]:.2f} .. {hi_m[1]:.2f}, z {lo_m[2]:.2f} .. {hi_m[2]:.2f}.",
        "# The origin is their min corner (metres), so the ROI starts at (0, 0) and the lowest point is z = 0.",
        _line("origin", list(origin)),
        "# The region of interest from (0, 0): the mesh's extent along x and y, metres; shrink it to what matters.",
        _line("size", list(size)),
        f"# Ground sampling step, metres: {interval_why}.",
        _line("interval", interval),
    ]
    if mounts:
        lines += [
            "",
            f"# {len(mounts)} suggested cameras on poles {defaults.POLE_HEIGHT:g} m above the ground, at the centres "
            "of the open space",
            "# (street corners, squares: far from the buildings of the mesh's heightmap), spread apart.",
            f"# Each faces the ROI's centre, {defaults.DRAFT_TILT_DEG:g} degrees down: a start for `ptz3d solve`; "
            "move them to the poles you have.",
        ]
        for i, m in enumerate(mounts):
            lines += ["", "[[cameras]]", _line("name", f"C{i + 1}"),
                      f"# {m.clearance:.1f} m from the nearest building or the ROI border",
                      _line("position", [round(v, 3) for v in m.position]),
                      _line("pan", m.pan_deg), _line("tilt", defaults.DRAFT_TILT_DEG)]
    else:
        lines += ["", "# No open ground was found for camera mounts; add [[cameras]] by hand."]
    text = "\n".join(lines) + "\n"
    # Validate the text as the file it will be: read back, site built, mounts checked.
    checked = scene_from_dict(tomllib.loads(text), output)
    Site.from_scene(checked, mesh=mesh)
    return Draft(up, units, origin, size, interval, samples, need, mounts, text)
