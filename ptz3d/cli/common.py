"""What every ``ptz3d`` command shares: loading a scene, its mesh and line of sight, printing, writing images.

Every helper turns a failure a user can fix into a one-line error
(:class:`~ptz3d.errors.SceneError` or :class:`~ptz3d.errors.UsageError`);
:func:`ptz3d.cli.main` prints it and exits with code 2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ptz3d import __version__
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
            raise SceneError(scene.source, "scene.mesh", f"{err}; give a mesh trimesh reads (glb, gltf, obj, ply, stl, off)") from None


def result_cameras(scene, path: str):
    """The scene's cameras with the pan, tilt and zoom of ``--result``; a bad file is a usage error."""
    from ptz3d.files.results import cameras_from_result

    try:
        return cameras_from_result(scene, path)
    except SceneError as err:
        raise UsageError(f"--result: {err}") from None


def print_json(obj) -> None:
    """Print one indented JSON document; numpy values become plain numbers."""
    from ptz3d.files.results import to_jsonable

    print(json.dumps(to_jsonable(obj), indent=2))


def save_png(image, path: Path) -> None:
    """Write an image array as PNG, atomically."""
    from PIL import Image

    from ptz3d.files.atomic import atomic_path

    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")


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


def versions() -> dict:
    """Versions of ptz3d and the libraries a result depends on."""
    import importlib.metadata as md

    out = {"ptz3d": __version__}
    for name in ("numpy", "scipy", "open3d-cpu", "open3d", "trimesh", "pymoo"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def positive_float(text: str) -> float:
    """An argparse type: a positive finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive finite number")
    return v
