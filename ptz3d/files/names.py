"""Names that become file names: one rule for cameras, pedestrians and poses.

``ptz3d render`` writes ``<camera>.png``, ``pano extract --poses`` writes
``<pose>.png``: a name read from someone else's file must not be able to name a
path. A *safe file name* is

* not empty, and at most :data:`ptz3d.defaults.MAX_NAME_LENGTH` characters;
* without ``/`` or ``\\``, without ``..`` anywhere, and not ``.``;
* without a leading ``.`` (hidden files, and the temporary names of atomic writes);
* without control or unassigned characters (Unicode categories ``C*``: they
  would reach the terminal raw);
* without the characters Windows forbids (``< > : " | ? *``), not ending in a
  space or a dot, and not a Windows device name (``CON``, ``NUL``, ``COM1``...),
  so that an output folder can be copied to any disk.

Names in one list must also differ after :meth:`str.casefold`, so that ``C1``
and ``c1`` cannot overwrite each other's files on a case-insensitive disk.
"""

from __future__ import annotations

import unicodedata
from typing import Iterable

from ptz3d import defaults
from ptz3d.errors import SceneError

WINDOWS_FORBIDDEN = '<>:"|?*'
# Device names Windows reserves whatever the extension ("nul.png" is the null device).
WINDOWS_DEVICES = frozenset({"con", "prn", "aux", "nul", *(f"com{i}" for i in range(1, 10)), *(f"lpt{i}" for i in range(1, 10))})


def control_characters(text: str) -> list[str]:
    """The characters of ``text`` in Unicode categories ``C*`` (control, format, unassigned...)."""
    return [ch for ch in text if unicodedata.category(ch).startswith("C")]


def check_file_name(name: object) -> str | None:
    """What makes ``name`` unsafe as a file name (see the module header), or None when it is safe."""
    if not isinstance(name, str):
        return f"expected a string, got {type(name).__name__}"
    if not name:
        return "the name is empty"
    if len(name) > defaults.MAX_NAME_LENGTH:
        return f"the name has {len(name)} characters, over the limit of {defaults.MAX_NAME_LENGTH}"
    bad = control_characters(name)
    if bad:
        return f"the name holds the control character {ascii(bad[0])}"
    for sep in ("/", "\\"):
        if sep in name:
            return f"the name holds the path separator {sep!r}"
    if ".." in name or name == ".":
        return "the name holds '..' or is '.'"
    if name.startswith("."):
        return "the name starts with '.' (a hidden file)"
    forbidden = [ch for ch in name if ch in WINDOWS_FORBIDDEN]
    if forbidden:
        return f"the name holds {forbidden[0]!r}, which Windows forbids in file names"
    if name[-1] in " .":
        return "the name ends in a space or a dot, which Windows drops"
    if name.split(".")[0].casefold() in WINDOWS_DEVICES:
        return f"{name.split('.')[0]!r} is a Windows device name"
    return None


NAME_FIX = (f"use letters, digits, '-', '_' or '.', at most {defaults.MAX_NAME_LENGTH} characters "
            "(the name becomes a file name)")


def name_problem(name: object) -> str | None:
    """``check_file_name`` as the ``problem; fix`` text of an error line, or None when the name is safe."""
    problem = check_file_name(name)
    if problem is None:
        return None
    shown = ascii(name) if isinstance(name, str) else repr(name)  # escaped: the name must not reach the terminal raw
    return f"{shown} is not a safe file name ({problem}); {NAME_FIX}"


def require_file_name(name: object, path, field: str) -> str:
    """``name`` when it is a safe file name, else a :class:`SceneError` naming ``path`` and ``field``."""
    problem = name_problem(name)
    if problem is not None:
        raise SceneError(path, field, problem)
    return name  # type: ignore[return-value]  # name_problem refuses non-strings


def first_case_clash(names: Iterable[str]) -> tuple[int, int] | None:
    """The indices ``(i, j)``, ``i < j``, of the first two names equal after case folding, or None."""
    seen: dict[str, int] = {}
    for j, name in enumerate(names):
        key = name.casefold()
        if key in seen:
            return seen[key], j
        seen[key] = j
    return None
