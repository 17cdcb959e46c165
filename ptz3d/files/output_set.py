"""Complete output sets: a command's folder of outputs appears all at once, or not at all.

:func:`output_set` yields a hidden staging folder inside the output folder;
the command writes every file there, and on success each is renamed into the
output folder in one short commit, with SIGINT and SIGTERM held off
(:func:`signals_held`). On a failure or an interrupt the staging folder is
removed, so the folder holds either the earlier run's complete set or the new
one, and no temporary files. The output folder itself is never renamed or
removed: it may be ``.`` or hold the user's other files. Files and folders
get the umask's mode (:func:`ptz3d.files.atomic.file_mode`).

Each set leaves a manifest, ``OUT/.ptz3d-set-<kind>.txt``: the files it
wrote, one relative path a line. The next set of the same kind in the same
folder removes, in the same commit, the earlier files it does not write
again (``render`` with fewer cameras leaves no old ``C2.png``), and nothing
else: another command's set in the same folder, and the user's files, stay.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import Iterator

from ptz3d import temporaries
from ptz3d.errors import Interrupted
from ptz3d.files.atomic import dir_mode, file_mode
from ptz3d.files.names import check_file_name

# The signals that end a run; held off while a set is renamed into place.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STAGING_PREFIX = ".ptz3d-staging-"
MANIFEST_PREFIX = ".ptz3d-set-"

# Output folders committed in this process, in order: a command interrupted after
# its commit has written them in full (ptz3d.cli says so instead of "nothing written").
_committed: list[Path] = []
# The signal that asked this process to stop, if one did: no set commits after it.
_stop: list[int] = []


def committed() -> tuple[Path, ...]:
    """The output folders :func:`output_set` has committed in this process."""
    return tuple(_committed)


def request_stop(signum: int) -> None:
    """Commit no output set from now on: a signal asked the run to stop.

    The CLI's signal handler calls it beside raising
    :class:`~ptz3d.errors.Interrupted`, in case some library code catches
    that exception and carries on.
    """
    if not _stop:
        _stop.append(signum)


def clear_stop() -> None:
    """Allow commits again (the next command in the same process)."""
    _stop.clear()


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block ends, then deliver any that came.

    ``pthread_sigmask`` blocks them for this thread; Python runs its handlers
    in the main thread, so a signal another thread caught still reaches them:
    in the main thread, the handlers are also swapped for ones that only
    remember the signal, and the old handlers get it afterwards.
    """
    pending: list[int] = []
    saved = {}
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            saved[sig] = signal.signal(sig, lambda signum, frame: pending.append(signum))
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        for sig, handler in saved.items():
            if handler is not None:  # None: a handler set outside Python, which cannot be put back
                signal.signal(sig, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)  # a signal blocked meanwhile arrives here
        for sig in dict.fromkeys(pending):
            signal.raise_signal(sig)


def _missing_parents(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet, deepest first."""
    out = []
    while not path.exists() and path != path.parent:
        out.append(path)
        path = path.parent
    return out


def _staged(stage: Path) -> tuple[list[Path], list[Path]]:
    """The folders and files under ``stage``, relative to it; folders parents first."""
    dirs, files = [], []
    for root, dnames, fnames in os.walk(stage):
        rel = Path(root).relative_to(stage)
        dirs += [rel / d for d in sorted(dnames)]
        files += [rel / f for f in sorted(fnames)]
    return dirs, files


def manifest_path(out: Path, kind: str) -> Path:
    """The manifest of the last set of ``kind`` committed into ``out``."""
    return out / f"{MANIFEST_PREFIX}{kind}.txt"


def _earlier_files(out: Path, kind: str) -> list[Path]:
    """The files the earlier set of ``kind`` wrote into ``out``, as its manifest lists them.

    The manifest lies in a folder anyone may have written to: only relative
    paths whose every part is a safe file name are taken, so it cannot name a
    file outside ``out``.
    """
    try:
        lines = manifest_path(out, kind).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    return [Path(line) for line in lines
            if line and not Path(line).is_absolute() and not any(check_file_name(part) for part in Path(line).parts)]


def _commit(stage: Path, out: Path, kind: str) -> None:
    """Rename everything staged into ``out``; checked first, so a clash moves nothing."""
    dirs, files = _staged(stage)
    written = set(files)
    stale = [rel for rel in _earlier_files(out, kind) if rel not in written]
    manifest = manifest_path(stage, kind)
    manifest.write_text("".join(f"{rel.as_posix()}\n" for rel in files), encoding="utf-8")
    files.append(manifest.relative_to(stage))
    for rel in dirs:
        if (out / rel).exists() and not (out / rel).is_dir():
            raise IsADirectoryError(21, "a file is in the way of an output folder", str(out / rel))
    for rel in files:
        if (out / rel).is_dir():
            raise IsADirectoryError(21, "a folder is in the way of an output file", str(out / rel))
    fmode, dmode = file_mode(), dir_mode()
    for rel in dirs:
        os.chmod(stage / rel, dmode)
    for rel in files:
        os.chmod(stage / rel, fmode)  # mkstemp's 0600 otherwise
    with signals_held(), temporaries.LOCK:  # the CLI's signal watcher waits for the renames too
        if _stop:
            raise Interrupted(_stop[0])
        for rel in dirs:
            (out / rel).mkdir(exist_ok=True)
        for rel in files:
            os.replace(stage / rel, out / rel)
        for rel in stale:
            if (out / rel).is_file() and not (out / rel).is_symlink():
                with contextlib.suppress(OSError):
                    (out / rel).unlink()
        _committed.append(out)


@contextlib.contextmanager
def output_set(out_dir: str | Path, kind: str) -> Iterator[Path]:
    """Yield a staging folder whose files become ``out_dir``'s together when the block succeeds.

    Write each output to ``stage / name`` (sub-folders are fine). An existing
    file of the same name in ``out_dir`` is replaced; so is the earlier set of
    the same ``kind`` (the command's name, a safe file name): its files that
    this set does not write again are removed. Other files there are left
    alone. On any exception (an interrupt included) nothing new is left:
    the staging folder goes, and so do ``out_dir`` and the parents this call
    created, if still empty. An ``OSError`` names ``out_dir``'s own paths,
    never the staging folder.
    """
    out = Path(out_dir)
    created = _missing_parents(out)
    stage, done = None, False
    try:
        with temporaries.LOCK:  # registered as they are made: a signal removes them (ptz3d.temporaries)
            out.mkdir(parents=True, exist_ok=True)
            for path in created:
                temporaries.register(path, if_empty=True)
            try:
                stage = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
            except OSError as err:  # it names the staging folder it tried; the user knows out
                raise OSError(err.errno, err.strerror or str(err), str(out)) from None
            temporaries.register(stage)
        yield stage
        _commit(stage, out, kind)
        done = True
    except OSError as err:
        names = (_unstage(err.filename, stage, out), _unstage(err.filename2, stage, out))
        if names == (err.filename, err.filename2):
            raise
        raise OSError(err.errno, err.strerror or str(err), names[0], None, names[1]) from None
    finally:
        with signals_held():  # a second Ctrl-C must not leave half a staging folder
            if stage is not None:
                shutil.rmtree(stage, ignore_errors=True)
                temporaries.unregister(stage)
            for path in created:  # deepest first; rmdir leaves a folder someone filled meanwhile
                if not done:
                    with contextlib.suppress(OSError):
                        path.rmdir()
                temporaries.unregister(path)


def _unstage(name, stage: Path | None, out: Path):
    """A file name under the staging folder as the same name under ``out``; any other name as it is."""
    if stage is None or not isinstance(name, (str, bytes)) or not os.fsdecode(name).startswith(str(stage)):
        return name
    return str(out / Path(os.fsdecode(name)).relative_to(stage))
