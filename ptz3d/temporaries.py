"""The temporary files and staging folders in use, so that a process stopped by a signal leaves none behind.

:func:`ptz3d.files.atomic.atomic_path` and
:func:`ptz3d.files.output_set.output_set` register what they create here,
under :data:`LOCK`, and unregister it once it is renamed into place or
removed. The CLI's signal watcher (:mod:`ptz3d.cli.interrupt`) takes the same
lock, removes whatever is registered and ends the process, so a signal that
lands while the main thread is deep in a C call (a MILP solve, a ray cast)
still ends the run at once, with nothing half-written. A commit of an output
set holds the lock while it renames, so a signal waits for it to finish.

This module imports only the standard library: the watcher needs it before
anything heavy is imported.
"""

from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path

LOCK = threading.RLock()
# Each registered path, and whether it goes only if empty (an output folder the run created).
_paths: dict[Path, bool] = {}


def register(path: str | Path, if_empty: bool = False) -> None:
    """``path`` (a file or a folder) is temporary: remove it if the process is stopped. Call with :data:`LOCK` held.

    ``if_empty``: a folder the run created for its outputs, removed only while
    it is still empty (whatever else a stop leaves there stays).
    """
    _paths[Path(path)] = if_empty


def unregister(path: str | Path) -> None:
    """``path`` is no longer temporary (renamed into place, or removed)."""
    with LOCK:
        _paths.pop(Path(path), None)


def remove_all() -> None:
    """Remove every registered path (the process is about to end). Call with :data:`LOCK` held.

    Files and staging folders first, then the empty folders, deepest first.
    """
    for path, if_empty in sorted(_paths.items(), key=lambda item: (item[1], -len(item[0].parts))):
        try:
            if if_empty:
                path.rmdir()
            elif path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                os.unlink(path)
        except OSError:
            pass
    _paths.clear()
