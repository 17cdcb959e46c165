"""The one Open3D raycasting scene of a site, and rays cast through it in bounded chunks.

A :class:`~ptz3d.site.Site` builds one ``RaycastingScene`` (Embree) of its
occluders; the heightmap of a mesh scene, the line of sight of the ground
grid, facades and pedestrians all cast through it. Rays are float32 world
metres, as Open3D takes them. No call allocates more than ``chunk`` rays at a
time, however many it is asked for.

This is the one module that imports Open3D (:func:`_open3d`). Open3D's Linux
x86_64 library links ``libusb-1.0.so.0`` (the aarch64 wheels do not); where the
system lacks it, the copy in the ``libusb-package`` wheel is loaded first
(:func:`_preload_libusb`), so ``pip install`` alone is enough.
"""

from __future__ import annotations

import ctypes
import functools
import sys

import numpy as np
import trimesh

from ptz3d import defaults

# The soname Open3D's Linux library is linked against (``readelf -d libOpen3D.so``).
LIBUSB_SONAME = "libusb-1.0.so.0"


@functools.cache
def _preload_libusb() -> str | None:
    """Make ``libusb-1.0.so.0`` loadable for ``import open3d``, once per process.

    Does nothing off Linux, or where the system library loads. Otherwise loads
    the ``libusb-package`` wheel's copy (same soname) with ``RTLD_GLOBAL``, so
    the dynamic loader finds it already in the process when Open3D asks for it.

    Returns
    -------
    str or None
        ``"system"``, the path of the wheel's library, or None where nothing
        was loaded (off Linux, or no usable copy: then ``import open3d`` says so).
    """
    if not sys.platform.startswith("linux"):
        return None
    try:
        ctypes.CDLL(LIBUSB_SONAME)
        return "system"
    except OSError:
        pass
    try:
        import libusb_package
    except ImportError:
        return None  # not installed where Open3D needs no libusb (see pyproject.toml)
    path = libusb_package.get_library_path()  # None where the wheel holds no library
    if path is None:
        return None
    try:
        ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
    except OSError:  # a copy that does not load: then ``import open3d`` says what is missing
        return None
    return str(path)


def _open3d():
    """The ``open3d`` module, imported after :func:`_preload_libusb`.

    Raises
    ------
    ImportError
        Open3D cannot load libusb; the text is one line with the fix.
    """
    _preload_libusb()
    try:
        import open3d
    except ImportError as err:
        if "libusb" not in str(err):
            raise
        raise ImportError(f"open3d needs {LIBUSB_SONAME}, which neither the system nor the libusb-package wheel "
                          f"provides ({err}); run: pip install libusb-package, "
                          "or: sudo apt-get install -y libusb-1.0-0") from None
    return open3d


def raycasting_scene(mesh: trimesh.Trimesh):
    """An Open3D ``RaycastingScene`` (Embree) of a mesh's triangles, float32 world metres."""
    o3d = _open3d()

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    return scene


def cast_rays(raycaster, rays: np.ndarray) -> np.ndarray:
    """(m,) float32 distance to the first hit of each ray, ``inf`` where none: Open3D's ``cast_rays`` itself.

    ``rays``: (m, 6) float32, origin then unit direction, as Open3D takes them.
    """
    return raycaster.cast_rays(_open3d().core.Tensor(rays), nthreads=0)["t_hit"].numpy()


def first_hits(raycaster, origins: np.ndarray, directions: np.ndarray, chunk: int = defaults.RAY_CHUNK) -> np.ndarray:
    """Distance along each ray to its first hit, ``inf`` where it hits nothing.

    Parameters
    ----------
    raycaster : open3d.t.geometry.RaycastingScene
    origins : (m, 3) or (3,) float
        World metres; one origin is shared by every ray.
    directions : (m, 3) float
        Unit vectors (distances are then metres).
    chunk : int
        Most rays cast in one call.

    Returns
    -------
    (m,) float32
    """
    directions = np.asarray(directions)
    origins = np.asarray(origins)
    out = np.empty(len(directions), dtype=np.float32)
    for start in range(0, len(directions), chunk):
        stop = min(start + chunk, len(directions))
        rays = np.empty((stop - start, 6), dtype=np.float32)
        rays[:, :3] = origins if origins.ndim == 1 else origins[start:stop]
        rays[:, 3:] = directions[start:stop]
        out[start:stop] = cast_rays(raycaster, rays)
    return out


def line_of_sight(raycaster, origins: np.ndarray, targets: np.ndarray, eps: float = defaults.LOS_EPS,
                  chunk: int = defaults.RAY_CHUNK) -> np.ndarray:
    """True where the segment origin -> target is not blocked by the mesh.

    A segment is clear when the first hit along the ray lies no nearer than
    ``eps`` metres before the target (so a mesh ground right under a sample
    does not hide it).

    Parameters
    ----------
    raycaster : open3d.t.geometry.RaycastingScene
    origins : (m, 3) or (3,) float
        World metres; one origin may serve every target.
    targets : (m, 3) float
        World metres.

    Returns
    -------
    (m,) bool
    """
    targets = np.asarray(targets, dtype=float)
    out = np.empty(len(targets), dtype=bool)
    origins = np.asarray(origins, dtype=float)
    for start in range(0, len(targets), chunk):
        stop = min(start + chunk, len(targets))
        o = origins if origins.ndim == 1 else origins[start:stop]
        d = targets[start:stop] - o
        dist = np.linalg.norm(d, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = d / dist[:, None]
        out[start:stop] = first_hits(raycaster, o, unit, chunk) >= dist - eps
    return out
