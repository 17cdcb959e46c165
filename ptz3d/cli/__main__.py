"""``python -m ptz3d.cli``: the ``ptz3d`` command."""

import sys

from ptz3d.cli import main

sys.exit(main())
