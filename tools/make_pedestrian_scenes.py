#!/usr/bin/env python3
"""Write the 2026 paper's pedestrian scenes as scene files into assets/.

    .venv/bin/python tools/make_pedestrian_scenes.py [-o assets]

pedestrians_static.toml (section 4.2), pedestrians_crowd_100.toml (seed 0),
street_line.toml and street_circle.toml (Appendix E, for `ptz3d track`).
"""

import argparse
from pathlib import Path

from ptz3d.experiments.pedestrian_scenes import check_layout, crowd_scene, static_scene, street_scene
from ptz3d.files.scene_writer import write_scene

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "assets")
    out = ap.parse_args().output
    scenes = {"pedestrians_static.toml": static_scene(), "pedestrians_crowd_100.toml": crowd_scene(100, 0),
              "street_line.toml": street_scene("line"), "street_circle.toml": street_scene("circle")}
    for name, scene in scenes.items():
        check_layout(scene)
        print(f"wrote {write_scene(scene, out / name)}")


if __name__ == "__main__":
    main()
