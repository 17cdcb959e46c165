#!/usr/bin/env python3
"""How OpenCV's HOG people detector does on a scene's rendered pedestrian proxies.

    .venv/bin/python tools/hog_report.py assets/intersection.toml [--result R] [--permissive]

Renders every camera's view, runs the detector, matches detections to the
pedestrians' analytic boxes (IoU >= 0.3) and prints the totals. `--permissive`
lowers the SVM threshold to -1 and turns off grouping.
"""

import argparse

from ptz3d.files.results import cameras_from_result
from ptz3d.files.scene_file import read_scene
from ptz3d.site import scene_mesh
from ptz3d.render.detectors import detection_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--result", help="a result.json of ptz3d solve: its pan, tilt and zoom")
    ap.add_argument("--permissive", action="store_true")
    args = ap.parse_args()
    scene = read_scene(args.file)
    cams = cameras_from_result(scene, args.result) if args.result else list(scene.cameras)
    params = {"hitThreshold": -1.0, "groupThreshold": 0} if args.permissive else {}
    r = detection_report(scene, cams, scene_mesh(scene), **params)
    print(f"{scene.name}: {len(cams)} cameras, {len(scene.pedestrians)} pedestrians"
          f"{' (permissive)' if args.permissive else ''}")
    print(f"  pedestrian views in an image {r.n_in_image}, visible in the render {r.n_visible}, found {r.n_found}"
          f" (recall {r.recall:.3f}, over visible {r.recall_visible:.3f})")
    print(f"  detections {r.n_detections}, matched to no pedestrian {r.n_unmatched}")


if __name__ == "__main__":
    main()
