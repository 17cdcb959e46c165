"""Every exception type ptz3d raises to its users, at the bottom of the import graph.

Each error's text is the one line a user sees (``ptz3d: error: <text>``, exit
code 2): what is wrong and how to fix it. This module imports nothing from
ptz3d, so any module may raise these.

========================  =====================  =============================================
error                     base                   raised for
========================  =====================  =============================================
:class:`SceneError`       ``ValueError``         a bad scene file: ``file: field: problem; fix``
:class:`SceneErrors`      ``SceneError``         every problem of one scene file, for ``scene check``
:class:`BudgetError`      ``ValueError``         a job too large for the resource budget
:class:`MeshError`        ``ValueError``         a mesh file trimesh cannot use
:class:`RasterError`      ``ValueError``         a heightmap or ROI-mask file that cannot be used
:class:`RenderError`      ``RuntimeError``       no offscreen OpenGL platform works
:class:`UsageError`       ``Exception``          a bad command-line value
:class:`Interrupted`      ``KeyboardInterrupt``  a run stopped by SIGINT or SIGTERM
========================  =====================  =============================================
"""

from __future__ import annotations

from pathlib import Path


def one_line(text: str) -> str:
    """``text`` on one line, whatever a key or value in a file holds: each character that is not printable
    (a line break of any kind, a form feed, a terminal escape) is written as its escape (``\\n``, ``\\x0c``)."""
    return "".join(ch if ch.isprintable() or ch == " " else ch.encode("unicode_escape").decode("ascii")
                   for ch in str(text))


class SceneError(ValueError):
    """A bad scene file: ``str(err)`` is ``"<file>: <field>: <problem>; <fix>"``."""

    def __init__(self, path: str | Path | None, field: str, problem: str):
        self.path = str(path) if path is not None else "<scene>"
        self.field = field
        self.problem = problem
        text = f"{self.path}: {field}: {problem}" if field else f"{self.path}: {problem}"
        super().__init__(one_line(text))


class SceneErrors(SceneError):
    """Every problem found in one scene file (up to a limit), in file order.

    ``errors`` holds one :class:`SceneError` per problem; ``str(err)`` stays one
    line for commands that print one: the first error, plus how many more and
    where to see them all (``ptz3d scene check FILE``). ``truncated`` is True
    when the reader stopped at its limit and more problems may follow.
    """

    def __init__(self, errors: list[SceneError], truncated: bool = False):
        if not errors:
            raise ValueError("SceneErrors needs at least one error")
        self.errors = list(errors)
        self.truncated = truncated
        first = errors[0]
        more = len(errors) - 1
        problem = first.problem
        if more or truncated:
            problem += f" (and {more}{'+' if truncated else ''} more; run ptz3d scene check {first.path})"
        super().__init__(first.path, first.field, problem)
        self.problem = first.problem


class BudgetError(ValueError):
    """A job too large for the resource budget (:mod:`ptz3d.defaults`), refused before it starts.

    ``str(err)`` is one line: what the job needs against the budget, and what
    to change (the interval, the ROI, the cameras), for example
    ``"line of sight: 1.6e9 rays need 36.2 GiB, over the 4 GiB budget; raise interval to 2 or shrink the ROI"``.
    The CLI prints it and exits with code 2, like a :class:`SceneError`.
    """

    def __init__(self, message: str):
        super().__init__(one_line(message))


class MeshError(ValueError):
    """A mesh file that cannot be used; the text says why."""


class RasterError(ValueError):
    """A heightmap or mask file that cannot be used; the text names the file, the problem and the fix."""


class RenderError(RuntimeError):
    """No offscreen OpenGL platform works on this machine; the text says what was tried."""


class UsageError(Exception):
    """A bad command-line value; its text is the one line shown to the user."""


class Interrupted(KeyboardInterrupt):
    """A run stopped by the signal ``signum`` (SIGINT or SIGTERM); the CLI exits with 128 + ``signum``.

    A ``KeyboardInterrupt``, so SIGTERM unwinds the same ``finally`` blocks
    (temporary files, staging folders) that Ctrl-C does.
    """

    def __init__(self, signum: int):
        super().__init__(f"signal {signum}")
        self.signum = signum
