"""The web page of ``ptz3d serve``: a viser scene and panel over one :class:`~ptz3d.serve.state.ServeState`.

viser serves its own built web client (no network) and pushes every change
to all connected browsers, so two clients see one state. The page shows:

* the scene mesh, and the ground samples coloured as ``map.png`` colours them
  (grey never covered, green once, orange twice or more); targets, and the
  pedestrians, which walk their paths while Play is on;
* with preset tours (``ptz3d serve --tours tours.json``), Play runs them on the
  same clock: each toured camera takes its tour's pose as time goes round the
  cycle (:meth:`ServeState.set_time`), and the panel's coverage and
  requirements follow, as after a slider move. A camera moving between two
  stops keeps the pose of the stop it left, sees nothing (as the tours' cycle
  score counts it), and is drawn grey without a footprint; every stop's
  footprint was computed once, when the tours were loaded;
* the operational requirements' zones (``[[requirements]]`` polygons), each
  filled see-through a little above the ground, draped on the terrain, and
  outlined, blue while its share reaches its ``min_share`` and magenta while
  it does not, and labelled with its name, its level and met (✓) or not (✗) (up to
  :data:`~ptz3d.defaults.MAX_NAMED_ZONES` zones; past that, the panel alone names them);
* the candidate mounts no camera stands on (``[[mounts]]`` with no camera
  within MOUNT_TAKEN of the centre; with a plan's result, its ``unused``
  list) as grey dots, one point cloud however many (``/mounts/unused``);
* each camera as a frustum with its ground footprint (before occlusion),
  outlined and filled see-through, and its name: yellow, the selected one
  red (the 2026 paper's Figure 10). On a site of more than LABELS_MAX
  cameras only the selected one is named;
* a panel: the camera list, pan / tilt / zoom sliders within the camera's
  limits, the metrics of ``ptz3d evaluate`` with each requirement's share
  and the requirement score, the selected camera's view
  (rendered offscreen at a preview size, or cut from its panorama when the
  scene names one) with the pedestrians it sees outlined with their Q_p and
  counted, Reset, Undo and Save;
* Solve: a method, its iterations, a progress bar and Cancel. The solve runs
  in a worker thread from the current pointing, on its own line-of-sight
  cache (the page's stays the page's), so the page stays responsive; at the
  end the cameras take the result, and a slider steps through its history.

A slider move recomputes the moved camera only (:meth:`ServeState.move`) and
redraws its frustum and footprint, the sample colours, and the requirements'
shares and zone colours (kept move by move in the state). Many pages at once
(:mod:`ptz3d.serve.moves`): each client's events are paced as a browser's, the
rest merged while a move is drawn, and the sliders' settled values sent to
every page. Offscreen rendering runs in one worker thread (an OpenGL context
belongs to the thread that made it), for the latest pointing only, once the
sliders rest (VIEW_SETTLE_S) or every VIEW_STALE_S while they move.

Frames: the world is ptz3d's (x east, y north, z up, metres); viser's camera
frustums follow OpenCV's camera frame (x right, y down, z forward), which is
ptz3d's camera frame, so a frustum's orientation is the camera's rotation.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import io
import math
import threading
import time
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
import shapely
from scipy.spatial.transform import Rotation

from ptz3d import defaults
from ptz3d.camera import PTZCamera, footprint_polygon
from ptz3d.grid import GroundGrid
from ptz3d.requirements import RequirementReport
from ptz3d.scene import Mount
from ptz3d.serve.moves import EventThrottle, MoveQueue
from ptz3d.serve.samples import SampleTiles
from ptz3d.serve.state import ServeState

YELLOW = (255, 210, 0)           # a camera's frustum and footprint (Figure 10)
RED = (220, 30, 30)              # the selected camera's
MOVING = (150, 150, 150)         # a camera moving between two stops of its tour (it sees nothing: no footprint)
PREVIEW_WIDTH = 320              # pixels, the width of the camera view in the panel
VIEW_SETTLE_S = 0.25             # the camera view is rendered once the sliders have rested this long,
VIEW_STALE_S = 2.0               # or when it is this old while they keep moving
WALK_STEP = 0.5                  # seconds of walking (and touring) per step of Play (two steps a second: real time)
FRUSTUM_SIZE = 1 / 25            # the drawn depth of a frustum: this fraction of the ROI's larger side, at least 2 m,
FRUSTUM_SPACING = 1 / 4          # and at most this fraction of the median distance from a camera to its nearest neighbour
PEDESTRIAN_ROWS = 40             # rows of the pedestrians' table; a crowd's others are counted
LABELS_MAX = 40                  # with more cameras than this, only the selected one is labelled (a city's names would hide it)
FRUSTUM_LINE = 3.0               # screen pixels, the width of a frustum's and a footprint's lines
FOOTPRINT_OPACITY = 0.3          # a footprint is filled in its camera's colour, see-through to the coverage below
SAMPLE_LIFT = 0.05               # metres above the ground at which samples are drawn (over the mesh's ground)
SAMPLE_SIZE = 0.9                # a sample's square, in grid intervals
ZONE_MET = (0, 170, 255)         # a requirement zone whose share reaches its min_share: sky blue,
ZONE_UNMET = (230, 0, 230)       # and one whose share does not yet: magenta (no sample's, footprint's or target's colour)
ZONE_OPACITY = 0.3               # a zone is filled see-through, so the sample colours show under it
ZONE_LINE = 5.0                  # screen pixels, the width of a zone's outline
ZONE_PIECES = 4096               # at most about this many squares of the grid drape a zone's fill on the terrain
ZONE_LABEL_HEIGHT = 1.0          # metres above a zone's fill of its label
MOUNT_GREY = (150, 150, 150)     # an unused candidate mount (plan.png's grey)
MOUNT_TAKEN = 0.5                # metres: a mount with a camera centre this close to its own is in use, not drawn
MOUNT_SIZE = 0.4                 # an unused mount's dot, this fraction of the frustums' drawn depth (at least 0.75 m)


class _Cancelled(Exception):
    """Raised by the solve's progress callback when Cancel was pressed: it ends the run there."""


def frustum_wxyz(cam: PTZCamera) -> np.ndarray:
    """The camera's orientation as viser wants it: a (w, x, y, z) quaternion of the camera-to-world rotation."""
    x, y, z, w = Rotation.from_matrix(np.asarray(cam.rotation)).as_quat()
    return np.array([w, x, y, z])


def frustum_size(positions, roi_size) -> float:
    """The depth, metres, at which the page draws every frustum (FRUSTUM_SIZE, FRUSTUM_SPACING): big enough to
    see on the whole ROI, small enough that neighbouring cameras' frustums do not cross."""
    size = max(2.0, FRUSTUM_SIZE * float(max(roi_size)))
    xyz = np.asarray(positions, dtype=float).reshape(-1, 3)
    if len(xyz) > 1:
        from scipy.spatial import cKDTree

        nearest = cKDTree(xyz).query(xyz, k=2)[0][:, 1]
        size = min(size, max(2.0, FRUSTUM_SPACING * float(np.median(nearest))))
    return size


def footprint_segments(cam: PTZCamera, ground_z: float, rho_min: float) -> np.ndarray:
    """(k, 2, 3) float: the footprint's outline (before occlusion) as line segments, at ``ground_z``; (0, 2, 3) if empty."""
    poly = footprint_polygon(cam, rho_min, ground_z=ground_z, arc_segments=64)
    if poly.is_empty:
        return np.zeros((0, 2, 3))
    xy = np.asarray(poly.exterior.coords)
    pts = np.column_stack([xy, np.full(len(xy), ground_z + 2 * SAMPLE_LIFT)])
    return np.stack([pts[:-1], pts[1:]], axis=1)


def footprint_fill(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k, 3) vertices and (k - 2, 3) faces: the footprint outlined by ``segments`` as a triangle fan.

    A footprint is the image pyramid's ground quadrilateral cut by the range
    disc: both are convex, so their intersection is, and a fan from its first
    corner triangulates it.
    """
    vertices = segments[:, 0]
    k = len(vertices)
    faces = np.column_stack([np.zeros(max(k - 2, 0), dtype=np.int32), np.arange(1, k - 1), np.arange(2, k)]).astype(np.int32)
    return vertices, faces


def zone_shape(polygon, roi_size) -> shapely.Geometry:
    """A requirement's polygon ((x, y), ... metres) as drawn: clipped to the scene's rectangle, where the grid is."""
    return shapely.intersection(shapely.Polygon(polygon), shapely.box(0.0, 0.0, float(roi_size[0]), float(roi_size[1])))


def zone_lift(grid: GroundGrid) -> float:
    """Metres above the ground of a zone's fill: over the samples' squares, whatever the view.

    A sample is drawn as a square facing the viewer, SAMPLE_SIZE intervals
    wide, its centre SAMPLE_LIFT up, at its centre's depth: seen obliquely it
    stands up to half its size above that, and hides what lies lower just
    behind it. Its outline is one SAMPLE_LIFT higher still.
    """
    return 2 * SAMPLE_LIFT + 0.5 * SAMPLE_SIZE * float(grid.interval)


def zone_step(shape: shapely.Geometry, grid: GroundGrid) -> float:
    """The side, metres, of the squares that drape a zone on the terrain: whole grid cells, at most ZONE_PIECES of them."""
    x0, y0, x1, y1 = shape.bounds
    cells = max(1, math.ceil(math.sqrt((x1 - x0) * (y1 - y0) / ZONE_PIECES) / grid.interval))
    return cells * grid.interval


def zone_fill(shape: shapely.Geometry, grid: GroundGrid) -> tuple[np.ndarray, np.ndarray]:
    """(3t, 3) float vertices and (t, 3) int32 faces: a zone's area as triangles, :func:`zone_lift` over the ground.

    The zone is cut into squares of :func:`zone_step` on the grid's cell
    lattice, each piece triangulated (constrained Delaunay, so a concave zone
    keeps its shape), and every vertex raised to the ground under it
    (:meth:`GroundGrid.ground_height`) plus :func:`zone_lift`: on a terrain the fill
    follows the hills instead of cutting through them. The triangles cover
    exactly the zone's area.
    """
    step = zone_step(shape, grid)
    x0, y0, x1, y1 = shape.bounds
    gx = np.arange(math.floor(x0 / step), math.ceil(x1 / step)) * step
    gy = np.arange(math.floor(y0 / step), math.ceil(y1 / step)) * step
    cx, cy = (a.ravel() for a in np.meshgrid(gx, gy))
    pieces = shapely.intersection(shape, shapely.box(cx, cy, cx + step, cy + step))
    triangles = shapely.get_parts(shapely.constrained_delaunay_triangles(pieces[~shapely.is_empty(pieces)]))
    triangles = triangles[shapely.area(triangles) > 0]
    if not len(triangles):
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32)
    xy = shapely.get_coordinates(shapely.get_exterior_ring(triangles)).reshape(len(triangles), 4, 2)[:, :3].reshape(-1, 2)
    vertices = np.column_stack([xy, grid.ground_height(xy) + zone_lift(grid)])
    return vertices, np.arange(len(vertices), dtype=np.int32).reshape(-1, 3)


def zone_outline(shape: shapely.Geometry, grid: GroundGrid) -> np.ndarray:
    """(k, 2, 3) float: a zone's border as line segments, one SAMPLE_LIFT over its fill, in pieces of :func:`zone_step`."""
    rings = shapely.segmentize(shapely.get_rings(shapely.get_parts(shape)), zone_step(shape, grid))
    segments = []
    for ring in np.atleast_1d(rings):
        xy = shapely.get_coordinates(ring)
        pts = np.column_stack([xy, grid.ground_height(xy) + zone_lift(grid) + SAMPLE_LIFT])
        segments.append(np.stack([pts[:-1], pts[1:]], axis=1))
    return np.concatenate(segments) if segments else np.zeros((0, 2, 3))


class Mounts(NamedTuple):
    """Candidate mounts as the page draws them: ``names`` (n,) str, ``positions`` (n, 3) float, metres, world frame."""

    names: tuple[str, ...]
    positions: np.ndarray


def unused_mounts(mounts: Sequence[Mount], grid: GroundGrid, cameras: Sequence[PTZCamera]) -> Mounts:
    """The scene's ``[[mounts]]`` that no camera stands on: no camera centre within MOUNT_TAKEN of the mount's.

    mounts : ``Scene.mounts``, their centres from :func:`ptz3d.mounts.mount_positions` (metres, world frame).
    cameras : the cameras shown. One k-d tree query of the mounts: a city's 1,500 take milliseconds.
    """
    from scipy.spatial import cKDTree

    from ptz3d.mounts import mount_positions

    positions = mount_positions(mounts, grid).reshape(-1, 3)
    free = np.ones(len(positions), dtype=bool)
    if len(positions) and len(cameras):
        distance, _ = cKDTree(np.array([c.position for c in cameras], dtype=float)).query(positions, k=1)
        free = distance > MOUNT_TAKEN
    return Mounts(tuple(m.name for m, f in zip(mounts, free) if f), positions[free])


def plan_mounts(plan: dict[str, Any]) -> Mounts:
    """A plan's unused candidates (result.json's ``plan.unused``, checked by :func:`ptz3d.files.results.read_plan_section`)."""
    from ptz3d.files.results import read_plan_section

    unused = read_plan_section(plan)["unused"]
    return Mounts(tuple(m["name"] for m in unused), np.array([m["position"] for m in unused], dtype=float).reshape(-1, 3))


def level_text(px_per_m: float, level: str | None) -> str:
    """A requirement's density as the page writes it: its DORI level's name, or the number in px/m."""
    return level or f"{px_per_m:g} px/m"


def zone_label(name: str, px_per_m: float, level: str | None, met: bool) -> str:
    """The label of a zone on the ground: name, level, and met or not (the panel gives the shares: short labels
    of neighbouring zones overlap less)."""
    return f"{name} · {level_text(px_per_m, level)} {'✓' if met else '✗'}"


def requirements_markdown(report: RequirementReport) -> list[str]:
    """The panel's lines of the requirements: the requirement score, and each requirement's level, share, min share, met.

    Without ``[[requirements]]``, the one line of the score of the implicit
    requirement (what ``ptz3d evaluate`` calls it); its share is the
    rho-weighted coverage, which the lines above already give.
    """
    if report.implicit:
        return [f"**requirement score** {report.score:.4f} (implicit: detect over the ROI, weighted as rho)  "]
    lines = [f"**requirement score** {report.score:.4f} ({sum(report.met)} of {len(report.met)} met)", "",
             "| requirement | level | share | min | met |", "|---|---|---|---|---|"]
    for r, share, met in zip(report.requirements, report.shares, report.met):
        lines.append(f"| {r.name} | {level_text(r.px_per_m, r.level)} | {100 * share:.2f} % | {100 * r.min_share:g} % "
                     f"| {'✓' if met else '✗'} |")
    return lines


def outline_pedestrians(image: np.ndarray, boxes: np.ndarray, quality: np.ndarray) -> np.ndarray:
    """A copy of ``image`` with each seen pedestrian's box (x, y, w, h pixels) outlined and labelled with its Q_p.

    A pedestrian is drawn when its quality is above 0 (the coverage model sees
    its feet and the box is in the image): green above
    :data:`~ptz3d.defaults.EPS_P` (well seen), amber at or below.
    """
    from PIL import Image, ImageDraw

    out = Image.fromarray(image).convert("RGB")
    draw = ImageDraw.Draw(out)
    for (x, y, w, h), q in zip(boxes, quality):
        if not q > 0:
            continue
        colour = (40, 200, 60) if q > defaults.EPS_P else (255, 170, 0)
        draw.rectangle([x, y, x + w, y + h], outline=colour, width=2)
        draw.text((x + 2, max(0.0, y - 11)), f"Q_p {q:.2f}", fill=colour)
    return np.asarray(out)


def metrics_markdown(state: ServeState, report: RequirementReport | None = None) -> str:
    """The metrics panel: what ``ptz3d evaluate`` prints, as Markdown.

    ``report``: the state's :meth:`~ServeState.requirement_report`, when the caller has it already.
    """
    ev = state.evaluation()
    report = state.requirement_report() if report is None else report
    lines = [f"**coverage** {100 * ev.coverage:.2f} %  ", f"**overlap** {100 * ev.overlap:.2f} %  ", f"**rho** {ev.rho:.4f}  "]
    if ev.targets:
        lines.append(f"**targets** {ev.target_successes}/{ev.targets} found  ")
    if ev.pedestrians:
        lines.append(f"**pedestrians** {100 * ev.pedestrian_coverage:.1f} % of {ev.pedestrians} covered  ")
    lines += requirements_markdown(report)
    lines.append("")
    lines.append("| camera | pan | tilt | zoom | covered |")
    lines.append("|---|---|---|---|---|")
    for c in ev.cameras:
        name = f"{c['name']} (moving)" if c["name"] in state.moving else c["name"]   # on its tour, between two stops
        lines.append(f"| {name} | {c['pan']:.1f} | {c['tilt']:.1f} | {c['zoom']:.2f} | {c['covered']} |")
    if ev.pedestrians:
        details = state.pedestrian_details()
        lines += ["", "| pedestrian | camera | Q_pr | Q_pv | Q_p |", "|---|---|---|---|---|"]
        for p in details[:PEDESTRIAN_ROWS]:
            lines.append(f"| {p['name']} | {p['camera'] or '-'} | {p['q_pr']:.3f} | {p['q_pv']:.3f} | {p['q_p']:.3f} |")
        if len(details) > PEDESTRIAN_ROWS:
            lines.append(f"| ... {len(details) - PEDESTRIAN_ROWS} more | | | | |")
    return "\n".join(lines)


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on ``host`` that nothing listens on now (the system's pick), for a page that needs any port."""
    import socket

    with socket.socket() as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


class ServeApp:
    """The viser server and page of one state; :meth:`close` stops it."""

    def __init__(self, state: ServeState, out: Path, host: str = "127.0.0.1", port: int = 8080, views: bool = True,
                 plan: dict[str, Any] | None = None):
        """``views=False`` leaves the camera view out (``ptz3d bench --serve`` times it on its own).

        ``plan``, a ``ptz3d plan`` result's ``plan`` section (the ``--result``'s): the grey mounts are its
        ``unused`` list; without one, the scene's mounts that no camera stands on (:func:`unused_mounts`).
        A section that is not a plan's raises ValueError naming the field.
        """
        import viser

        self.state = state
        self.views = views
        grid = state.site.grid
        self.unused = plan_mounts(plan) if plan is not None else unused_mounts(state.site.scene.mounts, grid, state.cameras)
        self.out = Path(out)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: ptz3d serve prints its own line with the URL
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.throttle = self._throttle_events()
        self._renderer = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="ptz3d-render")
        self._render_slot = threading.Lock()
        self._render_next: PTZCamera | None = None   # the view to render next (the latest asked for)
        self._last_render = -math.inf                 # perf_counter when the last view began
        self._last_move = -math.inf                   # and when the last slider move was drawn
        self._syncing = False                         # the sliders are being set to the selected camera
        self._draw_lock = threading.RLock()
        self._frustums: dict[str, object] = {}
        self._panoramas: dict[str, np.ndarray] = {}  # read once each (the render thread alone uses them)
        self._footprints: dict[str, object] = {}
        self._ground_z = {c.name: float(grid.ground_height(np.array([c.position[:2]]))[0]) for c in state.cameras}
        self._draw_scene()
        self._build_panel()
        self.redraw()

    def _throttle_events(self) -> EventThrottle | None:
        """Put :class:`EventThrottle` in front of viser's handler of GUI events (None where this viser has none).

        viser has no public hook before its handler; its websocket interface's
        handler registry is the one place a client's events can be paced.
        """
        from viser._messages import GuiUpdateMessage

        gui = self.server.gui
        interface, handler = getattr(gui, "_websock_interface", None), getattr(gui, "_handle_gui_updates", None)
        if interface is None or handler is None:
            return None
        throttle = EventThrottle(handler)
        interface.unregister_handler(GuiUpdateMessage, handler)
        interface.register_handler(GuiUpdateMessage, throttle.handle)
        self.server.on_client_disconnect(lambda client: throttle.forget(client.client_id))
        return throttle

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}/"

    def close(self) -> None:
        self._closing.set()
        self.moves.close()
        self._renderer.shutdown(wait=True)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's "Server stopped"
            self.server.stop()

    # ------------------------------------------------------------------
    # the 3D scene
    # ------------------------------------------------------------------

    def _draw_scene(self) -> None:
        scene, site = self.server.scene, self.state.site
        scene.set_up_direction("+z")
        # A first view from the south-west and high above the ROI (60 degrees down), so that streets between buildings show.
        sx, sy = site.scene.size
        centre = np.array([sx / 2, sy / 2, 0.0])
        span = float(max(sx, sy))
        view = self.server.initial_camera
        view.look_at = tuple(centre)
        view.position = tuple(centre + np.array([-0.35 * span, -0.5 * span, 1.05 * span]))
        view.up = (0.0, 0.0, 1.0)
        view.far = 10.0 * span
        if site.mesh is not None:  # coloured as the camera views are (an uncoloured mesh in the class colours)
            from ptz3d.render.views import building_faces, shown_mesh

            scene.add_mesh_trimesh("/site/mesh", shown_mesh(site.mesh, building_faces(site.scene, site.mesh, site.grid)))
        grid = site.grid
        self._tiles = SampleTiles(grid)
        self._samples = [None] * len(self._tiles)
        self._show_coverage()
        for t_i, t in enumerate(site.scene.targets):
            ring = np.linspace(0.0, 2.0 * np.pi, 49)
            z = float(grid.ground_height(np.array([t.position]))[0]) + 3 * SAMPLE_LIFT
            pts = np.column_stack([t.position[0] + t.radius * np.cos(ring), t.position[1] + t.radius * np.sin(ring), np.full(49, z)])
            scene.add_line_segments(f"/site/targets/{t_i}", np.stack([pts[:-1], pts[1:]], axis=1), colors=(200, 30, 30),
                                    thickness=2.0, thickness_units="screen")
        self._draw_zones()
        self._pedestrians = {}
        for p in site.scene.pedestrians:
            self._pedestrians[p.name] = scene.add_box(f"/site/pedestrians/{p.name}", dimensions=(p.width, p.width, p.height),
                                                      color=(40, 90, 200), position=self._body_centre(p))
        self._labels: dict[str, object] = {}
        self._frustum_size = frustum_size([c.position for c in self.state.cameras], site.scene.size)
        self._mounts = None
        if len(self.unused.names):  # one cloud: a city's 1,500 candidates are one node, not 1,500
            self._mounts = scene.add_point_cloud(
                "/mounts/unused", self.unused.positions, MOUNT_GREY, point_size=max(0.75, MOUNT_SIZE * self._frustum_size),
                point_shape="circle", precision="float32")

    def _draw_zones(self) -> None:
        """Draw each polygon requirement's zone: a see-through fill over the ground, its outline and its label.

        A requirement of the pedestrians or of the whole ROI has no zone of
        its own to draw; the panel lists it. :meth:`_show_zones` colours them.
        """
        scene, site = self.server.scene, self.state.site
        self._zones: dict[int, tuple] = {}
        self._zones_shown: dict[int, tuple[bool, str]] = {}
        requirements = self.state.requirement_report().requirements
        labelled = sum(1 for req in requirements if req.polygon) <= defaults.MAX_NAMED_ZONES
        for r, req in enumerate(requirements):
            if not req.polygon:
                continue
            shape = zone_shape(req.polygon, site.scene.size)
            vertices, faces = zone_fill(shape, site.grid)
            segments = zone_outline(shape, site.grid)
            spot = np.asarray(shapely.get_coordinates(shapely.point_on_surface(shape))[0])
            z = float(site.grid.ground_height(spot[None, :])[0]) + zone_lift(site.grid) + ZONE_LABEL_HEIGHT
            self._zones[r] = (
                scene.add_mesh_simple(f"/site/requirements/{r}/fill", vertices, faces, color=ZONE_UNMET, opacity=ZONE_OPACITY,
                                      side="double", cast_shadow=False, receive_shadow=False),
                scene.add_line_segments(f"/site/requirements/{r}/outline", segments, colors=ZONE_UNMET, thickness=ZONE_LINE,
                                        thickness_units="screen"),
                scene.add_label(f"/site/requirements/{r}/label", req.name, position=(float(spot[0]), float(spot[1]), z),
                                anchor="bottom-center", visible=labelled))  # above its spot: a small zone stays in sight

    def _show_zones(self, report: RequirementReport) -> None:
        """Colour each zone by met or not, and say so on its label; a zone whose look did not change is not resent."""
        for r, (fill, outline, label) in self._zones.items():
            req, met = report.requirements[r], report.met[r]
            look = (met, zone_label(req.name, req.px_per_m, req.level, met))
            if self._zones_shown.get(r) == look:
                continue
            colour = ZONE_MET if met else ZONE_UNMET
            fill.color = colour
            outline.colors = np.broadcast_to(np.array(colour, dtype=np.uint8), outline.colors.shape).copy()
            label.text = look[1]
            self._zones_shown[r] = look

    def zone_colours(self) -> dict[str, tuple[int, int, int]]:
        """The colour each zone has on the page, by requirement name (its fill's; its outline's is the same)."""
        names = [r.name for r in self.state.requirement_report().requirements]
        return {names[r]: tuple(int(v) for v in np.ravel(fill.color)[:3]) for r, (fill, _, _) in self._zones.items()}

    def _body_centre(self, p) -> tuple[float, float, float]:
        z = float(self.state.site.grid.ground_height(np.array([p.position]))[0])
        return (float(p.position[0]), float(p.position[1]), z + p.height / 2)

    def walk(self, dt: float) -> None:
        """Run the clock ``dt`` seconds on: the pedestrians' bodies move, the toured cameras take their tours' poses
        (those that changed are redrawn, with the samples, metrics and zones), and the camera view shows it."""
        changed = self.state.set_time(self.state.time + dt)
        for p in self.state.pedestrians_now():
            self._pedestrians[p.name].position = self._body_centre(p)
        self._clock.content = self.clock_text()
        if changed:
            self.redraw(list(changed))
        else:
            self._render_view()

    def clock_text(self) -> str:
        """The clock under Play: the time, and with tours where each toured camera is in its cycle."""
        state = self.state
        if not state.tours:
            return f"t = {state.time:.1f} s"
        places = state.tour_places()
        where = ", ".join(f"{p.name} " + ("moving" if p.stop is None else f"stop {p.stop + 1}/{p.stops}")
                          for p in places[:LABELS_MAX])
        more = f" and {len(places) - LABELS_MAX} more" if len(places) > LABELS_MAX else ""
        return f"t = {state.time:.1f} s, {state.time % state.cycle:.1f} s into the {state.cycle:g} s cycle  \n{where}{more}"

    def _play(self, playing: threading.Event) -> None:
        """The play thread: two steps of WALK_STEP seconds a second while Play is on."""
        while not self._closing.is_set():
            if playing.wait(timeout=0.5) and not self._closing.wait(WALK_STEP):
                self.walk(WALK_STEP)

    def _draw_camera(self, cam: PTZCamera) -> None:
        """(Re)draw one camera's frustum and footprint, in red when it is selected; grey, without a footprint, while it
        moves on its tour."""
        moving = cam.name in self.state.moving
        colour = MOVING if moving else RED if cam.name == self.state.selected else YELLOW
        scene = self.server.scene
        hfov, vfov = cam.fov
        frustum = scene.add_camera_frustum(
            f"/cameras/{cam.name}/frustum", fov=vfov, aspect=cam.resolution[0] / cam.resolution[1],
            scale=self._frustum_size, thickness=FRUSTUM_LINE, thickness_units="screen",
            color=colour, wxyz=frustum_wxyz(cam), position=tuple(cam.position))
        frustum.on_click(lambda event, name=cam.name: self.select(name))
        if len(self.state.cameras) <= LABELS_MAX or cam.name == self.state.selected:
            self._labels[cam.name] = scene.add_label(f"/cameras/{cam.name}/label", cam.name,
                                                     position=tuple(np.asarray(cam.position) + (0.0, 0.0, 1.0)))
        elif cam.name in self._labels:
            self._labels.pop(cam.name).remove()
        self._frustums[cam.name] = frustum
        segs = np.zeros((0, 2, 3)) if moving else footprint_segments(cam, self._ground_z[cam.name], self.state.site.rho_min)
        if len(segs):
            vertices, faces = footprint_fill(segs)
            self._footprints[cam.name] = (
                scene.add_line_segments(f"/cameras/{cam.name}/footprint", segs, colors=colour, thickness=FRUSTUM_LINE, thickness_units="screen"),
                scene.add_mesh_simple(f"/cameras/{cam.name}/footprint_fill", vertices, faces, color=colour, opacity=FOOTPRINT_OPACITY,
                                      side="double", cast_shadow=False, receive_shadow=False))
        elif cam.name in self._footprints:
            for handle in self._footprints.pop(cam.name):
                handle.remove()

    def _show_coverage(self) -> None:
        """Send the colours of the sample tiles whose coverage changed since the last call (all, the first time)."""
        tiles, size = self._tiles, float(self.state.site.grid.interval) * SAMPLE_SIZE
        for t in tiles.changed(self.state.coverage().counts):
            if self._samples[t] is None:
                self._samples[t] = self.server.scene.add_point_cloud(
                    f"/site/samples/{t}", tiles.local[t], tiles.colours(t), point_size=size, point_shape="square",
                    position=tuple(tiles.corners[t] + (0.0, 0.0, SAMPLE_LIFT)))
            else:
                self._samples[t].colors = tiles.colours(t)

    def shown_colours(self) -> np.ndarray:
        """(N, 3) uint8: the colour each sample has on the page, in the grid's sample order."""
        out = np.zeros((self.state.site.grid.n_samples, 3), dtype=np.uint8)
        for members, cloud in zip(self._tiles.members, self._samples):
            out[members] = cloud.colors
        return out

    def redraw(self, names: list[str] | None = None) -> None:
        """Redraw the sample colours, the named cameras (default all), the metrics and the view."""
        with self._draw_lock:
            self._show_coverage()
            for cam in self.state.cameras:
                if names is None or cam.name in names:
                    self._draw_camera(cam)
            report = self.state.requirement_report()
            self._metrics.content = metrics_markdown(self.state, report)
            self._show_zones(report)
            self._show_selected()
        self._render_view()

    # ------------------------------------------------------------------
    # the panel
    # ------------------------------------------------------------------

    def _build_panel(self) -> None:
        gui = self.server.gui
        names = list(self.state.names)
        self._camera = gui.add_dropdown("Camera", options=names or ["(none)"], initial_value=self.state.selected or "(none)")
        self._pan = gui.add_slider("Pan (deg)", min=0.0, max=360.0, step=0.5, initial_value=0.0)
        self._tilt = gui.add_slider("Tilt (deg)", min=-90.0, max=90.0, step=0.5, initial_value=0.0)
        self._zoom = gui.add_slider("Zoom", min=1.0, max=20.0, step=0.1, initial_value=1.0)
        self._metrics = gui.add_markdown("")
        self._view = gui.add_image(np.zeros((PREVIEW_WIDTH * 3 // 4, PREVIEW_WIDTH, 3), dtype=np.uint8), label="Camera view")
        self._from_panorama = gui.add_checkbox("View from the panorama", initial_value=False,
                                               disabled=not any(c.panorama for c in self.state.cameras),
                                               hint="cut the view from the camera's panorama (scene key panorama) instead of rendering it")
        self._in_view = gui.add_markdown("")
        self._from_panorama.on_update(lambda _: self._render_view())
        walking = any(p.path and p.speed > 0 for p in self.state.site.scene.pedestrians)
        touring = bool(self.state.tours)
        self._playing = threading.Event()
        what = " and ".join([w for w, on in (("run the tours", touring), ("walk the pedestrians", walking)) if on])
        play = gui.add_checkbox(f"Play ({what or 'walk the pedestrians'})", initial_value=False,
                                disabled=not (walking or touring),
                                hint="the clock runs in real time: the pedestrians walk their paths, each toured camera "
                                     "takes its tour's pose (grey while it moves between two stops)")
        self._clock = gui.add_markdown(self.clock_text() if walking or touring else "")
        play.on_update(lambda _: self._playing.set() if play.value else self._playing.clear())
        self._closing = threading.Event()
        threading.Thread(target=self._play, args=(self._playing,), name="ptz3d-play", daemon=True).start()
        reset, undo, save = gui.add_button("Reset"), gui.add_button("Undo"), gui.add_button("Save")
        self._status = gui.add_markdown("")
        from ptz3d.control import CONTROLLERS, DEFAULT_METHOD

        with gui.add_folder("Solve"):
            self._method = gui.add_dropdown("Method", options=list(CONTROLLERS), initial_value=DEFAULT_METHOD)
            self._iterations = gui.add_number("Iterations", initial_value=50, min=1, max=10_000, step=1)
            solve, cancel = gui.add_button("Solve"), gui.add_button("Cancel")
            self._progress = gui.add_progress_bar(0.0)
            self._history = gui.add_slider("History step", min=0, max=1, step=1, initial_value=0, disabled=True)
        solve.on_click(lambda _: self.start_solve(self._method.value, int(self._iterations.value)))
        cancel.on_click(lambda _: self.cancel_solve())
        self._history.on_update(lambda _: self.step_history(int(self._history.value)))

        self._camera.on_update(lambda _: self.select(self._camera.value))
        # A slider's events are merged while a move is being drawn (MoveQueue): a flood costs one move at a time.
        self.moves = MoveQueue(self._apply_move, on_idle=self._resend_sliders)
        for key, slider in (("pan", self._pan), ("tilt", self._tilt), ("zoom", self._zoom)):
            slider.on_update(lambda _, key=key, slider=slider: None if self._syncing else
                             self.moves.submit(**{key: float(slider.value)}))
        reset.on_click(lambda _: self._whole(self.state.reset))
        undo.on_click(lambda _: self._whole(self.state.undo))
        save.on_click(lambda _: self.save())

    def _show_selected(self) -> None:
        """Set the sliders' limits and values to the selected camera (their updates then change nothing)."""
        if self.state.selected is None:
            return
        cam = self.state.camera(self.state.selected)
        lim = self.state.limits(cam.name)
        self._syncing = True
        try:
            self._tilt.min, self._tilt.max = lim["tilt"]
            self._zoom.min, self._zoom.max = lim["zoom"]
            self._pan.value = round(math.degrees(cam.pan) % 360.0, 3)
            self._tilt.value = round(math.degrees(cam.tilt), 3)
            self._zoom.value = round(float(cam.zoom), 3)
            if self._camera.value != cam.name:
                self._camera.value = cam.name
        finally:
            self._syncing = False

    # ------------------------------------------------------------------
    # actions (the panel's handlers; also what the tests call)
    # ------------------------------------------------------------------

    def select(self, name: str) -> None:
        before = self.state.selected
        self.state.select(name)
        self.redraw([n for n in (before, name) if n is not None])

    def move(self, pan: float | None = None, tilt: float | None = None, zoom: float | None = None) -> None:
        if self._syncing or self.state.selected is None:
            return
        before = self.state.camera(self.state.selected)
        if self.state.move(self.state.selected, pan=pan, tilt=tilt, zoom=zoom) != before:
            self.redraw([self.state.selected])

    def _resend_sliders(self) -> None:
        """Send the sliders' values to every page once the moves have settled.

        viser sends a slider's value only when it changes, and never back to
        the client that sent it: when two clients move one slider at once,
        the first one's value, relayed, reaches the second after its own
        went out, and the second would show it for good. The server's value
        is the one its camera took.
        """
        for slider in (self._pan, self._tilt, self._zoom):
            slider._queue_update("value", slider.value)   # viser's own update message, unconditionally

    def _apply_move(self, values: dict) -> None:
        """The sliders' merged move (:class:`MoveQueue`'s worker); a value the state refuses is said on the page."""
        from ptz3d.errors import UsageError

        try:
            self.move(**values)
            self._last_move = time.perf_counter()
        except UsageError as err:                # a client that sent a slider value no browser would (NaN)
            self._status.content = f"move refused: {err}"

    # ------------------------------------------------------------------
    # solving, in a worker thread
    # ------------------------------------------------------------------

    def start_solve(self, method: str, iterations: int) -> threading.Thread | None:
        """Solve from the current pointing in a worker thread; None when a solve is already running."""
        with self._draw_lock:
            if getattr(self, "_solving", None) is not None and self._solving.is_alive():
                return None
            self._cancel = threading.Event()
            self._solving = threading.Thread(target=self._solve, args=(method, iterations, self._cancel),
                                             name="ptz3d-solve", daemon=True)
            self._solving.start()
            return self._solving

    def cancel_solve(self) -> None:
        if getattr(self, "_cancel", None) is not None:
            self._cancel.set()

    def _solve(self, method: str, iterations: int, cancel: threading.Event) -> None:
        from ptz3d.control import Problem, options_for, solve
        from ptz3d.visibility import Visibility

        site = self.state.site
        # Its own line-of-sight cache: the page's moves use theirs meanwhile (the raycaster is shared; it only reads).
        solo = dataclasses.replace(site, visibility=Visibility(site.grid, site.raycaster, site.rho_min))
        problem = Problem(solo, self.state.cameras)
        options = {"iterations": iterations}
        if "init" in {f.name for f in dataclasses.fields(options_for(method))}:
            options["init"] = "current"  # from the pointing on the page, not the papers' random start
        poses = [self.state.cameras]

        def progress(k: int, cameras: tuple) -> None:
            if cancel.is_set():
                raise _Cancelled
            poses.append(cameras)
            self._progress.value = min(100.0, 100.0 * k / max(1, iterations))

        self._status.content = f"solving with {method}..."
        try:
            result = solve(problem, method, progress=progress, **options)
        except _Cancelled:
            self._status.content = f"{method} cancelled; the cameras are as they were"
            self._progress.value = 0.0
            return
        except Exception as err:  # a controller that cannot run on this scene: say so on the page
            self._status.content = f"{method} failed: {type(err).__name__}: {err}"
            return
        poses.append(tuple(result.cameras))
        self._poses = poses
        self.state.apply(result.cameras)
        self._progress.value = 100.0
        self._history.max = len(poses) - 1
        self._history.value = len(poses) - 1
        self._history.disabled = False
        ev, report = result.evaluation, self.state.requirement_report()
        score = "" if report.implicit else f", requirement score {report.score:.4f} ({sum(report.met)} of {len(report.met)} met)"
        self._status.content = (f"{method}: coverage {100 * ev.coverage:.2f} %, overlap {100 * ev.overlap:.2f} %{score} "
                                f"in {result.time_s:.2f} s ({result.iterations} iterations)")
        self.redraw()

    def step_history(self, k: int) -> None:
        """Show step ``k`` of the last solve's history (0 its start, the last its result)."""
        poses = getattr(self, "_poses", None)
        if not poses or not 0 <= k < len(poses) or poses[k] == self.state.cameras:
            return
        self.state.apply(poses[k], remember=False)
        self.redraw()

    def _whole(self, action) -> None:
        action()
        self.redraw()

    def save(self) -> tuple[Path, Path]:
        paths = self.state.save(self.out)
        self._status.content = f"saved {paths[0]} and {paths[1].name}"
        return paths

    def _render_view(self) -> None:
        """Render the selected camera's view at the preview size, in the render thread, and show it."""
        if self.state.selected is None or not self.views:
            return
        cam = self.state.camera(self.state.selected)
        w = PREVIEW_WIDTH
        small = dataclasses.replace(cam, resolution=(w, max(1, round(w * cam.resolution[1] / cam.resolution[0]))))
        # The latest pointing only: views asked for while one renders are replaced, not queued behind it.
        with self._render_slot:
            queued, self._render_next = self._render_next is not None, small
        if not queued:
            self._renderer.submit(self._render_latest)

    def _render_latest(self) -> None:
        # A view costs tens of moves: it waits until the sliders rest (VIEW_SETTLE_S without a move), or at
        # most VIEW_STALE_S while they keep moving, so that a crowd of pages dragging sliders is not slowed.
        while not self._closing.is_set():
            now = time.perf_counter()
            if now - self._last_move >= VIEW_SETTLE_S or now - self._last_render >= VIEW_STALE_S:
                break
            time.sleep(VIEW_SETTLE_S / 5)
        with self._render_slot:
            cam, self._render_next = self._render_next, None
        if cam is not None:
            self._last_render = time.perf_counter()
            self._render_and_show(cam)

    def _render_and_show(self, cam: PTZCamera) -> None:
        site = self.state.site
        try:
            image = self.view_image(cam, from_panorama=bool(self._from_panorama.value) and cam.panorama is not None)
        except Exception as err:  # no GL here, or an unreadable panorama: the page says so instead of a view
            self._status.content = f"no camera view: {err}"
            return
        boxes, quality = self.state.pedestrians_in_view(cam.name)  # in the camera's own pixels, not the preview's
        image = outline_pedestrians(image, boxes * (image.shape[1] / self.state.camera(cam.name).resolution[0]), quality)
        if self.state.selected == cam.name:
            self._view.image = image
            n = int(np.count_nonzero(quality > 0))
            self._in_view.content = f"**pedestrians in view** {n} of {len(site.scene.pedestrians)}" if site.scene.pedestrians else ""

    def view_image(self, cam: PTZCamera, from_panorama: bool = False) -> np.ndarray:
        """(h, w, 3) uint8: the camera's view at ``cam``'s resolution (the preview's), rendered or cut from its panorama.

        A render must run in the render thread (``self._renderer``): its
        OpenGL context belongs to the thread that made it.
        """
        site = self.state.site
        if from_panorama:
            from ptz3d.files.images import read_panorama
            from ptz3d.render.panorama import extract_view, pinhole_of

            if cam.panorama not in self._panoramas:
                self._panoramas[cam.panorama] = read_panorama(cam.panorama)
            return extract_view(self._panoramas[cam.panorama], pinhole_of(cam), yaw_offset=cam.pano_yaw_offset)
        from ptz3d.render import render_views

        return render_views(site.scene, [cam], site.mesh, grid=site.grid)[0].color
