"""ptz3d: point a network of PTZ cameras so it sees what matters.

The public API, in data-flow order: read a scene (:func:`read_scene`), sample
its ground (:func:`make_grid`), cache line of sight (:class:`Visibility`),
decide coverage (:func:`covered_samples`) and score it (:func:`evaluate`).
"""

from ptz3d.camera import PTZCamera
from ptz3d.coverage import Coverage, covered_samples
from ptz3d.grid import GroundGrid, make_grid
from ptz3d.errors import SceneError
from ptz3d.files.scene_file import read_scene, write_scene
from ptz3d.scene import Building, Pedestrian, Scene, Target
from ptz3d.visibility import Visibility

__version__ = "0.1.0"

__all__ = [
    "Building", "Coverage", "GroundGrid", "Pedestrian", "PTZCamera", "Scene", "SceneError", "Target",
    "Visibility", "covered_samples", "make_grid", "read_scene", "write_scene",
]
