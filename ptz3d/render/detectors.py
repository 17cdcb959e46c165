"""A real detector as a box source: OpenCV's HOG people detector on rendered views.

:class:`HOGBoxSource` renders each camera's colour view, runs the Dalal-Triggs
HOG + linear SVM people detector that ships with OpenCV
(``cv2.HOGDescriptor_getDefaultPeopleDetector``, a 64 x 128 window), and hands
each detection to the pedestrian whose analytic box
(:func:`ptz3d.pedestrians.analytic_boxes`, on the terrain the bodies stand
on) it overlaps most: greedy by IoU, each detection used once, a pedestrian
without a detection of IoU >= ``min_iou`` gets NaN. The boxes returned are the
detector's own.

The detector is trained on photographs of people; the render's pedestrians
are humanoid figures of primitives (:mod:`ptz3d.render.body`), which it finds
in part (tools/hog_recall.py and docs/results/hog/recall.md: recall on the
bundled scenes' unoccluded pedestrians of 128 px and more; tools/hog_bodies.py,
tools/hog_report.py). :func:`detection_report` measures how many;
:func:`camera_detections` is what ``ptz3d render --detect hog`` writes.

OpenCV is an optional dependency (``pip install 'ptz3d[detect]'``), imported
when a detector is made.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, NamedTuple, Sequence

import numpy as np
import trimesh

from ptz3d.camera import PTZCamera
from ptz3d.pedestrians import analytic_boxes
from ptz3d.render.boxes import instance_boxes
from ptz3d.render.views import Backend, View, pedestrian_ground, render_views
from ptz3d.scene import Pedestrian, Scene

if TYPE_CHECKING:
    from ptz3d.grid import GroundGrid

# detectMultiScale settings (OpenCV names), tuned on the bundled scenes' rendered
# humanoids (tools/hog_recall.py, docs/results/hog/recall.md): a 4 px stride and 1.03
# between pyramid levels search densely (the figures fire over a narrower range of
# positions and scales than photographed people); hitThreshold -0.45 accepts weaker
# SVM scores and groupThreshold 1 keeps a person found by few windows, which together
# with the person's box inside the window (HOG_MARGIN) raise recall from 0.30 to 0.786
# (0.864 averaged over scenes) at 0.59 unmatched detections per view on the final
# bodies and scenes (docs/results/hog/recall.md). 16 px of padding lets a window
# overhang the image border.
HOG_PARAMS: dict[str, Any] = {"hitThreshold": -0.45, "winStride": (4, 4), "padding": (16, 16), "scale": 1.03,
                              "groupThreshold": 1}
MIN_IOU = 0.3  # a detection belongs to a pedestrian from this IoU with its analytic box
# The view is resized by this factor before detection (boxes scaled back). 0.75 puts a
# body of 128 px (the smallest the recall goal counts) at the 96 px a person fills in the
# detector's 64 x 128 window, its smallest size, and cuts the time per view by about half;
# give above 1 to find smaller bodies.
HOG_UPSCALE = 0.75
# The person inside a detection window: OpenCV returns the 64 x 128 window, which
# holds about 16 px of margin around the person on every side (Dalal & Triggs 2005),
# so the person's box is the window less these fractions of its width (each side) and
# height (top and bottom): the central 32 x 96 px.
HOG_MARGIN = (0.25, 0.125)


def opencv():
    """OpenCV (``cv2``), or an ImportError whose text says how to install it."""
    try:
        import cv2
    except ImportError as err:
        raise ImportError("the HOG detector needs OpenCV: pip install 'ptz3d[detect]'") from err
    return cv2


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection over union of every box in ``a`` with every box in ``b``: ``(n, m)``.

    ``a`` is ``(n, 4)``, ``b`` is ``(m, 4)``, both ``(u, v, w, h)`` pixels;
    a NaN box has IoU 0 with everything.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    lo_u = np.maximum(a[:, None, 0], b[None, :, 0])
    hi_u = np.minimum(a[:, None, 0] + a[:, None, 2], b[None, :, 0] + b[None, :, 2])
    lo_v = np.maximum(a[:, None, 1], b[None, :, 1])
    hi_v = np.minimum(a[:, None, 1] + a[:, None, 3], b[None, :, 1] + b[None, :, 3])
    inter = np.clip(hi_u - lo_u, 0.0, None) * np.clip(hi_v - lo_v, 0.0, None)
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = inter / union
    return np.nan_to_num(iou, nan=0.0)


def assign_detections(boxes: np.ndarray, detections: np.ndarray, min_iou: float = MIN_IOU) -> np.ndarray:
    """Greedy one-to-one matching of detections to pedestrian boxes by IoU.

    The pair with the highest IoU is matched first, then the next among the
    unmatched, down to ``min_iou``.

    Parameters
    ----------
    boxes : (n, 4) float
        The pedestrians' expected boxes (NaN rows never match).
    detections : (m, 4) float

    Returns
    -------
    (n,) int
        The detection given to each pedestrian, -1 for none.
    """
    iou = box_iou(boxes, detections)
    out = np.full(iou.shape[0], -1, dtype=np.int64)
    if not iou.size:
        return out
    used = np.zeros(iou.shape[1], dtype=bool)
    order = np.argsort(-iou, axis=None, kind="stable")
    for p, d in zip(*np.unravel_index(order, iou.shape)):  # pairs, best first: small n x m
        if iou[p, d] < min_iou:
            break
        if out[p] < 0 and not used[d]:
            out[p], used[d] = d, True
    return out


class Detections(NamedTuple):
    """What the detector found in each camera's view.

    boxes : (n_cam, n_ped, 4) float
        The detection assigned to each pedestrian, NaN where none.
    iou : (n_cam, n_ped) float
        IoU of the assigned detection with the analytic box; where none was
        assigned, the best IoU of any detection (0 when there are none).
    analytic : (n_cam, n_ped, 4) float
        The analytic boxes the detections were matched against.
    detections : list of (k_i, 4) float
        Every detection in camera i, ``(u, v, w, h)`` pixels.
    weights : list of (k_i,) float
        Their SVM scores.
    owner : list of (k_i,) int
        The pedestrian each detection went to, -1 for none.
    views : list of View
        The rendered views (with instance images) the detector ran on.
    """

    boxes: np.ndarray
    iou: np.ndarray
    analytic: np.ndarray
    detections: list[np.ndarray]
    weights: list[np.ndarray]
    owner: list[np.ndarray]
    views: list

    @property
    def in_image(self) -> np.ndarray:
        """(n_cam, n_ped) bool: the analytic box lies (at least partly) in the image."""
        return ~np.isnan(self.analytic[..., 0])

    @property
    def found(self) -> np.ndarray:
        """(n_cam, n_ped) bool: a detection was assigned."""
        return ~np.isnan(self.boxes[..., 0])

    @property
    def n_detections(self) -> int:
        """Every detection in every view, matched or not."""
        return int(sum(len(d) for d in self.detections))


class HOGBoxSource:
    """A :class:`ptz3d.pedestrians.BoxSource` backed by OpenCV's HOG people detector.

    Parameters
    ----------
    scene : Scene
        Ground and buildings to render; the pedestrians come with each call.
    mesh : trimesh.Trimesh or None
        The scene's occluders (:func:`ptz3d.site.scene_mesh`).
    backend : "egl" or "osmesa"
    min_iou : float
        A detection counts for a pedestrian from this IoU with its analytic box.
    grid : GroundGrid, optional
        The scene's grid (a Site's), where the proxies stand; made once here when not given.
    **hog_params
        ``detectMultiScale`` arguments overriding :data:`HOG_PARAMS`; ``upscale``
        overrides :data:`HOG_UPSCALE`.

    Raises
    ------
    ImportError
        Without OpenCV (``pip install 'ptz3d[detect]'``).
    """

    def __init__(self, scene: Scene, mesh: trimesh.Trimesh | None, backend: Backend = "egl",
                 min_iou: float = MIN_IOU, grid: "GroundGrid | None" = None, **hog_params: Any):
        cv2 = opencv()
        self.scene = scene
        self.mesh = mesh
        self.backend = backend
        self.min_iou = float(min_iou)
        self.upscale = float(hog_params.pop("upscale", HOG_UPSCALE))
        self.hog_params = {**HOG_PARAMS, **hog_params}
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
        self._grid = grid
        if grid is None and scene.has_terrain:
            from ptz3d.grid import make_grid

            self._grid = make_grid(scene, mesh)  # once: the terrain the proxies stand on

    def detect_image(self, color: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """HOG detections in one RGB image ``(h, w, 3)`` uint8: boxes ``(k, 4)`` and scores ``(k,)``.

        The image is resized by ``upscale`` (:data:`HOG_UPSCALE`) for the
        search; each box is the person inside the detector's window
        (:data:`HOG_MARGIN`), ``(u, v, w, h)`` pixels of the original image.
        """
        cv2 = opencv()
        image = cv2.cvtColor(np.ascontiguousarray(color), cv2.COLOR_RGB2BGR)
        if self.upscale != 1.0:
            image = cv2.resize(image, None, fx=self.upscale, fy=self.upscale,
                               interpolation=cv2.INTER_LINEAR if self.upscale > 1.0 else cv2.INTER_AREA)
        rects, weights = self._hog.detectMultiScale(image, **self.hog_params)
        boxes = np.asarray(rects, dtype=float).reshape(-1, 4) / self.upscale
        mu, mv = HOG_MARGIN
        boxes = np.column_stack([boxes[:, 0] + mu * boxes[:, 2], boxes[:, 1] + mv * boxes[:, 3],
                                 (1.0 - 2.0 * mu) * boxes[:, 2], (1.0 - 2.0 * mv) * boxes[:, 3]])
        return boxes, np.asarray(weights, dtype=float).reshape(-1)

    def detect(self, cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian] | None = None,
               time: float = 0.0, unoccluded: bool = False, views: Sequence[View] | None = None) -> Detections:
        """Render every camera, detect, and match the detections to the pedestrians (see :class:`Detections`).

        ``time`` poses the walkers (:func:`ptz3d.render.body.gait_phase`);
        ``unoccluded`` also counts each pedestrian's pixels drawn alone
        (:attr:`ptz3d.render.views.View.unoccluded`, for visible fractions).
        ``views``: these cameras' views already rendered (with instances) of
        this scene, searched instead of rendering them again.
        """
        scene = self.scene if pedestrians is None else dataclasses.replace(self.scene, pedestrians=tuple(pedestrians))
        peds = scene.pedestrians
        analytic = analytic_boxes(cameras, peds, pedestrian_ground(scene, self.mesh, grid=self._grid))
        if views is None:
            views = render_views(scene, cameras, self.mesh, backend=self.backend, instances=True, grid=self._grid,
                                 time=time, unoccluded=unoccluded)
        boxes = np.full(analytic.shape, np.nan)
        iou = np.zeros(analytic.shape[:2])
        found, weights, owners = [], [], []
        for i, view in enumerate(views):
            det, w = self.detect_image(view.color)
            pick = assign_detections(analytic[i], det, self.min_iou)
            overlap = box_iou(analytic[i], det)
            hit = pick >= 0
            boxes[i, hit] = det[pick[hit]]
            iou[i] = overlap.max(axis=1, initial=0.0)
            iou[i, hit] = overlap[np.flatnonzero(hit), pick[hit]]
            owner = np.full(len(det), -1, dtype=np.int64)
            owner[pick[hit]] = np.flatnonzero(hit)
            found.append(det)
            weights.append(w)
            owners.append(owner)
        return Detections(boxes, iou, analytic, found, weights, owners, views)

    def __call__(self, cameras: Sequence[PTZCamera], pedestrians: Sequence[Pedestrian],
                 ground_z: float | np.ndarray = 0.0, time: float = 0.0) -> np.ndarray:
        """``(n_cam, n_ped, 4)`` detector boxes at ``time`` seconds, NaN where no detection matched.

        ``ground_z`` is ignored: the bodies stand on the scene's own terrain.
        """
        return self.detect(cameras, pedestrians, time=time).boxes


class DetectionReport(NamedTuple):
    """How the detector did on the rendered proxies, per camera and pedestrian, and in total.

    cameras, pedestrians : tuple of str
        Names, the order of the rows and columns.
    in_image : (n_cam, n_ped) bool
        The analytic box lies (at least partly) in the image.
    visible : (n_cam, n_ped) bool
        At least one pixel of the proxy is rendered (not wholly occluded).
    found : (n_cam, n_ped) bool
        A detection with IoU >= ``min_iou`` was assigned.
    iou : (n_cam, n_ped) float
        See :class:`Detections`.
    n_in_image, n_visible, n_found : int
    recall : float
        ``n_found / n_in_image`` (NaN when nothing is in an image).
    recall_visible : float
        ``n_found / n_visible``.
    n_detections : int
        All detections, ``n_found + n_unmatched``.
    n_unmatched : int
        Detections given to no pedestrian (false positives, or duplicates).
    """

    cameras: tuple[str, ...]
    pedestrians: tuple[str, ...]
    in_image: np.ndarray
    visible: np.ndarray
    found: np.ndarray
    iou: np.ndarray
    n_in_image: int
    n_visible: int
    n_found: int
    recall: float
    recall_visible: float
    n_detections: int
    n_unmatched: int


def detection_report(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None,
                     backend: Backend = "egl", min_iou: float = MIN_IOU, grid: "GroundGrid | None" = None,
                     **hog_params: Any) -> DetectionReport:
    """Run :class:`HOGBoxSource` on the scene's pedestrians and count what it found.

    Parameters
    ----------
    scene : Scene
    cameras : sequence of PTZCamera
    mesh : trimesh.Trimesh or None
        The scene's occluders (:func:`ptz3d.site.scene_mesh`).
    backend, min_iou, grid, **hog_params
        See :class:`HOGBoxSource`.
    """
    source = HOGBoxSource(scene, mesh, backend=backend, min_iou=min_iou, grid=grid, **hog_params)
    det = source.detect(cameras)
    n = len(scene.pedestrians)
    in_image, found = det.in_image, det.found
    visible = np.array([~np.isnan(instance_boxes(v.instances, n)[:, 0]) for v in det.views]).reshape(in_image.shape)
    n_in, n_vis, n_found = int(in_image.sum()), int(visible.sum()), int(found.sum())
    n_det = det.n_detections
    n_unmatched = int(sum(int((o < 0).sum()) for o in det.owner))
    return DetectionReport(
        cameras=tuple(c.name for c in cameras), pedestrians=tuple(p.name for p in scene.pedestrians),
        in_image=in_image, visible=visible, found=found, iou=det.iou,
        n_in_image=n_in, n_visible=n_vis, n_found=n_found,
        recall=n_found / n_in if n_in else float("nan"), recall_visible=n_found / n_vis if n_vis else float("nan"),
        n_detections=n_det, n_unmatched=n_unmatched)


def visible_fractions(view) -> np.ndarray:
    """``(n_ped,)`` float: each pedestrian's visible pixels over its pixels drawn alone, in one view.

    The numerator is its pixels in the instance pass (where it is the nearest
    surface); the denominator its pixels in a pass that draws it and nothing
    else (:attr:`ptz3d.render.views.View.unoccluded`). 1 for a pedestrian
    nothing stands in front of, 0 for one wholly hidden or outside the image.
    ``view`` must come from ``render_views(..., unoccluded=True)``.
    """
    n = len(view.unoccluded)
    seen = np.bincount(view.instances.ravel().astype(np.int64), minlength=n + 1)[1:n + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(view.unoccluded > 0, seen / np.maximum(view.unoccluded, 1), 0.0)


class CameraDetections(NamedTuple):
    """One camera's detections, as ``ptz3d render --detect`` writes them.

    record : dict
        The ``<camera>.detections.json`` document: ``camera``, ``detector``,
        ``detections`` (``box`` ``[x0, y0, x1, y1]`` pixels, ``score``,
        ``pedestrian`` (the matched name or None), ``iou``: with the matched
        pedestrian's analytic box, or the best with any when unmatched) and
        ``pedestrians`` (``name``, ``box``: the analytic box ``[x0, y0, x1, y1]``
        or None outside the image, ``visible_fraction``: see :func:`visible_fractions`).
    image : (height, width, 3) uint8
        The colour view with the detections drawn (:func:`draw_detections`).
    """

    record: dict
    image: np.ndarray


def _xyxy(box: np.ndarray) -> list[float] | None:
    """``[x0, y0, x1, y1]`` of one ``(u, v, w, h)`` box, None for a NaN one."""
    if np.isnan(box).any():
        return None
    u, v, w, h = (float(x) for x in box)
    return [u, v, u + w, v + h]


def camera_detections(scene: Scene, cameras: Sequence[PTZCamera], mesh: trimesh.Trimesh | None,
                      backend: Backend = "egl", min_iou: float = MIN_IOU, grid: "GroundGrid | None" = None,
                      time: float = 0.0, views: Sequence[View] | None = None,
                      **hog_params: Any) -> list[CameraDetections]:
    """Render, detect and match in every camera; one :class:`CameraDetections` per camera.

    Matching is :func:`assign_detections` (greedy by IoU, one to one, from
    ``min_iou``) against the analytic boxes. Parameters as :func:`detection_report`;
    ``time`` poses the walkers. ``views``: the cameras' views already rendered
    with ``unoccluded=True`` (as ``ptz3d render --detect`` does), not rendered again.

    Raises
    ------
    ImportError
        Without OpenCV (``pip install 'ptz3d[detect]'``).
    """
    source = HOGBoxSource(scene, mesh, backend=backend, min_iou=min_iou, grid=grid, **hog_params)
    det = source.detect(cameras, time=time, unoccluded=True, views=views)
    names = [p.name for p in scene.pedestrians]
    out = []
    for i, view in enumerate(det.views):
        boxes, scores, owner = det.detections[i], det.weights[i], det.owner[i]
        overlap = box_iou(boxes, det.analytic[i])            # (k, n_ped)
        rows = []
        for j in range(len(boxes)):
            o = int(owner[j])
            iou = float(overlap[j, o]) if o >= 0 else float(overlap[j].max(initial=0.0))
            rows.append({"box": _xyxy(boxes[j]), "score": float(scores[j]) if j < len(scores) else float("nan"),
                         "pedestrian": names[o] if o >= 0 else None, "iou": iou})
        fraction = visible_fractions(view)
        peds = [{"name": name, "box": _xyxy(det.analytic[i, k]), "visible_fraction": float(fraction[k])}
                for k, name in enumerate(names)]
        record = {"camera": view.camera, "detector": "hog", "detections": rows, "pedestrians": peds}
        image = draw_detections(view.color, boxes, [names[o] if o >= 0 else None for o in owner], det.analytic[i])
        out.append(CameraDetections(record, image))
    return out


# Colours of :func:`draw_detections` (RGB).
MATCHED_COLOUR = (0, 200, 0)
UNMATCHED_COLOUR = (230, 0, 0)
ANALYTIC_COLOUR = (255, 255, 255)


def draw_detections(color: np.ndarray, boxes: np.ndarray, owners: Sequence[str | None],
                    analytic: np.ndarray) -> np.ndarray:
    """The view ``(h, w, 3)`` uint8 with detections and analytic boxes drawn on a copy.

    Detections ``(k, 4)`` ``(u, v, w, h)``: matched ones (``owners[j]`` a
    name) in green, 3 px, labelled with the name; unmatched ones in red, 3 px.
    Analytic boxes ``(n, 4)`` (NaN rows skipped): white, 1 px.
    """
    from PIL import Image, ImageDraw

    im = Image.fromarray(np.ascontiguousarray(color))
    pen = ImageDraw.Draw(im)
    for box in np.asarray(analytic, dtype=float).reshape(-1, 4):
        xyxy = _xyxy(box)
        if xyxy is not None:
            pen.rectangle(xyxy, outline=ANALYTIC_COLOUR, width=1)
    for box, name in zip(np.asarray(boxes, dtype=float).reshape(-1, 4), owners):
        xyxy = _xyxy(box)
        if xyxy is None:
            continue
        pen.rectangle(xyxy, outline=MATCHED_COLOUR if name is not None else UNMATCHED_COLOUR, width=3)
        if name is not None:
            label = name.encode("ascii", "replace").decode("ascii")   # the default bitmap font is Latin only
            pen.text((xyxy[0] + 4, max(xyxy[1] - 12, 0)), label, fill=MATCHED_COLOUR)
    return np.asarray(im)
