"""``ptz3d export``: the cameras' presets for a video management system (ONVIF requests, CSV or JSON)."""

from __future__ import annotations

import argparse
import sys

from ptz3d.cli.common import console, load, output_folder, print_json, result_cameras
from ptz3d.errors import UsageError

FORMATS = ("onvif", "csv", "json")


def cmd_export(args: argparse.Namespace) -> int:
    from ptz3d import export
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.files.output_set import output_set

    scene = load(args.file)
    if not scene.cameras:
        raise UsageError(f"{args.file}: cameras: the scene has no camera to export; add one")
    cameras = result_cameras(scene, args.result) if args.result else list(scene.cameras)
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


def add_parser(sub) -> None:
    """Add ``export`` to the ``ptz3d`` subcommands."""
    ex = sub.add_parser("export", help="write the cameras' presets: ONVIF AbsoluteMove requests, CSV or JSON")
    ex.add_argument("file")
    ex.add_argument("--result", metavar="R", help="the result.json of `ptz3d solve -o` (default: the scene file's own pan, tilt and zoom)")
    ex.add_argument("--format", choices=FORMATS, required=True,
                    help="onvif: <camera>.xml (SOAP 1.2 AbsoluteMove, generic spaces) and presets.csv; "
                         "csv: presets.csv; json: presets.json")
    ex.add_argument("-o", "--output", required=True, type=output_folder, help="folder for the presets")
    ex.add_argument("--json", action="store_true", help="print the presets as one JSON object")
    ex.set_defaults(func=cmd_export)
