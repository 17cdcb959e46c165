"""What every ``ptz3d`` command shares: loading a scene, its mesh and line of sight, printing, writing images.

Every helper turns a failure a user can fix into a one-line error
(:class:`~ptz3d.errors.SceneError` or :class:`~ptz3d.errors.UsageError`);
:func:`ptz3d.cli.main` prints it and exits with code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
from pathlib import Path
from typing import Sequence

from ptz3d.errors import MeshError, SceneError, UsageError


def load(path: str):
    """The scene of a scene file (:func:`ptz3d.files.scene_file.read_scene`)."""
    from ptz3d.files.scene_file import read_scene

    return read_scene(path)


def load_site(scene, rho_min: float, status: str = "loading the site..."):
    """The scene's :class:`~ptz3d.site.Site`, built once, with a spinner; an unusable mesh is a scene error.

    A site too large for the resource budget is refused before anything large
    is built (:class:`~ptz3d.errors.BudgetError`).
    """
    from rich.console import Console

    from ptz3d.site import Site

    with Console(stderr=True).status(status):
        try:
            return Site.from_scene(scene, rho_min)
        except MeshError as err:
            raise SceneError(scene.source, "scene.mesh", str(err)) from None


def result_cameras(scene, path: str):
    """The scene's cameras with the pan, tilt and zoom of ``--result``; a bad file is a usage error."""
    from ptz3d.files.results import cameras_from_result

    try:
        return cameras_from_result(scene, path)
    except SceneError as err:
        raise UsageError(f"--result: {err}") from None


def scene_tours(scene, path: str):
    """``--tours``: the tours.json at ``path`` read and checked against ``scene`` (:func:`ptz3d.files.tours.read_tours`);
    one that is not a tours file, or is another scene's, is a usage error (one line, exit 2)."""
    from ptz3d.files.tours import read_tours

    try:
        return read_tours(path, scene)
    except SceneError as err:
        raise UsageError(f"--tours: {err}") from None


def box_source(kind: str, site, backend: str = "egl"):
    """The ``--boxes`` source on the site (None for analytic); a detector that is not installed is a usage error."""
    from ptz3d.render.sources import make_box_source

    try:
        return make_box_source(kind, site, backend=backend)
    except ImportError as err:
        raise UsageError(f"--boxes {kind}: {err}") from None


def add_boxes_argument(parser) -> None:
    """``--boxes analytic|render|hog``: where the pedestrian stage reads the pedestrians' boxes."""
    from ptz3d.render.sources import BOX_SOURCES

    parser.add_argument("--boxes", choices=BOX_SOURCES, default="analytic",
                        help="pedestrian boxes the pedestrian stage decides on: projected bodies (analytic, default), "
                             "rendered visible pixels (render) or OpenCV's HOG people detector on the rendered view (hog)")


def print_json(obj) -> None:
    """Print one indented JSON document; numpy values become plain numbers."""
    from ptz3d.files.results import to_jsonable

    print(json.dumps(to_jsonable(obj), indent=2))


# Image formats by suffix (Pillow's names); ALPHA_SUFFIXES keep an alpha channel.
IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".tif": "TIFF", ".tiff": "TIFF", ".webp": "WEBP",
                 ".bmp": "BMP"}
ALPHA_SUFFIXES = (".png", ".tif", ".tiff", ".webp")
# Figure formats by suffix: matplotlib's savefig formats (raster ones through Pillow).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp")


def suffix_problem(path: str, suffixes: Sequence[str]) -> str | None:
    """What is wrong with ``path`` as a file of one of ``suffixes`` (any case); None if nothing."""
    suffix = Path(path).suffix.lower()
    if suffix in suffixes:
        return None
    named = f"suffix {suffix!r}" if suffix else "no suffix"
    return f"{path!r} has {named}; give a file ending in {', '.join(suffixes)}"


def place_problem(path: str, folder: bool) -> str | None:
    """Why ``path`` cannot be written as an output file (or, ``folder``, a folder of outputs); None if it can.

    Checked before any work: the path must not be the other kind, and its
    nearest existing folder must be a folder this process may write in.
    """
    target = Path(path)
    if folder and target.exists() and not target.is_dir():
        return f"{path}: is a file, not a folder; give a folder for the outputs"
    if not folder and target.is_dir():
        return f"{path}: is a folder; give a file name"
    here = target if folder and target.is_dir() else target.parent
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        return f"{path}: {here} is a file, not a folder; give a path whose folders are folders"
    if not os.access(here, os.W_OK | os.X_OK):
        if os.statvfs(here).f_flag & os.ST_RDONLY:
            return f"{path}: cannot write in {here}: it is on a read-only file system; give a folder on a writable disk"
        return f"{path}: cannot write in {here} (permission denied); give a folder you may write in"
    return None


def output_folder(text: str) -> str:
    """An argparse type for ``-o FOLDER``: a folder that can be created or written in (:func:`place_problem`)."""
    problem = place_problem(text, folder=True)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return text


def output_file(suffixes: Sequence[str]):
    """An argparse type for ``-o FILE``: a writable path whose suffix (any case) is one of ``suffixes``.

    Checked when the command line is read, before any work, so an unknown
    format or an unwritable place never costs a solve.
    """
    def check(text: str) -> str:
        problem = suffix_problem(text, suffixes) or place_problem(text, folder=False)
        if problem:
            raise argparse.ArgumentTypeError(problem)
        return text

    check.suffixes = tuple(suffixes)  # what the format accepts, for --help and tests
    return check


def save_image(image, path: Path) -> None:
    """Write an image array atomically, in the format its suffix names (:data:`IMAGE_FORMATS`).

    ``image`` is (H, W, 3) or (H, W, 4) uint8, or (H, W) for a label image.
    JPEG, which has no alpha, gets the RGB channels.
    """
    from PIL import Image

    from ptz3d.files.atomic import atomic_path

    fmt = IMAGE_FORMATS.get(Path(path).suffix.lower(), "PNG")
    im = Image.fromarray(image)
    if fmt in ("JPEG", "BMP") and im.mode == "RGBA":
        im = im.convert("RGB")
    with atomic_path(path) as tmp:
        im.save(tmp, format=fmt, **({"quality": 95} if fmt == "JPEG" else {}))


def console():
    """The rich console of a command's human-readable output (stdout, no highlighting, no wrapping)."""
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


def parse_options(pairs: list[str]) -> dict:
    """``--set key=value`` pairs to a dict; values are TOML literals (numbers, strings, lists, booleans)."""
    import tomllib

    out = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set: {pair!r} is not key=value; write for example --set alpha_g=2")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text  # a bare word, such as --set potential=spm
        out[key.strip()] = tuple(value) if isinstance(value, list) else value
    return out


def finite_float(text: str) -> float:
    """An argparse type: a finite number (no NaN, no infinity)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def positive_float(text: str) -> float:
    """An argparse type: a positive finite number."""
    v = finite_float(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive finite number")
    return v


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number, 0 or more (a weight)."""
    v = finite_float(text)
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; give 0 or more")
    return v


def whole_number(text: str) -> int:
    """An argparse type: a whole number (the base of the bounded ones below)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def non_negative_int(text: str) -> int:
    """An argparse type: a whole number, 0 or more (seeds, counts)."""
    v = whole_number(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; give 0 or more")
    return v


def positive_int(text: str) -> int:
    """An argparse type: a whole number, 1 or more (repeats, workers, frame intervals)."""
    v = whole_number(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is below 1; give 1 or more")
    return v


@contextlib.contextmanager
def progress_bar(description: str, total: int | None = None, unit: str = "iteration"):
    """A transient progress bar on stderr: ``description  ━━━━  iteration k/N  0:00:03``.

    Yields ``update(k, n=None)``: ``k`` steps of ``n`` (``total`` unless
    given) done. Without a total it counts up with no bar. Nothing is left on
    the terminal when the work ends.
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    columns = [SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
               TextColumn(f"{unit} {{task.completed:.0f}}/{{task.total:.0f}}" if total is not None else f"{unit} {{task.completed:.0f}}"),
               TimeElapsedColumn()]
    console = Console(stderr=True)
    # Off a terminal (a log, a pipe) there is nothing to redraw: no bar, and no line left behind.
    with Progress(*columns, console=console, transient=True, disable=not console.is_terminal) as bar:
        task = bar.add_task(description, total=total)

        def update(k: int, n: int | None = None) -> None:
            n = bar.tasks[0].total if n is None else n
            bar.update(task, completed=min(k, n) if n is not None else k, total=n)

        yield update
