"""``ptz3d render``: what every camera sees, rendered offscreen (colour, and optionally depth and labels)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import console, load, load_site, output_folder, result_cameras, save_image
from ptz3d.errors import RenderError, UsageError


def cmd_render(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from ptz3d.files.atomic import atomic_path, atomic_write_text
    from ptz3d.files.output_set import output_set
    from ptz3d.render import render_views
    from ptz3d.render.views import label_colours

    scene = load(args.file)
    cams = result_cameras(scene, args.result) if args.result else list(scene.cameras)
    if not cams:
        raise UsageError(f"{args.file}: cameras: the scene has no camera to render; add one")
    from ptz3d.site import check_render

    check_render(scene, cams, args.depth, args.segmentation)  # before the site and the GL context
    detect = args.detect
    if detect == "hog":
        from ptz3d.render.detectors import opencv

        try:
            opencv()  # before any work: without OpenCV, one line and exit 2
        except ImportError as err:
            raise UsageError(f"--detect hog: {err}") from None
    site = load_site(scene, defaults.RHO_MIN)
    found = []
    try:
        with console().status(f"rendering {len(cams)} camera views..."):
            # With --detect, the same views carry the instance pass and the pixels each pedestrian covers alone.
            views = render_views(scene, cams, site.mesh, backend=args.backend, depth=args.depth,
                                 segmentation=args.segmentation, grid=site.grid, unoccluded=detect is not None)
            if detect == "hog":
                from ptz3d.render.detectors import MIN_IOU, camera_detections

                found = camera_detections(scene, cams, site.mesh, backend=args.backend, grid=site.grid, views=views)
    except RenderError as err:
        raise UsageError(f"--backend: {err}") from None
    out = Path(args.output)
    with output_set(out, "render") as stage:  # every view, or none
        for view in views:
            save_image(view.color, stage / f"{view.camera}.png")
            if view.depth is not None:
                with atomic_path(stage / f"{view.camera}.depth.npy") as tmp:
                    with open(tmp, "wb") as fh:
                        np.save(fh, view.depth)
            if view.segmentation is not None:
                save_image(view.segmentation, stage / f"{view.camera}.seg.png")
                save_image(label_colours(view.segmentation), stage / f"{view.camera}.seg.color.png")
        for cam, det in zip(cams, found):
            atomic_write_text(stage / f"{cam.name}.detections.json", json.dumps(det.record, indent=2, allow_nan=False) + "\n")
            save_image(det.image, stage / f"{cam.name}.detections.png")
    print(f"rendered {len(views)} views with {views[0].backend} into {out}/ ({', '.join(v.camera for v in views)})")
    if found:
        n_det = sum(len(d.record["detections"]) for d in found)
        n_matched = sum(d["pedestrian"] is not None for f in found for d in f.record["detections"])
        print(f"hog: {n_det} detections, {n_matched} matched to a pedestrian (IoU >= {MIN_IOU}); "
              "<camera>.detections.json and .detections.png written")
    if args.segmentation:
        from ptz3d.render.views import LABELS

        print("segmentation labels: 0 nothing, " + ", ".join(f"{v} {k}" for k, v in LABELS.items()))
    return 0


def add_parser(sub) -> None:
    """Add ``render`` to the ``ptz3d`` subcommands."""
    re_ = sub.add_parser("render", help="render what every camera sees (offscreen, pyrender)")
    re_.add_argument("file")
    re_.add_argument("--result", help="a result.json of ptz3d solve: render its pan, tilt and zoom")
    re_.add_argument("-o", "--output", required=True, type=output_folder, help="folder for <camera>.png (and <camera>.depth.npy)")
    re_.add_argument("--depth", action="store_true", help="also write depth (float32 metres along the optical axis, NaN where nothing was hit)")
    re_.add_argument("--segmentation", action="store_true", help="also write <camera>.seg.png (0 nothing, 1 ground, 2 building, 3 pedestrian) and "
                     "<camera>.seg.color.png (the labels in the class colours: sky, grey, beige, blue)")
    re_.add_argument("--detect", choices=["hog"], help="also run a people detector on each view (hog: OpenCV's HOG, "
                     "pip install 'ptz3d[detect]') and write <camera>.detections.json and <camera>.detections.png")
    re_.add_argument("--backend", choices=["egl", "osmesa"], default="egl", help="OpenGL platform to try first (default egl; the other is the fallback)")
    re_.set_defaults(func=cmd_render)
