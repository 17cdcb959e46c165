"""Reading, validating and writing what users touch.

========================  ==========================================================
module                    what
========================  ==========================================================
:mod:`.scene_file`        scene files (TOML / JSON, schema v1): read and validate
:mod:`.scene_writer`      scene files: write them (degrees, paths relative to the file)
:mod:`.results`           ``result.json`` documents: write them, read their PTZ back
:mod:`.rasters`           heightmap and ROI-mask rasters (``.npy``, greyscale PNG)
:mod:`.names`             safe file names: the one rule for every name that becomes a file name
:mod:`.atomic`            atomic writes (temporary name, then rename), the umask's mode
:mod:`.output_set`        a command's folder of outputs, committed all at once or not at all
:mod:`.images`            images a user gives (panoramas, views): any bit depth to 8-bit RGB
========================  ==========================================================

This layer sits above the geometry (camera, scene, terrain) and below
everything that uses a site; geometry never imports it.
"""

from ptz3d.files.atomic import atomic_path, atomic_write_text
from ptz3d.files.rasters import load_heightmap, load_roi_mask, roi_mask, write_png
from ptz3d.files.results import cameras_from_result, read_result, to_jsonable, write_result
from ptz3d.files.scene_file import SCHEMA_VERSION, read_scene, scene_from_dict
from ptz3d.files.scene_writer import scene_to_dict, write_scene

__all__ = [
    "SCHEMA_VERSION", "atomic_path", "atomic_write_text", "cameras_from_result", "load_heightmap", "load_roi_mask",
    "read_result", "read_scene", "roi_mask", "scene_from_dict", "scene_to_dict", "to_jsonable", "write_png",
    "write_result", "write_scene",
]
