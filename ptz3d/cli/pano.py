"""``ptz3d pano render|extract|stitch`` and ``ptz3d views``: equirectangular panoramas and the views cut from them.

A *poses file* (JSON) lists perspective views by name, the format that
``pano extract --poses`` reads and ``pano stitch --poses`` pairs with images
(by file stem)::

    [{"name": "C1", "pan": 45.0, "tilt": 10.0, "zoom": 2.0,
      "hfov": 60.0, "size": [1280, 960]}, ...]

``pan`` and ``tilt`` are degrees in the world convention (pan counter-clockwise
from east, tilt below the horizon, negative looking up); ``zoom`` defaults to 1,
``hfov`` (at zoom 1) to 60 and ``size`` to 1280 x 960.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ptz3d import budget, defaults
from ptz3d.cli.common import (ALPHA_SUFFIXES, IMAGE_FORMATS, console, finite_float, load, load_site, output_file,
                              output_folder, place_problem, result_cameras, save_image, suffix_problem)
from ptz3d.errors import RenderError, UsageError
from ptz3d.files.names import first_case_clash, name_problem


class Pose(NamedTuple):
    """One perspective view of a panorama; angles in radians."""

    name: str
    pan: float
    tilt: float
    zoom: float
    hfov: float
    size: tuple[int, int]

    def pinhole(self):
        from ptz3d.render.panorama import pinhole

        return pinhole(self.pan, self.tilt, self.zoom, self.hfov, self.size)


def make_pose(where: str, name: str, pan: float, tilt: float, zoom: float, hfov: float, size: tuple[int, int]) -> Pose:
    """A checked :class:`Pose` from degrees; ``where`` names the input in the error line."""
    values = {"pan": pan, "tilt": tilt, "zoom": zoom, "hfov": hfov}
    for key, v in values.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise UsageError(f"{where}: {key}: {v!r} is not a finite number; give degrees (zoom: a factor >= 1)")
    if not -90.0 <= tilt <= 90.0:
        raise UsageError(f"{where}: tilt: {tilt:g} is outside [-90, 90]; give degrees below the horizon (90 = straight down, negative = up)")
    if zoom < 1.0:
        raise UsageError(f"{where}: zoom: {zoom:g} is below 1; give the optical zoom factor, 1 or more")
    if not 0.0 < hfov < 180.0:
        raise UsageError(f"{where}: hfov: {hfov:g} is not in (0, 180); give the horizontal field of view at zoom 1 in degrees")
    if not isinstance(size, (tuple, list)) or len(size) != 2 or \
            any(not isinstance(s, int) or isinstance(s, bool) or s < 1 for s in size):
        raise UsageError(f"{where}: size: {size!r} is not [width, height] in whole pixels; give for example [1280, 960]")
    return Pose(name, math.radians(pan % 360.0), math.radians(tilt), float(zoom), math.radians(hfov), (size[0], size[1]))


def read_poses(path: str) -> list[Pose]:
    """The views of a poses file (see the module header); a bad file is one :class:`UsageError` line."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as err:
        raise UsageError(f"--poses: {path}: cannot read it ({err.strerror or err}); check the path") from None
    except ValueError as err:
        raise UsageError(f"--poses: {path}: not JSON ({err}); give a list of {{name, pan, tilt, zoom}} objects") from None
    if not isinstance(doc, list) or not doc:
        raise UsageError(f"--poses: {path}: not a non-empty list; give a list of {{name, pan, tilt, zoom}} objects")
    poses = []
    known = {"name", "pan", "tilt", "zoom", "hfov", "size"}
    for i, item in enumerate(doc):
        where = f"{path}: [{i}]"
        if not isinstance(item, dict):
            raise UsageError(f"{where}: not an object; give {{name, pan, tilt, zoom}}")
        missing = [k for k in ("name", "pan", "tilt") if k not in item]
        if missing:
            raise UsageError(f"{where}: {missing[0]}: missing; every view needs name, pan and tilt")
        unknown = sorted(set(item) - known)
        if unknown:
            raise UsageError(f"{where}: {unknown[0]}: unknown key; use only {', '.join(sorted(known))}")
        name = item["name"]
        problem = name_problem(name)  # the name becomes <name>.png: the one rule of ptz3d.files.names
        if problem is not None:
            raise UsageError(f"{where}: name: {problem}")
        size = item.get("size", list(defaults.RESOLUTION))
        poses.append(make_pose(where, name, item["pan"], item["tilt"], item.get("zoom", 1.0),
                               item.get("hfov", defaults.HFOV_DEG), tuple(size) if isinstance(size, list) else size))
    clash = first_case_clash([p.name for p in poses])
    if clash is not None:
        j = clash[1]
        raise UsageError(f"{path}: [{j}]: name: {poses[j].name!r} is used twice (names are compared ignoring case, "
                         "as some disks do); give each view its own name")
    return poses


def header_pixels(path: str) -> int:
    """Pixels of an image, from its header alone (nothing decoded); 0 when unreadable (:func:`read_image` says why)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return im.width * im.height
    except (OSError, ValueError, UnidentifiedImageError, Image.DecompressionBombError):
        return 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, for example 1280x960") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"{text!r} has a side below 1 pixel")
    return w, h


# --------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------

def cmd_pano_render(args: argparse.Namespace) -> int:
    from ptz3d.render.views import render_panorama

    scene = load(args.file)
    names = [c.name for c in scene.cameras]
    if args.camera not in names:
        raise UsageError(f"--camera: no camera named {args.camera!r} in {args.file}; use one of: {', '.join(names) or '(none: add a camera)'}")
    if args.width < 8 or args.width % 2:
        raise UsageError(f"--width: {args.width} is not an even number of pixels >= 8; give for example 4096")
    cam = next(c for c in scene.cameras if c.name == args.camera)
    from ptz3d.site import estimate_bytes

    budget.check_panorama_render(args.width, base=estimate_bytes(scene))  # before the site and the GL context
    site = load_site(scene, defaults.RHO_MIN)
    try:
        with console().status(f"rendering a {args.width}x{args.width // 2} panorama from {cam.name}..."):
            pano = render_panorama(scene, cam, site.mesh, width=args.width, backend=args.backend, grid=site.grid)
    except RenderError as err:
        raise UsageError(f"--backend: {err}") from None
    save_image(pano.color, Path(args.output))
    print(f"rendered {args.output} ({args.width}x{args.width // 2}, equirectangular, centre column at pan "
          f"{math.degrees(pano.yaw_offset):g} deg) with {pano.backend}")
    return 0


def cmd_pano_extract(args: argparse.Namespace) -> int:
    from ptz3d.files.images import read_panorama
    from ptz3d.render.panorama import extract_views

    if args.poses is None and (args.pan is None or args.tilt is None):
        raise UsageError("--pan/--tilt: missing; give --pan and --tilt (degrees) for one view, or --poses FILE for many")
    if args.poses is not None and (args.pan is not None or args.tilt is not None):
        raise UsageError("--poses: given with --pan/--tilt; use one form: a single view or a poses file")
    # -o is a file, or a folder with --poses: checked here, before any work, as the argparse types would.
    problem = (place_problem(args.output, folder=True) if args.poses is not None else
               suffix_problem(args.output, tuple(IMAGE_FORMATS)) or place_problem(args.output, folder=False))
    if problem:
        raise UsageError(f"-o: {problem}")
    # The views are held until written: refused before the panorama is even decoded.
    if args.poses is not None:
        poses = read_poses(args.poses)
    else:
        poses = [make_pose("command line", Path(args.output).stem, args.pan, args.tilt, args.zoom, args.hfov, args.size)]
    budget.check_extract([p.size for p in poses], "--poses" if args.poses is not None else "--size", header_pixels(args.pano))
    pano = read_panorama(args.pano)
    yaw = math.radians(args.yaw_offset)
    with console().status(f"extracting {len(poses)} view(s)..."):
        images = extract_views(pano, [p.pinhole() for p in poses], yaw_offset=yaw)
    out = Path(args.output)
    if args.poses is None:
        save_image(images[0], out)
        print(f"wrote {out} ({poses[0].size[0]}x{poses[0].size[1]})")
        return 0
    from ptz3d.files.output_set import output_set

    with output_set(out, "pano-extract") as stage:  # every view, or none
        for pose, image in zip(poses, images):
            save_image(image, stage / f"{pose.name}.png")
    print(f"wrote {len(poses)} views into {out}/ ({', '.join(p.name + '.png' for p in poses)})")
    return 0


def cmd_pano_stitch(args: argparse.Namespace) -> int:
    from ptz3d.files.images import read_rgb8
    from ptz3d.render.panorama import stitch

    poses = {p.name: p for p in read_poses(args.poses)}
    images, views = [], []
    for path in args.images:
        stem = Path(path).stem
        if stem not in poses:
            raise UsageError(f"--poses: {args.poses}: no view named {stem!r} for image {path}; add its pan, tilt and zoom")
        image = read_rgb8(path)
        pose = poses[stem]
        if (image.shape[1], image.shape[0]) != pose.size:
            raise UsageError(f"{path}: {image.shape[1]}x{image.shape[0]} does not match size {list(pose.size)} in {args.poses}; fix the size there")
        images.append(image)
        views.append(pose.pinhole())
    if args.width < 8 or args.width % 2:
        raise UsageError(f"--width: {args.width} is not an even number of pixels >= 8; give for example 4096")
    budget.check_panorama_render(args.width, rendered=False,
                                 base=budget.extract_bytes([(im.shape[1], im.shape[0]) for im in images]))
    with console().status(f"stitching {len(images)} images..."):
        pano, covered = stitch(images, views, (args.width, args.width // 2), yaw_offset=math.radians(args.yaw_offset))
    # Uncovered pixels are transparent: marked, not invented.
    rgba = np.dstack([pano, np.where(covered, 255, 0).astype(np.uint8)])
    save_image(rgba, Path(args.output))
    print(f"wrote {args.output} ({args.width}x{args.width // 2} RGBA): {100 * covered.mean():.1f} % of the sphere "
          "covered, the rest transparent")
    return 0


def cmd_views(args: argparse.Namespace) -> int:
    from ptz3d.files.images import read_panorama
    from ptz3d.render.panorama import extract_view, pinhole_of

    scene = load(args.file)
    cams = result_cameras(scene, args.result) if args.result else list(scene.cameras)
    with_pano = [c for c in cams if c.panorama is not None]
    if not with_pano:
        raise UsageError(f"{args.file}: cameras: no camera has a panorama; add panorama = \"FILE\" to a camera")
    from ptz3d.files.output_set import output_set

    out = Path(args.output)
    index = {id(c): i for i, c in enumerate(cams)}
    for cam in with_pano:  # one view at a time, each beside its panorama
        budget.check_extract([cam.resolution], f"cameras[{index[id(cam)]}].resolution", header_pixels(cam.panorama),
                             source=args.file)
    with output_set(out, "views") as stage:  # every view, or none
        for cam in with_pano:
            pano = read_panorama(cam.panorama)
            save_image(extract_view(pano, pinhole_of(cam), yaw_offset=cam.pano_yaw_offset), stage / f"{cam.name}.png")
    skipped = [c.name for c in cams if c.panorama is None]
    print(f"wrote {len(with_pano)} views cut from panoramas into {out}/ ({', '.join(c.name for c in with_pano)})"
          + (f"; no panorama for {', '.join(skipped)}" if skipped else ""))
    return 0


# --------------------------------------------------------------------------
# the parser
# --------------------------------------------------------------------------

def add_parser(sub) -> None:
    """Add ``pano`` (render, extract, stitch) and ``views`` to the ``ptz3d`` subcommands."""
    pano = sub.add_parser("pano", help="equirectangular panoramas: render one, cut views from it, stitch views into one")
    psub = pano.add_subparsers(dest="pano_command", required=True, metavar="SUBCOMMAND")

    pr = psub.add_parser("render", help="render the 360 x 180 panorama seen from a camera's position")
    pr.add_argument("file", help="scene file")
    pr.add_argument("--camera", required=True, help="name of the camera whose position to render from")
    pr.add_argument("-o", "--output", required=True, type=output_file(tuple(IMAGE_FORMATS)),
                    help=f"image to write, its format from the suffix: {', '.join(IMAGE_FORMATS)}")
    pr.add_argument("--width", type=int, default=4096, help="panorama width in pixels, even (default 4096; height = width / 2)")
    pr.add_argument("--backend", choices=["egl", "osmesa"], default="egl", help="OpenGL platform to try first (default egl)")
    pr.set_defaults(func=cmd_pano_render)

    pe = psub.add_parser("extract", help="the perspective view of an equirectangular image at a pan, tilt and zoom")
    pe.add_argument("pano", help="equirectangular image (PNG, JPEG or TIFF, 8 or 16 bits or float; width = 2 x height, at least 64 x 32)")
    pe.add_argument("--pan", type=finite_float, help="degrees, counter-clockwise from east (the world convention)")
    pe.add_argument("--tilt", type=finite_float, help="degrees below the horizon (90 = straight down, negative = up)")
    pe.add_argument("--zoom", type=finite_float, default=1.0, help="optical zoom factor (default 1)")
    pe.add_argument("--hfov", type=finite_float, default=defaults.HFOV_DEG, help=f"horizontal field of view at zoom 1, degrees (default {defaults.HFOV_DEG:g})")
    pe.add_argument("--size", type=_size, default=tuple(defaults.RESOLUTION), help="output WIDTHxHEIGHT (default 1280x960)")
    pe.add_argument("--yaw-offset", type=finite_float, default=0.0, help="world pan of the panorama's centre column, degrees (default 0)")
    pe.add_argument("--poses", help="a poses file (JSON list of name, pan, tilt, zoom[, hfov, size]): extract them all into the folder -o")
    pe.add_argument("-o", "--output", required=True,
                    help=f"image to write, its format from the suffix ({', '.join(IMAGE_FORMATS)}); "
                         "with --poses a folder for <name>.png")
    pe.set_defaults(func=cmd_pano_extract)

    ps = psub.add_parser("stitch", help="blend perspective images at known pan, tilt, zoom into an equirectangular panorama")
    ps.add_argument("images", nargs="+", help="images, each named after its view in the poses file (file stem = name)")
    ps.add_argument("--poses", required=True, help="poses file: the pan, tilt, zoom (and hfov, size) of each image")
    ps.add_argument("-o", "--output", required=True, type=output_file(ALPHA_SUFFIXES),
                    help=f"RGBA image to write, transparent where no image covers: {', '.join(ALPHA_SUFFIXES)}")
    ps.add_argument("--width", type=int, default=4096, help="panorama width in pixels, even (default 4096)")
    ps.add_argument("--yaw-offset", type=finite_float, default=0.0, help="world pan of the panorama's centre column, degrees (default 0)")
    ps.set_defaults(func=cmd_pano_stitch)

    vw = sub.add_parser("views", help="each camera's view cut from its panorama (scene file key panorama) at its pan, tilt and zoom")
    vw.add_argument("file", help="scene file whose cameras name panoramas")
    vw.add_argument("--result", help="a result.json of ptz3d solve: cut the views at its pan, tilt and zoom")
    vw.add_argument("-o", "--output", required=True, type=output_folder, help="folder for <camera>.png")
    vw.set_defaults(func=cmd_views)
