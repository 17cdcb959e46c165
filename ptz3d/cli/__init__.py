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
:mod:`ptz3d.cli.plan`           ``plan`` (mounts, models and pointing: :mod:`ptz3d.placement`)
:mod:`ptz3d.cli.patrol`         ``patrol`` (preset tours over a cycle: :mod:`ptz3d.patrol`)
:mod:`ptz3d.cli.render`         ``render``
:mod:`ptz3d.cli.report`         ``report`` (the design report, HTML and PDF)
:mod:`ptz3d.cli.export`         ``export`` (presets: ONVIF, CSV, JSON)
:mod:`ptz3d.cli.pano`           ``pano render|extract|stitch``, ``views``
:mod:`ptz3d.cli.experiment`     ``experiment scene-coverage|pedestrians|acquisition``
:mod:`ptz3d.cli.alul`           ``alul``
:mod:`ptz3d.cli.track`          ``track``
:mod:`ptz3d.cli.serve`          ``serve`` (the web tool)
:mod:`ptz3d.cli.bench`          ``bench``
==============================  ===========================================

Exit codes: 0 success; 2 bad input (one line on stderr naming the file, the
field and the fix; nothing written), a job over the resource budget, or out
of memory; 1 anything unexpected (one line; ``ptz3d --debug COMMAND`` shows
the traceback); 130 and 143 a run stopped by SIGINT or SIGTERM (one line;
the output folder keeps its earlier complete set). Angles on the command
line and in every output are degrees.

The command modules are imported inside :func:`build_parser`, after the
signal handlers are in place: they pull in numpy, trimesh and open3d, and a
Ctrl-C during those imports must be the same one line.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import time
import traceback
from typing import Sequence

from ptz3d.cli import interrupt

# In the order ``ptz3d --help`` lists them: modules of ptz3d.cli, each with add_parser(sub).
COMMAND_GROUPS = ("scene", "evaluate", "plot", "solve", "plan", "patrol", "render", "report", "export", "pano", "experiment", "alul", "track", "serve", "bench")


class Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line: ``ptz3d: error: <command>: <problem>; see --help``."""

    def error(self, message: str):
        command = self.prog.removeprefix("ptz3d").strip()
        where = f"{command}: " if command else ""
        self.exit(2, f"ptz3d: error: {where}{_one_line(message)}; see {self.prog} --help\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``ptz3d`` parser: every command group's subcommands, each with its handler as ``func``.

    Global options (given before the command) are added here, one line each.
    """
    from ptz3d import __version__

    p = Parser(prog="ptz3d", description="Point a network of PTZ cameras so it sees what matters.")
    p.add_argument("--version", action="version", version=f"ptz3d {__version__}")
    p.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error (give it before the command)")
    p.add_argument("--max-memory", metavar="SIZE", help="memory budget of the job, for example 32G or 512M (default "
                   "$PTZ3D_MAX_MEMORY, else 16G); a job estimated over it is refused before it starts")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_GROUPS:
        importlib.import_module(f"ptz3d.cli.{name}").add_parser(sub)
    return p


def _one_line(text) -> str:
    """An error's text on one line: its own line breaks as spaces, any other character that is not printable
    (from a stranger's file: a form feed, a terminal escape) escaped (:func:`ptz3d.errors.one_line`)."""
    from ptz3d.errors import one_line

    return one_line(" ".join(str(text).replace("\r", " ").split("\n")))


def _wants_debug(argv: Sequence[str]) -> bool:
    """Whether ``--debug`` comes before the command (known before the parser is even built)."""
    for arg in argv:
        if arg == "--debug":
            return True
        if not arg.startswith("-"):
            return False
    return False


def _report(debug: bool, line: str, code: int) -> int:
    if debug:
        traceback.print_exc()
    print(f"ptz3d: {_one_line(line)}", file=sys.stderr)
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``ptz3d`` command; see the module header for what a failure prints and its exit code."""
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    debug = _wants_debug(argv)
    with interrupt.handlers() as stops:
        stops.debug = debug
        try:
            stops.committed_before = len(interrupt.committed())
            code = _run(argv, stops)
            if stops.signum is None:
                return code
            # A signal whose exception some library swallowed: the run went on, but committed nothing after it.
            return _interrupted(debug, stops, stops.signum)
        except KeyboardInterrupt as err:  # SIGINT, or SIGTERM (ptz3d.cli.interrupt)
            signum = stops.signum or getattr(err, "signum", None) or signal.SIGINT  # the first signal
            return _interrupted(debug, stops, signum)
        except MemoryError as err:
            detail = f" ({err})" if str(err) else ""
            return _report(debug, f"error: out of memory{detail}; make the job smaller (a coarser interval, a smaller "
                                  "ROI or image) or lower --max-memory to what this machine can hold", 2)
        except Exception as err:
            if stops.signum is not None:  # e.g. ImportError("initialization failed"): an import the signal cut
                return _interrupted(debug, stops, stops.signum)
            return _report(debug, f"error: {type(err).__name__}: {err}; run with --debug for the traceback", 1)


def run() -> None:
    """The ``ptz3d`` console script: :func:`main` on ``sys.argv``, then end the process with its code.

    It ends with ``os._exit`` once the output streams are flushed: every
    output was written and closed by then (atomically), and a normal
    interpreter shutdown tears down Open3D, numpy and matplotlib for no use.
    That takes a while, a signal meanwhile would kill the process with no line,
    and after a signal that cut a native library's import short it can hang.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _interrupted(debug: bool, stops: interrupt.Stops, signum: int) -> int:
    if stops.watched and stops.signum is not None:
        # The watcher thread, woken by the same signal, prints the line and ends the process within
        # milliseconds (ptz3d.cli.interrupt); printing here too would say it twice.
        time.sleep(10.0)
    return _report(debug, interrupt.interrupted_text(stops.done()), interrupt.exit_code(signum))


def _run(argv: list[str], stops: interrupt.Stops) -> int:
    """Parse and run; a user's error is one line on stderr and exit code 2."""
    from ptz3d.errors import BudgetError, MeshError, RasterError, RenderError, SceneError, UsageError
    from ptz3d.files.atomic import umask

    umask()  # read once, before any thread starts (see its docstring)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:  # --help, --version, or a bad option (its one line is printed)
        return done.code if isinstance(done.code, int) else 2
    stops.arm()  # start-up is over: from here a signal raises at once
    try:
        from ptz3d import budget

        budget.configure(args.max_memory)  # --max-memory, else PTZ3D_MAX_MEMORY: a bad value is one line
        return args.func(args)
    except (SceneError, BudgetError, UsageError, MeshError, RasterError, RenderError) as err:
        print(f"ptz3d: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except OSError as err:
        from ptz3d.files.atomic import OUTPUT_FULL

        where = err.filename or "output"
        if err.errno in OUTPUT_FULL:
            print(_one_line(f"ptz3d: error: {where}: {err.strerror or err} ({OUTPUT_FULL[err.errno]}); nothing of this "
                            "run was written there: free space, or write elsewhere with -o"), file=sys.stderr)
            return 2
        print(_one_line(f"ptz3d: error: {where}: {err.strerror or err}; check the path and its permissions"), file=sys.stderr)
        return 2
