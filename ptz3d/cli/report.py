"""``ptz3d report``: the design report, ``DIR/report.html`` with its images, and ``report.pdf`` with ``--pdf``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import load, load_site, output_folder, positive_float, print_json, result_cameras, scene_tours
from ptz3d.errors import RenderError, UsageError


def result_method(path: str) -> str | None:
    """The ``method`` a result file names (it was read and checked by :func:`result_cameras` first), or None."""
    method = _result_key(path, "method")
    return method if isinstance(method, str) else None


def result_plan(path: str) -> dict | None:
    """The ``plan`` section of a ``ptz3d plan`` result, checked (:func:`ptz3d.files.results.read_plan_section`), or None
    without one; a section that is not a plan's is a usage error."""
    from ptz3d.files.results import read_plan_section

    plan = _result_key(path, "plan")
    if plan is None:
        return None
    try:
        return read_plan_section(plan)
    except ValueError as err:
        raise UsageError(f"--result: {path}: {err}") from None


def report_tours(path: str, scene):
    """``--tours``: the tours.json at ``path`` read and checked against ``scene`` (:func:`~ptz3d.cli.common.scene_tours`),
    and scored for the scene's requirements; otherwise a usage error (one line, exit 2)."""
    from ptz3d.files.tours import OTHER_SCENE_FIX
    from ptz3d.requirements import IMPLICIT_NAME

    tours = scene_tours(scene, path)
    # read_tours ties the tours to the scene by its cameras; the shares the report prints must be this scene's
    # requirements too (a scene with the same cameras and other requirements is another scene).
    names = [r.name for r in tours.requirements]
    ours = [r.name for r in scene.requirements] or [IMPLICIT_NAME]
    if names and names != ours:
        raise UsageError(f"--tours: {path}: requirements: the tours were scored for {_names(names)}, the scene has "
                         f"{_names(ours)}; {OTHER_SCENE_FIX}")
    return tours


def _names(names: list[str]) -> str:
    shown = ", ".join(ascii(n) for n in names[:5])
    return shown + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def _result_key(path: str, key: str):
    import json

    try:
        return json.loads(Path(path).read_text(encoding="utf-8")).get(key)
    except (OSError, ValueError, AttributeError):
        return None


def cmd_report(args: argparse.Namespace) -> int:
    from rich.console import Console

    from ptz3d import budget
    from ptz3d.cli.pano import header_pixels
    from ptz3d.files.output_set import output_set
    from ptz3d.report import find_browser, gather_report, print_pdf, write_report
    from ptz3d.site import check_render

    scene = load(args.file)
    cams = result_cameras(scene, args.result) if args.result else list(scene.cameras)
    method = result_method(args.result) if args.result else None
    plan = result_plan(args.result) if args.result else None
    tours = report_tours(args.tours, scene) if args.tours else None   # before the site: a bad file costs nothing
    # Before the site and the GL context: the views are renders, and the cuts hold a panorama each.
    check_render(scene, cams)
    for i, cam in enumerate(cams):
        if cam.panorama is not None:
            budget.check_extract([cam.resolution], f"cameras[{i}].resolution", header_pixels(cam.panorama),
                                 source=args.file)
    site = load_site(scene, args.rho_min)
    from ptz3d.files.results import versions

    data = gather_report(site, cams, method=method, versions=versions(), plan=plan, tours=tours)
    out = Path(args.output)
    con = Console(stderr=True)  # the spinners; stdout keeps the one summary line (or --json)
    pdf_note = None
    with output_set(out, "report") as stage:  # report.html and every image (and report.pdf), or none
        try:
            with con.status("writing the report...") as spinner:
                written = write_report(stage, site, cams, data, backend=args.backend, status=spinner.update)
        except RenderError as err:
            raise UsageError(f"--backend: {err}") from None
        if args.pdf:
            browser = find_browser()
            if browser is None:
                pdf_note = "no report.pdf: no headless Chromium found (install chromium, or print report.html from a browser)"
            else:
                with con.status("printing report.pdf..."):
                    why = print_pdf(written.html, stage / "report.pdf", browser)
                pdf_note = None if why is None else f"no report.pdf: {why}; print report.html from a browser"
    pdf = args.pdf and pdf_note is None
    if args.json:
        print_json(data.numbers | {"html": str(out / "report.html"), "images": [str(out / p) for p in written.images],
                                   "pdf": str(out / "report.pdf") if pdf else None, "pdf_note": pdf_note})
        return 0
    m = data.numbers["metrics"]
    print(f"wrote {out}/report.html and {len(written.images)} images ({len(cams)} cameras; coverage "
          f"{100 * m['coverage']:.2f} %, overlap {100 * m['overlap']:.2f} %, requirement score "
          f"{data.numbers['requirement_score']:.4f}"
          + (f"; tours of {len(tours.cameras)} cameras over a {tours.cycle_s:g} s cycle" if tours is not None else "")
          + ")" + (" and report.pdf" if pdf else ""))
    if pdf_note:
        print(pdf_note)
    return 0


def add_parser(sub) -> None:
    """Add ``report`` to the ``ptz3d`` subcommands."""
    rp = sub.add_parser("report", help="the design report: report.html with its images (and report.pdf)")
    rp.add_argument("file")
    rp.add_argument("--result", help="a result.json of ptz3d solve (or plan): report its pan, tilt and zoom (and method; "
                    "a plan's result adds the Placement section)")
    rp.add_argument("--tours", metavar="TOURS_JSON", help="a tours.json of ptz3d patrol on this scene: add the Tours "
                    "section (each camera's stops, and the requirements' time shares and revisit gaps over the cycle)")
    rp.add_argument("-o", "--output", required=True, type=output_folder,
                    help="folder for report.html and images/ (send it as a folder or a zip)")
    rp.add_argument("--pdf", action="store_true", help="also print report.pdf with headless Chromium (when one is "
                    "installed; otherwise one line says so and report.html is still written)")
    rp.add_argument("--json", action="store_true", help="print one JSON object: the report's numbers and the files written")
    rp.add_argument("--backend", choices=["egl", "osmesa"], default="egl",
                    help="OpenGL platform of the renders to try first (default egl; the other is the fallback)")
    rp.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN,
                    help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    rp.set_defaults(func=cmd_report)
