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

from ptz3d.camera import PTZCamera
from ptz3d.control import CONTROLLERS, Problem, Result, solve
from ptz3d.coverage import Coverage, covered_samples
from ptz3d.errors import BudgetError, SceneError
from ptz3d.files.scene_file import read_scene, write_scene
from ptz3d.grid import GroundGrid
from ptz3d.metrics import Evaluation, evaluate
from ptz3d.scene import Building, Pedestrian, Scene, Target
from ptz3d.site import Site
from ptz3d.visibility import Visibility

__version__ = "0.1.0"

__all__ = [
    "BudgetError", "Building", "CONTROLLERS", "Coverage", "Evaluation", "GroundGrid", "Pedestrian", "Problem",
    "PTZCamera", "Result", "Scene", "SceneError", "Site", "Target", "Visibility", "covered_samples", "evaluate",
    "read_scene", "solve", "write_scene",
]
