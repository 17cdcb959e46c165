"""``csdvsn``: face-seeking PTZ control for pedestrians (Ding et al. 2012), a 2026 baseline.

The source
----------
The 2026 paper compares against "the collaborative sensing in a distributed
PTZ camera network (CSDVSN) [24]" (C. Ding, B. Song, A. Morye, J. A. Farrell,
A. K. Roy-Chowdhury, "Collaborative Sensing in a Distributed PTZ Camera
Network", IEEE TIP 21(7) 3282-3295, 2012) and describes it in section 4,
*Baselines*, only: "The CSDVSN method requires cameras to observe the faces of
pedestrians. If the current camera cannot observe faces, it will update the
orientation of all cameras and then select a new camera that can monitor the
face of the pedestrian." Section 4.2 adds that it "often failed to maintain
target visibility within a limited number of iterations. As a result, both
coverage and observation quality of pedestrian targets deteriorated."

The interpretation implemented here
-----------------------------------
*Seen.* Whether camera i sees pedestrian j, its box and its Q_p (2026 eq.
23) are the project's single rule, :meth:`ptz3d.control.base.Problem.pedestrian_views`
(shared with ``vsntmt``, ``pq-vpf`` and the experiments): the coverage model
holds at j's feet (in the image with at least rho_min px/m, clear line of
sight to the sample of j's cell) and j's analytic box is in the image.

*Face.* Camera i sees pedestrian j's face when it sees j and the camera
stands in front of j (:func:`in_front`): the angle between j's heading
(degrees counter-clockwise from +x, at time 0: a walker faces along its path,
:func:`ptz3d.pedestrians.at_time`) and the horizontal direction from j to
the camera is at most ``face_angle_deg``. A camera straight above a
pedestrian is not in front of it.

*Assignment.* Each pedestrian keeps an assigned camera. At the start it is the
camera with the highest Q_p among those that see its face, else among those
that see it, else none. Every iteration then

1. checks each pedestrian: its assigned camera still sees its face, or it
   needs a new camera. The cameras of the satisfied pedestrians are busy;
2. for each pedestrian in need, in scene order:

   a. if some camera already sees its face, it takes the one with the highest
      Q_p (no camera moves; "collaborative": the network already serves it);
   b. else it takes the nearest (camera centre to body centre) free camera in
      front of it within reach, reach meaning :meth:`Problem.pedestrian_reachable`
      (clear line of sight to its cell within ``R(L_max)``). That camera is
      aimed at the body centre (:func:`ptz3d.pedestrians.body_centres`,
      :meth:`PTZCamera.aimed_at`, tilt clamped), and its zoom is eq. 32
      (:func:`ptz3d.pedestrians.zoom_for_box`) applied to the shared rule's
      box of the pedestrian at the widest zoom ``zoom_range[0]`` (zoom 1 in
      the protocol). Should the camera then not see the pedestrian (a tight
      frame on the body centre can leave the feet out of the image), the zoom
      steps down by 1 until it does; a camera that cannot see it at any zoom
      is passed over for the next nearest;
   c. else nothing changes for it: it keeps its camera (unless (b) gave that
      camera to another pedestrian this iteration), and no camera moves.

   A camera a pedestrian takes becomes busy, so one pedestrian per camera
   where the network allows it, and a re-aimed camera never leaves a
   pedestrian whose face it was assigned to.

Cameras that no pedestrian takes keep their pose, so a camera drawn away from
the scene (or from other pedestrians' bodies) is the loss the 2026 paper
reports. The loop stops when an iteration changes no camera and no
assignment (after one or two), or after ``iterations``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.control.base import CommonOptions, Controller, PedestrianViews, Problem, Run, history_entry
from ptz3d.control.vsntmt import qp_report
from ptz3d.pedestrians import body_centres, pedestrians_at, zoom_for_box


@dataclasses.dataclass(frozen=True)
class CSDVSNOptions(CommonOptions):
    """Options of ``csdvsn`` (the method is in the module docstring).

    face_angle_deg : float
        Largest angle between a pedestrian's heading and the horizontal
        direction to a camera for that camera to see its face, degrees (default 60).

    ``iterations`` bounds the reassignment rounds (default 50; it settles in
    one or two); ``seed`` is unused (no randomness).
    """

    face_angle_deg: float = 60.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.face_angle_deg <= 180.0:
            raise ValueError(f"csdvsn: face_angle_deg must lie in [0, 180], got {self.face_angle_deg}")


def in_front(camera_xy: np.ndarray, pedestrian_xy: np.ndarray, heading_deg: np.ndarray, face_angle_deg: float) -> np.ndarray:
    """(n_cam, np) bool: each camera stands within ``face_angle_deg`` of each pedestrian's heading.

    Parameters
    ----------
    camera_xy : (n_cam, 2) float
        Camera positions, world metres.
    pedestrian_xy : (np, 2) float
        Pedestrian positions, world metres.
    heading_deg : (np,) float
        Headings, degrees counter-clockwise from +x.

    The angle is between the heading and the horizontal direction from the
    pedestrian to the camera; a camera within 1 mm horizontally is not in front.
    """
    v = np.asarray(camera_xy, dtype=float)[:, None, :] - np.asarray(pedestrian_xy, dtype=float)[None, :, :]
    a = np.radians(np.asarray(heading_deg, dtype=float))
    h = np.stack([np.cos(a), np.sin(a)], axis=-1)[None, :, :]
    dist = np.linalg.norm(v, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_angle = np.sum(v * h, axis=-1) / dist
    return (dist > 1e-3) & (cos_angle >= math.cos(math.radians(face_angle_deg)) - 1e-12)


def aim_at_pedestrian(problem: Problem, cam: PTZCamera, j: int, centre: np.ndarray) -> PTZCamera | None:
    """``cam`` aimed at pedestrian ``j``'s body centre ``centre``, zoomed by eq. 32; None if it cannot see j.

    The box for eq. 32 is the shared rule's box at the widest zoom; the zoom
    then steps down by 1 while the camera does not see j (module docstring).
    """
    lo, _ = cam.zoom_range
    wide = cam.aimed_at(centre, zoom=lo)
    box = problem.pedestrian_views([wide]).boxes[0, j]
    zoom = zoom_for_box(box, wide.resolution, lo, cam.zoom_range)
    while True:
        new = wide.with_ptz(zoom=zoom)
        if problem.pedestrian_views([new]).seen[0, j]:
            return new
        if zoom <= lo:
            return None
        zoom = max(lo, zoom - 1.0)


def best_of(mask: np.ndarray, q: np.ndarray) -> int:
    """The camera with the highest Q_p among ``mask`` (the first on ties), -1 if none."""
    return int(np.argmax(np.where(mask, q, -1.0))) if mask.any() else -1


def reassign(problem: Problem, cams: list[PTZCamera], assigned: list[int], front: np.ndarray, reach: np.ndarray,
             centres: np.ndarray, views: PedestrianViews | None = None) -> tuple[list[PTZCamera], list[int]]:
    """One round of steps 1-2 of the module docstring: the new poses and assignments (-1: none).

    Parameters
    ----------
    assigned : list of int
        Camera of each pedestrian, -1 for none.
    front : (n_cam, np) bool
        Camera i stands in front of pedestrian j (:func:`in_front`).
    reach : (n_cam, np) bool
        :meth:`Problem.pedestrian_reachable` of the cameras (poses do not change it).
    centres : (np, 3) float
        Body centres, metres.
    views : PedestrianViews, optional
        ``problem.pedestrian_views(cams)``, computed when not given.
    """
    cams, assigned = list(cams), list(assigned)
    views = problem.pedestrian_views(cams) if views is None else views
    q = views.quality
    faces = front & views.seen
    dist = np.linalg.norm(np.array([c.position for c in cams], dtype=float).reshape(-1, 1, 3)
                          - centres[None, :, :], axis=-1)
    ok = [a >= 0 and bool(faces[a, j]) for j, a in enumerate(assigned)]
    busy = {a for a, good in zip(assigned, ok) if good}
    taken: dict[int, int] = {}  # camera re-aimed this round -> the pedestrian it serves
    for j in range(len(assigned)):
        if ok[j]:
            continue
        free_faces = faces[:, j] & ~np.isin(np.arange(len(cams)), list(taken))
        if free_faces.any():                              # (a) the network already sees the face
            assigned[j] = best_of(free_faces, q[:, j])
            busy.add(assigned[j])
            continue
        for i in np.argsort(dist[:, j], kind="stable"):   # (b) the nearest free camera in front
            i = int(i)
            if i in busy or not (front[i, j] and reach[i, j]):
                continue
            new = aim_at_pedestrian(problem, cams[i], j, centres[j])
            if new is None:
                continue
            cams[i], assigned[j], taken[i] = new, i, j
            busy.add(i)
            break
    # (c) the others keep their camera, unless (b) gave it to another pedestrian.
    assigned = [-1 if a in taken and taken[a] != j else a for j, a in enumerate(assigned)]
    return cams, assigned


class CSDVSN(Controller):
    name = "csdvsn"
    Options = CSDVSNOptions

    def run(self, problem: Problem, options: CSDVSNOptions) -> Run:
        cams = list(problem.cameras)
        peds = problem.scene.pedestrians
        centres = body_centres(peds, problem.pedestrian_ground)
        reach = problem.pedestrian_reachable(cams)
        front = in_front(np.array([c.position[:2] for c in cams], dtype=float).reshape(-1, 2),
                         np.array([p.position for p in peds], dtype=float).reshape(-1, 2),
                         np.array([p.heading for p in pedestrians_at(peds, 0.0)], dtype=float), options.face_angle_deg)
        cov = problem.coverage(cams)
        views = problem.pedestrian_views(cams)
        rows, mean_qp = qp_report(peds, cams, views.quality)
        start_qp = mean_qp
        faces = front & views.seen
        assigned = [best_of(faces[:, j] if faces[:, j].any() else views.seen[:, j], views.quality[:, j])
                    for j in range(len(peds))]
        history = [history_entry(problem, 0, cams, cov=cov, mean_qp=mean_qp, faces=int(faces.any(axis=0).sum()),
                                 changed=0)]
        t = 0
        if peds:
            for t in range(1, options.iterations + 1):
                new_cams, new_assigned = reassign(problem, cams, assigned, front, reach, centres, views)
                changed = sum(a != b for a, b in zip(new_cams, cams)) + sum(
                    a != b for a, b in zip(new_assigned, assigned))
                if changed == 0:
                    break
                cams, assigned = new_cams, new_assigned
                cov = problem.coverage(cams)
                views = problem.pedestrian_views(cams)
                rows, mean_qp = qp_report(peds, cams, views.quality)
                faces = front & views.seen
                history.append(history_entry(problem, t, cams, cov=cov, mean_qp=mean_qp,
                                             faces=int(faces.any(axis=0).sum()), changed=changed))
        return Run(cams, history, t,
                   pedestrians=rows, mean_qp=mean_qp, mean_qp_start=start_qp,
                   assignment={p.name: cams[a].name if a >= 0 else None for p, a in zip(peds, assigned)},
                   faces_seen=[p.name for p, f in zip(peds, faces.any(axis=0)) if f])
