"""Atomic output: a reader never sees a half-written file, and a failure leaves nothing behind.

:func:`atomic_path` writes one file through a temporary name beside it and
renames it into place only when the write succeeded. Files get the mode the
umask gives a plain ``open`` (:func:`file_mode`), not ``mkstemp``'s 0600, and
an error names the path the caller gave, never the temporary name.
:mod:`ptz3d.files.output_set` does the same for a folder of outputs.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import tempfile
from pathlib import Path
from typing import Iterator

from ptz3d import temporaries


@functools.cache
def umask() -> int:
    """The process umask, read once.

    Linux reports it in ``/proc/self/status``, which changes nothing. Elsewhere
    the only way is to set it and set it back (``os.umask``), which is racy
    with threads that create files meanwhile; it runs once, and the CLI calls
    it at start-up, before any thread starts.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def file_mode() -> int:
    """The mode ``open(path, "w")`` would give a new file: ``0o666 & ~umask``."""
    return 0o666 & ~umask()


def dir_mode() -> int:
    """The mode ``os.mkdir`` would give a new folder: ``0o777 & ~umask``."""
    return 0o777 & ~umask()


def as_user_path(err: OSError, prefix: str | Path, path: str | Path) -> OSError:
    """``err`` with every file name that starts with ``prefix`` (a temporary name) replaced by ``path``.

    ``mkstemp`` and ``os.replace`` name the temporary file in their errors; a
    user gave ``path`` and can act on that name only. ``err`` itself when it
    names no temporary file.
    """
    prefix, path = str(prefix), str(path)

    def user(name):
        if name is None:
            return None
        name = os.fsdecode(name)
        return path if name.startswith(prefix) else name

    if not any(isinstance(n, (str, bytes)) and os.fsdecode(n).startswith(prefix) for n in (err.filename, err.filename2)):
        return err
    return OSError(err.errno, err.strerror or str(err), user(err.filename), None, user(err.filename2))


# Errors of the output's own file system, whatever file the failing call named (shutil.copyfile names its source
# first): a full disk, a used-up quota, a read-only mount. They name the output path the user gave.
OUTPUT_FULL = {errno.ENOSPC: "the disk holding it is full", errno.EDQUOT: "the disk quota there is used up",
               errno.EROFS: "it is on a read-only file system"}


def as_output_error(err: OSError, path: str | Path) -> OSError:
    """``err`` naming the output ``path`` alone when it is one of :data:`OUTPUT_FULL`; else ``err``."""
    if err.errno not in OUTPUT_FULL:
        return err
    return OSError(err.errno, err.strerror or os.strerror(err.errno), str(path))


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    A reader never sees a half-written file, and a failure (or an interrupt)
    leaves nothing behind. The file gets :func:`file_mode`. An ``OSError``
    names ``path``, not the temporary name.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with temporaries.LOCK:  # registered as it is made: a signal removes it (ptz3d.temporaries)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
            temporaries.register(tmp)
        os.close(fd)
        yield Path(tmp)
        # mkstemp makes the file 0600; a writer that reopens it keeps that mode.
        os.chmod(tmp, file_mode())
        with temporaries.LOCK:
            os.replace(tmp, path)
            temporaries.unregister(tmp)
    except OSError as err:
        mapped = as_output_error(as_user_path(err, path.parent / f".{path.name}.", path), path)
        if mapped is err:
            raise
        raise mapped from None
    finally:
        if tmp is not None:
            if os.path.exists(tmp):
                os.unlink(tmp)
            temporaries.unregister(tmp)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
