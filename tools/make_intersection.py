#!/usr/bin/env python3
"""Write the bundled sample intersection: assets/intersection.glb, assets/intersection.toml
and each camera's rendered panorama in assets/intersection_panoramas/.

    .venv/bin/python tools/make_intersection.py [-o assets] [--panorama-width 2048]
"""

import argparse
from pathlib import Path

from ptz3d.procedural import write_intersection

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "assets")
    ap.add_argument("--panorama-width", type=int, default=2048, help="width of each camera's panorama (0: none)")
    args = ap.parse_args()
    glb, toml = write_intersection(args.output, panorama_width=args.panorama_width or None)
    print(f"wrote {glb} ({glb.stat().st_size} bytes) and {toml}")
    panos = sorted((args.output / "intersection_panoramas").glob("*.jpg")) if args.panorama_width else []
    for p in panos:
        print(f"wrote {p} ({p.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
