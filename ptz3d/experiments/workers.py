"""Worker processes of the experiments: a Ctrl-C stops them without a word; the parent alone reports it.

A Ctrl-C reaches the whole process group, so every worker of a
``ProcessPoolExecutor`` would print its own ``KeyboardInterrupt`` traceback
beside the parent's one line (``ptz3d: interrupted; nothing written``).
:func:`quiet_worker`, a pool's initializer, makes a worker end at once and
silently on SIGINT or SIGTERM, and :func:`stop_workers` ends them when the
parent stops first (a SIGTERM sent to the parent alone), so the pool's
shutdown does not wait for their tasks to finish.
"""

from __future__ import annotations

import multiprocessing
import os
import signal


def _exit_quietly(signum, frame) -> None:
    os._exit(128 + signum)  # no traceback, no cleanup: the worker holds nothing the parent needs


def quiet_worker() -> None:
    """The initializer of a worker process: SIGINT and SIGTERM end it silently (exit code 128 + the signal).

    A signal the worker inherited as ignored stays ignored, as in the parent
    (:func:`ptz3d.cli.interrupt.handlers`): a background job ignores Ctrl-C.
    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, _exit_quietly)


def stop_workers() -> None:
    """End every worker process of this one (``multiprocessing.active_children``), without waiting for their tasks."""
    for child in multiprocessing.active_children():
        child.terminate()
