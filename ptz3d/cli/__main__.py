"""``python -m ptz3d.cli``: the ``ptz3d`` command."""

from ptz3d.cli import run

run()
