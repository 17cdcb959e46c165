"""ptz3d: point a network of PTZ cameras so it sees what matters.

The public API, in data-flow order:

>>> scene = read_scene("assets/intersection.toml")          # doctest: +SKIP
>>> site = Site.from_scene(scene)                             # mesh, raycaster, grid, ROI: once
>>> problem = Problem(site)                                   # the site and its cameras
>>> result = solve(problem, "pq-vpf", init="current")         # one of CONTROLLERS
>>> evaluation = problem.evaluate(result.cameras)              # the metrics of any configuration

:func:`evaluate` scores the cameras of a scene in one call, and
:func:`covered_samples` is the coverage model itself (DESIGN.md section 3).
"""

import importlib

# The public names and their modules, imported on first use (PEP 562): ``import
# ptz3d.cli`` must not pull in numpy, trimesh and open3d before the command line
# has set its signal handlers (ptz3d.cli.interrupt).
_EXPORTS = {
    "PTZCamera": "ptz3d.camera", "CONTROLLERS": "ptz3d.control", "Problem": "ptz3d.control",
    "Result": "ptz3d.control", "solve": "ptz3d.control", "Coverage": "ptz3d.coverage",
    "covered_samples": "ptz3d.coverage", "BudgetError": "ptz3d.errors", "SceneError": "ptz3d.errors",
    "read_scene": "ptz3d.files.scene_file", "write_scene": "ptz3d.files.scene_writer", "GroundGrid": "ptz3d.grid",
    "Evaluation": "ptz3d.metrics", "evaluate": "ptz3d.metrics", "Building": "ptz3d.scene",
    "Pedestrian": "ptz3d.scene", "Scene": "ptz3d.scene", "Target": "ptz3d.scene", "Site": "ptz3d.site",
    "Visibility": "ptz3d.visibility",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # imported once
        return value
    raise AttributeError(f"module 'ptz3d' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


__version__ = "0.1.0"

__all__ = [
    "BudgetError", "Building", "CONTROLLERS", "Coverage", "Evaluation", "GroundGrid", "Pedestrian", "Problem",
    "PTZCamera", "Result", "Scene", "SceneError", "Site", "Target", "Visibility", "covered_samples", "evaluate",
    "read_scene", "solve", "write_scene",
]
