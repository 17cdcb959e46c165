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

A run killed outright (SIGKILL, a power cut) cannot clean up. Each staging
folder is named after its process and locked (``flock``) while in use, so
the next set written into the same folder removes those whose lock is free
and whose process is gone (:func:`remove_stale_staging`), and no other. The
commit itself begins with one atomic rename of the staging folder to a
commit folder; a run killed in the renames after it leaves that folder, and
the next set written there finishes it first (:func:`finish_commits`), so
the folder then holds the new set whole: never a mix of two.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import Iterator

from ptz3d import temporaries
from ptz3d.errors import Interrupted
from ptz3d.files.atomic import OUTPUT_FULL, as_output_error, dir_mode, file_mode
from ptz3d.files.names import check_file_name

# The signals that end a run; held off while a set is renamed into place.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STAGING_PREFIX = ".ptz3d-staging-"
COMMIT_PREFIX = ".ptz3d-commit-"    # a staging folder being renamed into place: decided, finished if cut short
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
    """Rename everything staged into ``out``; checked first, so a clash moves nothing.

    The staging folder is first renamed to a commit folder (one atomic
    rename): from then on the set is decided, and a run killed during the
    renames that follow is finished by the next (:func:`_roll_forward`).
    """
    dirs, files = _staged(stage)
    written = set(files)
    stale = [rel for rel in _earlier_files(out, kind) if rel not in written]
    manifest = manifest_path(stage, kind)
    manifest.write_text("".join(f"{rel.as_posix()}\n" for rel in files), encoding="utf-8")
    for rel in dirs:
        if (out / rel).exists() and not (out / rel).is_dir():
            raise IsADirectoryError(21, "a file is in the way of an output folder", str(out / rel))
    for rel in files + [manifest.relative_to(stage)]:
        if (out / rel).is_dir():
            raise IsADirectoryError(21, "a folder is in the way of an output file", str(out / rel))
    fmode, dmode = file_mode(), dir_mode()
    for rel in dirs:
        os.chmod(stage / rel, dmode)
    for rel in files + [manifest.relative_to(stage)]:
        os.chmod(stage / rel, fmode)  # mkstemp's 0600 otherwise
    with signals_held(), temporaries.LOCK:  # the CLI's signal watcher waits for the renames too
        if _stop:
            raise Interrupted(_stop[0])
        committing = out / (COMMIT_PREFIX + stage.name[len(STAGING_PREFIX):])
        os.rename(stage, committing)
        temporaries.unregister(stage)
        _roll_forward(committing, out, kind, stale)
        _committed.append(out)


def _roll_forward(folder: Path, out: Path, kind: str, stale: list[Path]) -> None:
    """Move a commit folder's files into ``out``, remove the earlier set's ``stale`` files, then the manifest.

    The manifest goes last: while it is still in ``folder``, ``out``'s is the
    earlier set's, so a run that finishes a killed commit (:func:`finish_commits`)
    can tell the stale files again.
    """
    dirs, files = _staged(folder)
    name = manifest_path(Path(), kind)
    for rel in dirs:
        (out / rel).mkdir(exist_ok=True)
    for rel in files:
        if rel != name:
            os.replace(folder / rel, out / rel)
    for rel in stale:
        if (out / rel).is_file() and not (out / rel).is_symlink():
            with contextlib.suppress(OSError):
                (out / rel).unlink()
    if (folder / name).exists():
        os.replace(folder / name, out / name)
    shutil.rmtree(folder, ignore_errors=True)


def finish_commits(out: Path) -> list[Path]:
    """Finish the commits that killed runs began in ``out`` (the new set then stands whole); the folders finished.

    Only commit folders whose lock is free and whose process is gone, as for
    :func:`remove_stale_staging`. A commit's kind is in its manifest's name;
    with the manifest already moved only empty folders were left.
    """
    done = []
    for path, fd in _abandoned(out, COMMIT_PREFIX):
        try:
            manifests = sorted(path.glob(f"{MANIFEST_PREFIX}*.txt"))
            if manifests:
                kind = manifests[0].name[len(MANIFEST_PREFIX):-len(".txt")]
                lines = manifests[0].read_text(encoding="utf-8").splitlines()
                stale = [rel for rel in _earlier_files(out, kind) if rel.as_posix() not in lines]
                _roll_forward(path, out, kind, stale)
            else:
                shutil.rmtree(path, ignore_errors=True)
        except OSError:
            continue  # something in the way: left for the user, as the commit's own check would
        finally:
            os.close(fd)
        done.append(path)
    return done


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
    never the staging folder; a full disk or quota, or a read-only one
    (:data:`~ptz3d.files.atomic.OUTPUT_FULL`), names ``out_dir`` itself.
    """
    out = Path(out_dir)
    created = _missing_parents(out)
    stage, held, done = None, None, False
    try:
        with temporaries.LOCK:  # registered as they are made: a signal removes them (ptz3d.temporaries)
            out.mkdir(parents=True, exist_ok=True)
            for path in created:
                temporaries.register(path, if_empty=True)
            finish_commits(out)
            remove_stale_staging(out)
            try:
                stage = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", dir=out))
                held = _lock(stage)
            except OSError as err:  # it names the staging folder it tried; the user knows out
                raise OSError(err.errno, err.strerror or str(err), str(out)) from None
            temporaries.register(stage)
        yield stage
        _commit(stage, out, kind)
        done = True
    except OSError as err:
        if err.errno in OUTPUT_FULL:  # the output's disk, whichever file (a mesh copied in names its source)
            raise as_output_error(err, out) from None
        names = (_unstage(err.filename, stage, out), _unstage(err.filename2, stage, out))
        if names == (err.filename, err.filename2):
            raise
        raise OSError(err.errno, err.strerror or str(err), names[0], None, names[1]) from None
    finally:
        with signals_held():  # a second Ctrl-C must not leave half a staging folder
            if stage is not None:
                shutil.rmtree(stage, ignore_errors=True)
                temporaries.unregister(stage)
            if held is not None:
                os.close(held)
            for path in created:  # deepest first; rmdir leaves a folder someone filled meanwhile
                if not done:
                    with contextlib.suppress(OSError):
                        path.rmdir()
                temporaries.unregister(path)


def _folder_pid(path: Path, prefix: str) -> int | None:
    """The process id a staging or commit folder's name holds (``<prefix><pid>-<random>``), or None."""
    if not path.name.startswith(prefix):
        return None
    pid, sep, _ = path.name[len(prefix):].partition("-")
    return int(pid) if sep and pid.isdigit() else None


def _process_gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # it exists, another user's
        return False
    return False


def _lock(path: Path) -> int | None:
    """An open descriptor of the folder ``path`` holding its exclusive ``flock``, or None when another holds it.

    The kernel lets the lock go when its holder dies, however it dies. A file
    system without ``flock`` (some network mounts) counts as free: the
    process id alone then decides (:func:`remove_stale_staging`).
    """
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
            os.close(fd)
            return None
    return fd


def _abandoned(out: Path, prefix: str) -> Iterator[tuple[Path, int]]:
    """The folders of ``out`` named ``<prefix><pid>-...`` whose process is gone and whose lock this call takes,
    each with the open descriptor that holds it (the caller closes it)."""
    try:
        entries = sorted(out.iterdir())
    except OSError:
        return
    for path in entries:
        pid = _folder_pid(path, prefix)
        if pid is None or path.is_symlink() or not path.is_dir() or not _process_gone(pid):
            continue
        try:
            fd = _lock(path)
        except OSError:
            continue
        if fd is not None:
            yield path, fd


def remove_stale_staging(out: Path) -> list[Path]:
    """Remove the staging folders that killed runs left in ``out``; the ones removed.

    Only folders named as :func:`output_set` names them whose lock is free and
    whose process is gone: a run still writing holds its lock, and one that
    has made its folder but not locked it yet is still alive. A symlink, a
    file, or a folder of another name is left alone.
    """
    removed = []
    for path, fd in _abandoned(out, STAGING_PREFIX):
        try:
            shutil.rmtree(path, ignore_errors=True)
        finally:
            os.close(fd)
        if not path.exists():
            removed.append(path)
    return removed


def _unstage(name, stage: Path | None, out: Path):
    """A file name under the staging folder as the same name under ``out``; any other name as it is."""
    if stage is None or not isinstance(name, (str, bytes)) or not os.fsdecode(name).startswith(str(stage)):
        return name
    return str(out / Path(os.fsdecode(name)).relative_to(stage))
