"""The box sources a controller can read pedestrians' boxes from, by name: ``--boxes analytic|render|hog``.

* ``analytic``: the body's projected corners (:func:`ptz3d.pedestrians.analytic_boxes`),
  no image rendered; what every controller predicts with.
* ``render``: the visible pixels of each body in the instance pass
  (:class:`ptz3d.render.boxes.RenderBoxSource`): occlusion counted, as a
  perfect detector would see it.
* ``hog``: OpenCV's HOG people detector on the rendered colour view
  (:class:`ptz3d.render.detectors.HOGBoxSource`), wrapped in
  :class:`TalliedDetections` so that a run can report the detector's recall
  and precision over every image it looked at.

A :class:`~ptz3d.control.Problem` given a source reads it in
:meth:`~ptz3d.control.Problem.measured_views`; ``analytic`` gives no source.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, Sequence

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.scene import Pedestrian

if TYPE_CHECKING:
    from ptz3d.pedestrians import BoxSource
    from ptz3d.render.detectors import HOGBoxSource
    from ptz3d.render.views import Backend
    from ptz3d.site import Site

BoxKind = Literal["analytic", "render", "hog"]
BOX_SOURCES: tuple[str, ...] = ("analytic", "render", "hog")


class TalliedDetections:
    """A HOG box source that counts what it found in every image it was asked about.

    ``in_image``: pedestrians whose analytic box lies in an image asked about;
    ``found``: those given a detection (IoU >= the source's ``min_iou``);
    ``detections``: every detection, matched or not. Recall is
    ``found / in_image``, precision ``found / detections``.
    """

    def __init__(self, source: "HOGBoxSource"):
        self.source = source
        self.images = 0
        self.in_image = 0
        self.found = 0
        self.detections = 0

    def __call__(self, cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian],
                 ground_z: float | np.ndarray = 0.0, time: float = 0.0) -> np.ndarray:
        """``(n_cam, n_ped, 4)`` detector boxes at ``time`` seconds, NaN where none matched (see :class:`HOGBoxSource`)."""
        det = self.source.detect(cameras, pedestrians, time=time)
        self.images += len(cameras)
        self.in_image += int(det.in_image.sum())
        self.found += int(det.found.sum())
        self.detections += det.n_detections
        return det.boxes

    def tally(self) -> dict[str, float | None]:
        """The counts, recall and precision for a run's summary (None where nothing was there to count)."""
        return {"images": self.images, "in_image": self.in_image, "found": self.found, "detections": self.detections,
                "recall": self.found / self.in_image if self.in_image else None,
                "precision": self.found / self.detections if self.detections else None}


def make_box_source(kind: BoxKind, site: "Site", backend: "Backend" = "egl") -> "BoxSource | None":
    """The named box source on a site's scene and mesh (None for ``analytic``).

    Raises
    ------
    ValueError
        For a name not in :data:`BOX_SOURCES`.
    ImportError
        For ``hog`` without OpenCV (``pip install 'ptz3d[detect]'``).
    """
    if kind == "analytic":
        return None
    if kind == "render":
        from ptz3d.render.boxes import RenderBoxSource

        return RenderBoxSource(site.scene, site.mesh, backend=backend, grid=site.grid)
    if kind == "hog":
        from ptz3d.render.detectors import HOGBoxSource

        return TalliedDetections(HOGBoxSource(site.scene, site.mesh, backend=backend, grid=site.grid))
    raise ValueError(f"unknown box source {kind!r}; choose one of {', '.join(BOX_SOURCES)}")


def source_tally(source: "BoxSource | None") -> dict[str, float | None] | None:
    """The detector's counts of a source made by :func:`make_box_source` (None for a source that detects nothing)."""
    return source.tally() if isinstance(source, TalliedDetections) else None
