"""SIGINT and SIGTERM end a command cleanly: one line, exit code 128 + the signal, no temporary files.

Python turns SIGINT into ``KeyboardInterrupt`` but lets SIGTERM kill the
process outright, skipping every ``finally`` block (and so the removal of
temporary files and staging folders). :func:`handlers` makes both raise
:class:`~ptz3d.errors.Interrupted`, a ``KeyboardInterrupt``, so the same
cleanup runs for either.

Two phases, because an exception raised from a signal handler lands wherever
the main thread happens to be, and some libraries' import-time code catches
everything (scipy's docstring parser, networkx's backends) or turns it into
``ImportError: initialization failed``:

* start-up (importing numpy, trimesh, open3d; building the parser): a signal
  is only recorded; :meth:`Stops.arm` raises it once start-up is done;
* the run: a signal raises at once, and also tells
  :mod:`ptz3d.files.output_set` to commit nothing more, so one that a
  library swallows still cannot produce a new output set; ``ptz3d.cli.main``
  reports it when the command returns.

This module imports only the standard library and :mod:`ptz3d.errors`, so
``ptz3d.cli.main`` installs the handlers before anything heavy is imported.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Iterator

from ptz3d.errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def exit_code(signum: int) -> int:
    """The shell's code for a run ended by a signal: 128 + the signal (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


class Stops:
    """The signals that came during one command (see the module header)."""

    def __init__(self):
        self.signum: int | None = None  # the first one
        self.armed = False

    def handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
        if self.armed:
            _output_sets().request_stop(signum)
            raise Interrupted(signum)

    def arm(self) -> None:
        """Start-up is over: raise a signal that came during it, and raise each later one at once."""
        _output_sets()  # imported now, so that the handler never imports
        self.armed = True
        if self.signum is not None:
            _output_sets().request_stop(self.signum)
            raise Interrupted(self.signum)


def _output_sets():
    from ptz3d.files import output_set

    return output_set


@contextlib.contextmanager
def handlers() -> Iterator[Stops]:
    """Within the block, SIGINT and SIGTERM are caught as the module header says; yields the :class:`Stops`.

    A signal ignored when the block starts stays ignored. The previous
    handlers come back afterwards, and the output-set stop is
    cleared (a later command in the same process, as in tests, may write).
    Outside the main thread, where Python cannot set handlers, the signals
    keep their handlers and the :class:`Stops` records nothing.
    """
    stops = Stops()
    if threading.current_thread() is not threading.main_thread():
        yield stops
        return
    # A signal ignored from the start (``nohup``, a shell's background job) stays ignored.
    saved = {sig: signal.signal(sig, stops.handle) for sig in SIGNALS if signal.getsignal(sig) is not signal.SIG_IGN}
    try:
        yield stops
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        module = sys.modules.get("ptz3d.files.output_set")
        if module is not None:
            module.clear_stop()
