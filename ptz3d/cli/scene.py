"""``ptz3d scene generate|init|check``: write a protocol scene, draft one for a mesh, validate and summarise a scene file."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import load, load_site, non_negative_int, output_file, positive_float, print_json

# A scene file is TOML or JSON (ptz3d.files.scene_file reads both).
SCENE_SUFFIXES = (".toml", ".json")
from ptz3d.errors import UsageError


def cmd_scene_generate(args: argparse.Namespace) -> int:
    from ptz3d.experiments.protocol import protocol_scene
    from ptz3d.files.scene_writer import write_scene

    if args.cameras < 0:
        raise UsageError(f"--cameras: {args.cameras} is negative; give a number of cameras >= 0")
    if not args.interval > 0:
        raise UsageError(f"--interval: {args.interval} is not positive; give a sampling step in metres > 0")
    from ptz3d import budget
    from ptz3d.experiments.protocol import SIZE

    # Generating builds the grid already: refused before it starts.
    budget.check_cameras(args.cameras, field="--cameras")
    budget.check_samples((SIZE, SIZE), args.interval, field="--interval")
    scene = protocol_scene(args.kind, args.seed, n_cameras=args.cameras, interval=args.interval)
    write_scene(scene, args.output)
    print(f"wrote {args.output} ({scene.name}: {len(scene.cameras)} cameras, {len(scene.buildings)} buildings, {len(scene.targets)} targets)")
    return 0


def requirement_example(size: tuple[float, float]) -> str:
    """A commented-out ``[[requirements]]`` block for a draft scene of ROI ``size`` (metres), one comment per key.

    Its lines are ``# key = value`` and ``# # what the key means``: taking the
    leading ``# `` off every line from ``# [[requirements]]`` on leaves a
    valid requirement (recognise over the middle half of the ROI, 90 % of
    it) with its comments; left as it is, the scene means what it did.
    """
    from ptz3d.defaults import DORI_LEVELS

    x0, x1 = float(round(size[0] / 4, 2)), float(round(3 * size[0] / 4, 2))
    y0, y1 = float(round(size[1] / 4, 2)), float(round(3 * size[1] / 4, 2))
    levels = ", ".join(f'"{k}" ({v:g})' for k, v in DORI_LEVELS.items())
    lines = [
        "",
        "# Operational requirements (EN 62676-4): what must be seen where, and how well. Without any, the objective",
        "# is detection over the whole ROI. To ask for one, take the '# ' off each line of the block below;",
        "# copy it for each zone. `ptz3d evaluate` then scores them, and `ptz3d plot --layer requirements` maps them.",
        "# [[requirements]]",
        "# # The zone's name, unique in this file: letters, digits, '-', '_' or '.'.",
        '# name = "entrance"',
        "# # The pixel density the zone needs, px/m: a DORI level,",
        f"# # {levels}, or a number.",
        '# level = "recognise"',
        "# # Its weight in the requirement score against the other requirements, > 0 (default 1).",
        "# weight = 1.0",
        "# # The share of the zone that must meet the level, in (0, 1] (default 1: all of it).",
        "# min_share = 0.9",
        "# # The zone: its [x, y] corners in metres in the ROI frame, in order around it. Instead, pedestrians = true",
        "# # asks it of the scene's [[pedestrians]]; with neither, the requirement covers the whole ROI.",
        f"# polygon = [[{x0!r}, {y0!r}], [{x1!r}, {y0!r}], [{x1!r}, {y1!r}], [{x0!r}, {y1!r}]]",
    ]
    return "\n".join(lines) + "\n"


def cmd_init(args: argparse.Namespace) -> int:
    from rich.console import Console

    from ptz3d.draft import draft_scene
    from ptz3d.files.atomic import atomic_write_text

    mesh = Path(args.mesh)
    out = Path(args.output) if args.output else mesh.with_suffix(".toml")
    if out.exists() and not args.force:
        raise UsageError(f"{out}: exists; give --force to overwrite it, or another -o")
    if args.cameras is not None and args.cameras < 0:
        raise UsageError(f"--cameras: {args.cameras} is negative; give a number of cameras >= 0")
    with Console(stderr=True).status(f"reading {mesh.name} and its heightmap..."):
        draft = draft_scene(mesh, out, cameras=args.cameras)
    atomic_write_text(out, draft.text + requirement_example(draft.size))
    print(f"wrote {out}: a draft scene for {mesh.name} (up {draft.up}, units {draft.units:g}, "
          f"ROI {draft.size[0]:g} m x {draft.size[1]:g} m at interval {draft.interval:g} m, {len(draft.mounts)} cameras)")
    print(f"  check the guesses in its comments, then: ptz3d scene check {out}")
    return 0


def bbox_arg(text: str) -> tuple[float, float, float, float]:
    """``--bbox S,W,N,E``: degrees, south < north, west < east."""
    try:
        s, w, n, e = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not four numbers S,W,N,E; give for example "
                                         "60.164,24.935,60.179,24.953") from None
    if not (-90.0 <= s < n <= 90.0 and -180.0 <= w < e <= 180.0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a box S,W,N,E in degrees with south < north and west < east")
    return s, w, n, e


def cmd_from_osm(args: argparse.Namespace) -> int:
    from rich.console import Console
    from shapely.geometry import box

    from ptz3d.files.atomic import atomic_path
    from ptz3d.files.scene_writer import write_scene
    from ptz3d.geo.from_osm import MapOptions, scene_from_map, write_mesh
    from ptz3d.geo.osm import read_map

    out = Path(args.output)
    if out.exists() and not args.force:
        raise UsageError(f"{out}: exists; give --force to overwrite it, or another -o")
    if not args.interval > 0:
        raise UsageError(f"--interval: {args.interval} is not positive; give a sampling step in metres > 0")
    with Console(stderr=True).status(f"reading {Path(args.file).name}..."):
        data = read_map(args.file)
        if args.bbox is not None:
            w, s, e, n = data.bounds()
            if not box(w, s, e, n).intersects(box(args.bbox[1], args.bbox[0], args.bbox[3], args.bbox[2])):
                raise UsageError(f"--bbox: {','.join(f'{v:g}' for v in args.bbox)} lies outside the data of {args.file} "
                                 f"(S,W,N,E {s:.5f},{w:.5f},{n:.5f},{e:.5f}); give a box within it")
        name = out.stem
        built = scene_from_map(data, name, MapOptions(args.bbox, args.interval, args.crs, not args.no_requirements))
    from ptz3d import budget

    budget.check_samples(built.scene.size, built.scene.interval, field="--interval")
    mesh = out.with_suffix(".glb")
    scene = dataclasses.replace(built.scene, mesh=mesh.resolve())
    with atomic_path(mesh) as tmp:
        write_mesh(built.mesh, tmp)
    write_scene(scene, out)
    print(f"wrote {out} and {mesh.name}: {built.summary()}")
    print(f"  ROI {scene.size[0]:.0f} m x {scene.size[1]:.0f} m at interval {scene.interval:g} m, crs {scene.crs}; "
          f"next: ptz3d scene check {out}")
    return 0


def scene_summary(scene) -> dict:
    """What ``ptz3d scene check`` reports: the scene's contents (the mesh is loaded and its heightmap cast)."""
    from ptz3d.mounts import check_mounts, mount_positions

    site = load_site(scene, defaults.RHO_MIN)
    grid, mesh = site.grid, site.mesh
    # The mounts against the mesh too (the file's own check knows box buildings only), as plan checks them.
    check_mounts(scene.mounts, mount_positions(scene.mounts, grid), grid, site.roi, scene.source)
    cells = grid.shape[0] * grid.shape[1]
    return {
        "file": str(scene.source) if scene.source else None,
        "name": scene.name,
        "size": list(scene.size),
        "interval": scene.interval,
        "grid": [grid.shape[1], grid.shape[0]],
        "samples": grid.n_samples,
        "building_fraction": float(grid.building.sum() / cells),
        "ground_height": [float(grid.height[grid.ground].min()), float(grid.height[grid.ground].max())] if grid.n_samples else None,
        "buildings": len(scene.buildings),
        "targets": len(scene.targets),
        "pedestrians": len(scene.pedestrians),
        "cameras": len(scene.cameras),
        "mounts": len(scene.mounts),
        "camera_models": len(scene.camera_models),
        "mesh": str(scene.mesh) if scene.mesh else None,
        "heightmap": str(scene.heightmap) if scene.heightmap else None,
        "mesh_faces": int(len(mesh.faces)) if mesh is not None else 0,
        "requirements": _requirement_summary(site),
    }


def _requirement_summary(site) -> list[dict]:
    """Each ``[[requirements]]`` entry with the ground samples (or pedestrians) of its area on this grid.

    Building the areas is the last check of a scene's requirements: a polygon
    with no ground sample is refused here (one line), not at the first solve.
    """
    if not site.scene.requirements:
        return []
    from ptz3d.control import Problem

    reqs = Problem(site).requirements
    return [{"name": r.name, "level": r.level, "px_per_m": r.px_per_m, "area": r.area, "samples": n}
            for r, n in zip(reqs.requirements, reqs.sizes)]


def cmd_scene_check(args: argparse.Namespace) -> int:
    import sys

    from ptz3d.errors import SceneErrors

    try:
        scene = load(args.file)
    except SceneErrors as err:
        # Every problem of the file at once, one line each (the reader stops at its limit).
        for e in err.errors:
            print(f"ptz3d: error: {e}", file=sys.stderr)          # each a SceneError: one line already
        if err.truncated:
            print(f"ptz3d: error: {args.file}: stopped after {len(err.errors)} errors; fix these and check again", file=sys.stderr)
        return 2
    summary = scene_summary(scene)
    if args.json:
        print_json(summary | {"valid": True})
        return 0
    print(f"{args.file}: valid scene '{summary['name']}'")
    print(f"  ROI {summary['size'][0]:g} m x {summary['size'][1]:g} m, interval {summary['interval']:g} m: "
          f"{summary['grid'][0]} x {summary['grid'][1]} cells, {summary['samples']} ground samples")
    print(f"  {summary['buildings']} box buildings; buildings and mesh obstacles cover {100 * summary['building_fraction']:.1f} % of the ROI; "
          f"{summary['targets']} targets, {summary['pedestrians']} pedestrians, {summary['cameras']} cameras")
    if summary["mounts"] or summary["camera_models"]:
        print(f"  {summary['mounts']} candidate mounts, {summary['camera_models']} camera models (for ptz3d plan)")
    if summary["mesh"]:
        print(f"  mesh {summary['mesh']}")
    if summary["heightmap"]:
        print(f"  heightmap {summary['heightmap']}")
    print(f"  {summary['mesh_faces']} occluder triangles (buildings and mesh)")
    if summary["requirements"]:
        print(f"  {len(summary['requirements'])} requirements: " + _requirements_line(summary["requirements"]))
    return 0


def _level_name(r: dict) -> str:
    return r["level"] or format(r["px_per_m"], "g") + " px/m"


def _requirements_line(requirements: list[dict]) -> str:
    """Each requirement with its level and samples; past :data:`~ptz3d.defaults.MAX_NAMED_ZONES` (a city
    from OSM), how many at each level and their sizes, and that ``--json`` lists each."""
    from ptz3d import defaults

    def unit(r):
        return "pedestrians" if r["area"] == "pedestrians" else "samples"

    if len(requirements) <= defaults.MAX_NAMED_ZONES:
        return ", ".join(f"{r['name']} ({_level_name(r)}, {r['samples']} {unit(r)})" for r in requirements)
    by_level: dict[str, list[dict]] = {}
    for r in requirements:
        by_level.setdefault(_level_name(r), []).append(r)
    parts = []
    for name, reqs in by_level.items():
        lo, hi = min(r["samples"] for r in reqs), max(r["samples"] for r in reqs)
        sizes = f"{lo}-{hi} {unit(reqs[0])}" if lo < hi else f"{lo} {unit(reqs[0])[:-1] if lo == 1 else unit(reqs[0])}"
        parts.append(f"{len(reqs)} at {name} ({sizes} each)")
    return ", ".join(parts) + "; --json lists each"


def add_parser(sub) -> None:
    """Add ``scene`` (generate, check) to the ``ptz3d`` subcommands."""
    from ptz3d.experiments.protocol import KINDS

    scene = sub.add_parser("scene", help="generate, draft (from a mesh) or check scene files")
    ssub = scene.add_subparsers(dest="scene_command", required=True, metavar="SUBCOMMAND")
    gen = ssub.add_parser("generate", help="a protocol scene of the papers' simulations (2026 Table 1)")
    gen.add_argument("--kind", choices=KINDS, required=True)
    gen.add_argument("--seed", type=non_negative_int, required=True, help="seed of the scene's layout, 0 or more")
    gen.add_argument("--cameras", type=non_negative_int, default=20, help="number of cameras (default 20)")
    gen.add_argument("--interval", type=positive_float, default=1.0, help="sampling step in metres (default 1)")
    gen.add_argument("-o", "--output", required=True, type=output_file(SCENE_SUFFIXES), help="scene file to write (.toml or .json)")
    gen.set_defaults(func=cmd_scene_generate)
    ini = ssub.add_parser("init", help="write a commented draft scene file for a mesh (bounds, units, up axis, cameras)")
    ini.add_argument("mesh", help="mesh file (glb, gltf, obj, ply, stl, off)")
    ini.add_argument("-o", "--output", type=output_file(SCENE_SUFFIXES), help="scene file to write, in the mesh's folder or a folder above it "
                     "(default: the mesh's name with .toml, beside it)")
    ini.add_argument("--cameras", type=int, help=f"number of suggested cameras (default one per {defaults.POLE_AREA:g} m^2 "
                     f"of open ground, at most {defaults.DRAFT_MAX_CAMERAS})")
    ini.add_argument("--force", action="store_true", help="overwrite an existing file")
    ini.set_defaults(func=cmd_init)
    osm = ssub.add_parser("from-osm", help="a scene from an OpenStreetMap extract (.osm, .osm.bz2, .osm.pbf) or GeoJSON "
                          "footprints: buildings, lamps as mounts, cameras, crossings and footways as requirements")
    osm.add_argument("file", help="OSM XML or PBF extract, or a GeoJSON FeatureCollection of building footprints")
    osm.add_argument("--bbox", type=bbox_arg, metavar="S,W,N,E", help="the ROI, degrees (default: the whole extract)")
    osm.add_argument("--interval", type=positive_float, default=2.0, help="sampling step in metres (default 2)")
    osm.add_argument("--crs", help="the scene's projected CRS, for example EPSG:3067 (default: the site's UTM zone)")
    osm.add_argument("--no-requirements", action="store_true", help="no requirements from crossings and footways")
    osm.add_argument("-o", "--output", required=True, type=output_file(SCENE_SUFFIXES),
                     help="scene file to write (.toml or .json); the buildings' mesh goes beside it (.glb)")
    osm.add_argument("--force", action="store_true", help="overwrite an existing file")
    osm.set_defaults(func=cmd_from_osm)
    chk = ssub.add_parser("check", help="validate a scene file and summarise it")
    chk.add_argument("file")
    chk.add_argument("--json", action="store_true", help="print one JSON object")
    chk.set_defaults(func=cmd_scene_check)
