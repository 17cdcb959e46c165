"""``ptz3d plot``: a top-down figure of a scene and its coverage, DORI levels, requirements, quality, potential or rendered overview."""

from __future__ import annotations

import argparse

from ptz3d import defaults
from ptz3d.cli.common import FIGURE_SUFFIXES, load, load_site, output_file, positive_float
from ptz3d.errors import RenderError, UsageError


def cmd_plot(args: argparse.Namespace) -> int:
    from ptz3d.coverage import covered_samples
    from ptz3d import viz

    scene = load(args.file)
    if args.layer == "potential":
        if not scene.cameras:
            raise UsageError(f"{args.file}: cameras: the potential layer needs a camera; add one or use --layer coverage")
        names = [c.name for c in scene.cameras]
        if args.camera is not None and args.camera not in names:
            raise UsageError(f"--camera: no camera named {args.camera!r} in {args.file}; use one of: {', '.join(names)}")
    site = load_site(scene, args.rho_min)
    from ptz3d.control import Problem

    problem = Problem(site)
    grid, vis = site.grid, problem.visibility  # the pedestrians' shadows too, where the scene says so
    cov = covered_samples(scene.cameras, grid, vis)
    if args.layer == "coverage":
        fig = viz.coverage_figure(scene, grid, cov)
    elif args.layer == "dori":
        from ptz3d.dori import detection_site, dori_levels

        dori_site = detection_site(site)  # levels at 25 px/m and up, whatever --rho-min is
        dori_vis = vis if dori_site is site else Problem(dori_site).visibility
        fig = viz.dori_figure(scene, grid, dori_levels(scene.cameras, grid, dori_vis))
    elif args.layer == "requirements":
        # The scene's [[requirements]] (or the implicit one): which samples, and pedestrians, each meets.
        met = problem.requirement_met(scene.cameras, cov)
        report = problem.requirement_score(scene.cameras, met=met)
        fig = viz.requirements_figure(scene, grid, report, problem.requirements.samples, met)
    elif args.layer == "quality":
        fig = viz.quality_figure(scene, grid, cov)
    elif args.layer == "overview":
        from ptz3d.render.views import render_overview

        try:
            top = render_overview(scene, site.mesh, backend=args.backend, grid=grid)
        except RenderError as err:
            raise UsageError(f"--backend: {err}") from None
        fig = viz.overview_figure(scene, top.color, top.extent, grid=grid, cov=cov, rho_min=args.rho_min)
    else:
        cam = next(c for c in scene.cameras if args.camera in (None, c.name))
        fig = viz.potential_figure(scene, grid, vis, cam)
    viz.save_figure(fig, args.output)
    print(f"wrote {args.output} ({args.layer} layer)")
    return 0


# The figures of ptz3d.viz that --layer picks; named here so that building the
# parser does not import matplotlib for every command.
LAYERS = ("coverage", "quality", "potential", "overview", "dori", "requirements")


def add_parser(sub) -> None:
    """Add ``plot`` to the ``ptz3d`` subcommands."""
    pl = sub.add_parser("plot", help="top-down figure of a scene and its coverage")
    pl.add_argument("file")
    pl.add_argument("-o", "--output", required=True, type=output_file(FIGURE_SUFFIXES),
                    help=f"figure to write, its format from the suffix: {', '.join(FIGURE_SUFFIXES)}")
    pl.add_argument("--layer", choices=LAYERS, default="coverage",
                    help="coverage (default), quality, potential, overview, dori: each cell's best EN 62676-4 level, "
                    "or requirements: each [[requirements]] zone's samples met or not (the implicit one without)")
    pl.add_argument("--camera", help="camera whose potential map to show (potential layer; default the first)")
    pl.add_argument("--backend", choices=["egl", "osmesa"], default="egl", help="OpenGL platform of the overview layer's top-down render (default egl, osmesa the fallback)")
    pl.add_argument("--rho-min", type=positive_float, default=defaults.RHO_MIN, help=f"minimum pixel density, px/m (default {defaults.RHO_MIN:g})")
    pl.set_defaults(func=cmd_plot)
