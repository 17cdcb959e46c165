#!/usr/bin/env python3
"""Write the bundled sample intersection: assets/intersection.glb and assets/intersection.toml.

    .venv/bin/python tools/make_intersection.py [-o assets]
"""

import argparse
from pathlib import Path

from ptz3d.procedural import write_intersection

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "assets")
    glb, toml = write_intersection(ap.parse_args().output)
    print(f"wrote {glb} ({glb.stat().st_size} bytes) and {toml}")


if __name__ == "__main__":
    main()
