"""Offscreen rendering of what each PTZ camera sees (pyrender).

:func:`render_views` draws every camera's view at its resolution with exactly
the camera model's intrinsics and pose (:mod:`ptz3d.camera`, one source of
truth for the projection), and optionally its depth: metres along the optical
axis, NaN where nothing was hit.

The OpenGL platform is an explicit argument, ``backend="egl"`` by default,
with OSMesa as the fallback; the result says which one ran. pyrender reads the
platform from ``PYOPENGL_PLATFORM`` when it is first imported, so this module
sets it then and imports pyrender lazily.
"""

from ptz3d.render.views import View, render_views

__all__ = ["View", "render_views"]
