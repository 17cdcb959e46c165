#!/usr/bin/env python3
"""Thin script for `ptz3d pano extract`: the same arguments, the same outputs (see `--help`)."""

import sys

from ptz3d.cli import main

if __name__ == "__main__":
    sys.exit(main(["pano", "extract", *sys.argv[1:]]))
