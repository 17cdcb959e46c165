"""``ptz3d export``: the cameras' presets for a video management system (ONVIF requests, CSV or JSON), or their tours."""

from __future__ import annotations

import argparse
import sys

from ptz3d.cli.common import console, load, output_folder, print_json, result_cameras, scene_tours
from ptz3d.errors import UsageError

FORMATS = ("onvif", "csv", "json", "geojson", "geotiff")


def cmd_export(args: argparse.Namespace) -> int:
    from ptz3d import export
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.files.output_set import output_set

    if args.tours is not None and args.format != "onvif":
        raise UsageError("--tours: a tour is written as ONVIF requests only; use --format onvif, or drop --tours")
    scene = load(args.file)
    if not scene.cameras:
        raise UsageError(f"{args.file}: cameras: the scene has no camera to export; add one")
    cameras = result_cameras(scene, args.result) if args.result else list(scene.cameras)
    if args.tours is not None:
        return _export_tours(args, scene, cameras)
    if args.format in ("geojson", "geotiff"):
        return _export_gis(args, scene, cameras)
    made = export.presets(cameras)
    if args.format == "onvif":
        for line in export.clamp_warnings(cameras, made):
            print(f"ptz3d: warning: export: {line}", file=sys.stderr)
    with output_set(args.output, "export") as out:  # every file of the format, or none
        if args.format == "onvif":
            files = [f"{p.camera}.xml" for p in made] + ["presets.csv"]
            for p in made:
                atomic_write_text(out / f"{p.camera}.xml", export.absolute_move_xml(p))
            atomic_write_text(out / "presets.csv", export.presets_csv([p.row() for p in made], export.ONVIF_COLUMNS))
        elif args.format == "csv":
            files = ["presets.csv"]
            atomic_write_text(out / "presets.csv", export.presets_csv([p.plain() for p in made], export.PLAIN_COLUMNS))
        else:
            files = ["presets.json"]
            atomic_write_text(out / "presets.json", export.presets_json(scene.name, [p.plain() for p in made]))
    if args.json:
        rows = [p.row() | {"profile": p.profile, "clamped": list(p.clamped)} if args.format == "onvif" else p.plain()
                for p in made]
        print_json({"format": args.format, "output": str(args.output), "files": files, "presets": rows})
        return 0
    shown = f"{len(made)} ONVIF requests (<camera>.xml) and presets.csv" if args.format == "onvif" else files[0]
    console().print(f"[bold]{scene.name}[/bold]: {len(made)} presets; wrote {shown} in {args.output}")
    return 0


def _export_tours(args: argparse.Namespace, scene, cameras) -> int:
    """``--tours``: per camera of the tours, ``OUT/<camera>/NN-<Operation>.xml`` in sending order."""
    from ptz3d import export
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.files.output_set import output_set

    tours = scene_tours(scene, args.tours)  # --result moves no camera: the scene's positions hold
    by_name = {c.name: c for c in cameras}
    made = [export.tour_requests(by_name[t.name], t) for t in tours.cameras]
    for m in made:
        for line in export.tour_clamp_warnings(by_name[m.camera], m):
            print(f"ptz3d: warning: export: {line}", file=sys.stderr)
    files = [f"{m.camera}/{r.file_name}" for m in made for r in m.requests]
    with output_set(args.output, "export") as out:  # every camera's requests, or none
        for m in made:
            (out / m.camera).mkdir()
            for r in m.requests:
                atomic_write_text(out / m.camera / r.file_name, r.xml)
    if args.json:
        print_json({"format": "onvif", "output": str(args.output), "tours": str(args.tours), "files": files,
                    "cameras": [{"camera": m.camera, "profile": m.profile, "tour_token": m.tour_token,
                                 "requests": [r.file_name for r in m.requests],
                                 "stops": [p.row() | {"preset_token": t, "dwell_s": s.dwell_s, "clamped": list(p.clamped)}
                                           for p, t, s in zip(m.presets, m.preset_tokens, tours.camera(m.camera).stops)]}
                                for m in made]})
        return 0
    stops = sum(len(m.presets) for m in made)
    tours_shown = f"{len(made)} tour{'s' if len(made) != 1 else ''}"
    console().print(f"[bold]{scene.name}[/bold]: {tours_shown}, {stops} stops; wrote {len(files)} ONVIF requests "
                    f"(<camera>/NN-<Operation>.xml) in {args.output}; send each camera's in order, replacing each "
                    "{NN-Operation.Field} with that request's answer")
    return 0


def _export_gis(args: argparse.Namespace, scene, cameras) -> int:
    """``--format geojson`` (cameras, footprints, coverage, requirements .geojson) or ``geotiff`` (coverage.tif)."""
    from ptz3d import defaults, gis
    from ptz3d.cli.common import load_site
    from ptz3d.control import Problem
    from ptz3d.files.atomic import atomic_path, atomic_write_text
    from ptz3d.files.output_set import output_set

    frame = gis.scene_frame(scene, f"--format {args.format}")
    problem = Problem(load_site(scene, defaults.RHO_MIN), cameras)
    with output_set(args.output, "export") as out:  # every file of the format, or none
        if args.format == "geojson":
            layers = gis.geojson_layers(problem, cameras, frame)
            for name, text in layers.items():
                atomic_write_text(out / name, text)
            files = list(layers)
        else:
            with atomic_path(out / "coverage.tif") as tmp:
                gis.write_coverage_tiff(tmp, problem, cameras, frame)
            files = ["coverage.tif"]
    if args.json:
        print_json({"format": args.format, "output": str(args.output), "files": files, "crs": scene.crs})
        return 0
    console().print(f"[bold]{scene.name}[/bold]: {len(cameras)} cameras; wrote {', '.join(files)} in {args.output} "
                    f"({'WGS 84' if args.format == 'geojson' else scene.crs})")
    return 0


def add_parser(sub) -> None:
    """Add ``export`` to the ``ptz3d`` subcommands."""
    ex = sub.add_parser("export", help="write the cameras' presets: ONVIF AbsoluteMove requests, CSV or JSON")
    ex.add_argument("file")
    ex.add_argument("--result", metavar="R", help="the result.json of `ptz3d solve -o` (default: the scene file's own pan, tilt and zoom)")
    ex.add_argument("--format", choices=FORMATS, required=True,
                    help="onvif: <camera>.xml (SOAP 1.2 AbsoluteMove, generic spaces) and presets.csv "
                         "(with --tours: <camera>/NN-<Operation>.xml instead); "
                         "csv: presets.csv; json: presets.json; "
                         "geojson: cameras, footprints, coverage and requirements .geojson (WGS 84, for a GIS); "
                         "geotiff: coverage.tif (cameras and DORI level per cell, in the scene's crs)")
    ex.add_argument("--tours", metavar="TOURS", help="the tours.json of `ptz3d patrol -o` (with --format onvif): "
                    "<camera>/NN-<Operation>.xml, the requests that install and start each camera's preset tour")
    ex.add_argument("-o", "--output", required=True, type=output_folder, help="folder for the presets")
    ex.add_argument("--json", action="store_true", help="print the presets as one JSON object")
    ex.set_defaults(func=cmd_export)
