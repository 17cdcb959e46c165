"""The ``ptz3d`` command line: a thin layer over the public functions.

One module per command group, each with ``add_parser(sub)`` and its ``cmd_*``
handlers; :mod:`ptz3d.cli.common` holds what they share.

==============================  ===========================================
module                          commands
==============================  ===========================================
:mod:`ptz3d.cli.scene`          ``scene generate``, ``scene check``
:mod:`ptz3d.cli.evaluate`       ``evaluate``
:mod:`ptz3d.cli.plot`           ``plot``
:mod:`ptz3d.cli.solve`          ``solve``, ``compare``
:mod:`ptz3d.cli.render`         ``render``
:mod:`ptz3d.cli.pano`           ``pano render|extract|stitch``, ``views``
:mod:`ptz3d.cli.experiment`     ``experiment scene-coverage|pedestrians|acquisition``
:mod:`ptz3d.cli.alul`           ``alul``
:mod:`ptz3d.cli.track`          ``track``
:mod:`ptz3d.cli.bench`          ``bench``
==============================  ===========================================

Exit codes: 0 success, 2 bad input (one line on stderr naming the file, the
field and the fix; nothing written) or a job over the resource budget.
Angles on the command line and in every output are degrees.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from ptz3d import __version__
from ptz3d.cli import alul, bench, evaluate, experiment, pano, plot, render, scene, solve, track
from ptz3d.errors import BudgetError, SceneError, UsageError

# In the order ``ptz3d --help`` lists them.
COMMAND_GROUPS = (scene, evaluate, plot, solve, render, pano, experiment, alul, track, bench)


def build_parser() -> argparse.ArgumentParser:
    """The ``ptz3d`` parser: every command group's subcommands, each with its handler as ``func``."""
    p = argparse.ArgumentParser(prog="ptz3d", description="Point a network of PTZ cameras so it sees what matters.")
    p.add_argument("--version", action="version", version=f"ptz3d {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in COMMAND_GROUPS:
        group.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``ptz3d`` command; a user's error is one line on stderr and exit code 2."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, BudgetError, UsageError) as err:
        print(f"ptz3d: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        where = err.filename or "output"
        print(f"ptz3d: error: {where}: {err.strerror or err}; check the path and its permissions", file=sys.stderr)
        return 2

