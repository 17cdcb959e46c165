#!/usr/bin/env python3
"""Thin script for `ptz3d pano render`: the same arguments, the same outputs (see `--help`)."""

import sys

from ptz3d.cli import main

if __name__ == "__main__":
    sys.exit(main(["pano", "render", *sys.argv[1:]]))
