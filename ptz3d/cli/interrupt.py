"""SIGINT and SIGTERM end a command cleanly: one line, exit code 128 + the signal, no temporary files.

Python runs a signal's handler only when the main thread next runs Python
code, which can be a minute away inside a C call (a MILP solve, an import of
Open3D); and it lets SIGTERM kill the process outright, skipping every
``finally`` block. So :func:`handlers` sets a *watcher*: a thread woken at
once by the signal (``signal.set_wakeup_fd``) that takes
:data:`ptz3d.temporaries.LOCK`, removes every temporary file and staging
folder still registered (:mod:`ptz3d.temporaries`), stops the experiments'
worker processes, prints the one line and ends the process
(``os._exit``). An output set being renamed into place holds the same lock,
so a signal then waits for the commit and the line says the set is complete.

Where no watcher can run (not the main thread, or the wakeup descriptor is
taken), the handlers fall back to raising :class:`~ptz3d.errors.Interrupted`
in the main thread, in two phases, because some libraries' import-time code
catches everything (scipy's docstring parser, networkx's backends) or turns
it into ``ImportError: initialization failed``:

* start-up (importing numpy, trimesh, open3d; building the parser): a signal
  is only recorded; :meth:`Stops.arm` raises it once start-up is done;
* the run: a signal raises at once, and also tells
  :mod:`ptz3d.files.output_set` to commit nothing more, so one that a
  library swallows still cannot produce a new output set; ``ptz3d.cli.main``
  reports it when the command returns.

This module imports only the standard library, :mod:`ptz3d.errors` and
:mod:`ptz3d.temporaries`, so ``ptz3d.cli.main`` installs the handlers before
anything heavy is imported.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import traceback
from typing import Iterator

from ptz3d import temporaries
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
        self.watched = False  # a watcher thread ends the process (see the module header)
        self.debug = False  # the watcher also prints where the main thread was
        self.committed_before = 0  # output sets committed in this process before this command

    def handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
        if self.watched:
            return  # the watcher, woken by the same signal, ends the process
        if self.armed:
            _output_sets().request_stop(signum)
            raise Interrupted(signum)

    def done(self) -> tuple:
        """The output folders this command committed (those before it in the process left out)."""
        return committed()[self.committed_before:]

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


def committed() -> tuple:
    """The output folders committed so far in this process (none while the output module is not even imported)."""
    module = sys.modules.get("ptz3d.files.output_set")
    return module.committed() if module is not None else ()


def interrupted_text(done: tuple) -> str:
    """The one line's text: ``interrupted; nothing written``, or which output sets were complete before the signal."""
    what = f"{', '.join(map(str, done))} already complete" if done else "nothing written"
    return f"interrupted; {what}"


def _end(stops: Stops, signum: int) -> None:
    """Remove the temporaries, stop the workers, print the one line and end the process (the watcher's act)."""
    with temporaries.LOCK:  # an output set being committed holds it: its renames finish first
        temporaries.remove_all()
        if "multiprocessing" in sys.modules:  # the experiments' workers (ptz3d.experiments.workers)
            for child in sys.modules["multiprocessing"].active_children():
                child.terminate()
        done = stops.done()
        if stops.debug:
            frame = sys._current_frames().get(threading.main_thread().ident)
            if frame is not None:
                traceback.print_stack(frame, file=sys.stderr)
        if sys.stderr.isatty():
            sys.stderr.write("\r\x1b[K\x1b[?25h")  # clear a progress line, show the cursor rich hid
        sys.stderr.write(f"ptz3d: {interrupted_text(done)}\n")
        sys.stderr.flush()
        sys.stdout.flush()
        os._exit(exit_code(signum))


def _watch(read_fd: int, stops: Stops) -> None:
    """The watcher thread: wait for a signal byte from the wakeup descriptor, then :func:`_end`."""
    while True:
        try:
            data = os.read(read_fd, 64)
        except OSError:
            return
        if not data:  # the write end closed: the command is over
            return
        for signum in data:
            if signum in SIGNALS:
                _end(stops, signum)


@contextlib.contextmanager
def _watcher(stops: Stops) -> Iterator[None]:
    """Run the watcher thread within the block (see the module header); nothing when the descriptor is taken."""
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    try:
        old = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    except (ValueError, OSError):
        os.close(read_fd)
        os.close(write_fd)
        yield
        return
    if old != -1:  # someone else's (an event loop's): leave it to them
        signal.set_wakeup_fd(old)
        os.close(read_fd)
        os.close(write_fd)
        yield
        return
    thread = threading.Thread(target=_watch, args=(read_fd, stops), name="ptz3d-signal-watcher", daemon=True)
    thread.start()
    stops.watched = True
    try:
        yield
    finally:
        stops.watched = False
        signal.set_wakeup_fd(-1)
        os.close(write_fd)  # the watcher reads EOF and returns
        thread.join(timeout=5)
        os.close(read_fd)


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
        with _watcher(stops):
            yield stops
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        module = sys.modules.get("ptz3d.files.output_set")
        if module is not None:
            module.clear_stop()
