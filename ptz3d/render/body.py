"""A humanoid pedestrian body for rendering: head, torso, arms and legs, walking, inside the analytic box.

A pedestrian's analytic box (:func:`ptz3d.pedestrians.body_corners`: ``width``
x ``width`` x ``height``, turned to its heading) is the truth every quality
and box computation uses. A box, rendered, is not a person to a detector
(OpenCV's HOG people detector finds none), so the rendered body is a figure
built from primitives that stays inside that box at every phase of its gait:

* a sphere head whose top is at ``height``, on a neck;
* a torso capsule from the hips to the shoulders, squared off by a shoulder
  bar from one arm joint to the other;
* two arms and two legs, capsules hung from shoulder and hip joints, swinging
  in opposition with the gait phase (arms against legs, left against right);
  the legs part from the hips to feet at the box's sides (an inverted V);
* clothing colours drawn per pedestrian from a seed made of its name (stable
  across runs and machines), skin on the head and neck; one colour per part,
  per vertex, so that a renderer may shade the body smooth.

Proportions follow the usual segment fractions of stature (head 0.13, hip
joint 0.53, shoulder 0.82, shoulder to fingertip 0.42 of the height; Drillis
and Contini 1966), narrowed to fit ``width``. The swing amplitudes are the
largest that keep a foot or hand inside the box. The head (a sphere, not the
narrower real head), the parted legs and the square shoulders were chosen
for OpenCV's HOG people detector (tools/hog_recall.py,
docs/results/hog/recall.md).

Frames: a body is built in its own frame (x forward, y left, z up, metres,
feet at z = 0, centred on the z axis) and placed by one rigid transform per
step (:meth:`Humanoid.posed`): the parts are built once per (height, width,
name) (:func:`built`), and only the swing rotations and the placement change
with time.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import zlib
from typing import Sequence

import numpy as np
import trimesh

from ptz3d.scene import Pedestrian

# Fractions of the stature (Drillis & Contini 1966).
HEAD = 0.13          # chin to crown
HEAD_WIDTH = 1.0     # the head's width over its height (a sphere: the round head blob a detector keys on)
SHOULDER = 0.82      # shoulder joint height
HIP = 0.53           # hip joint height
ARM = 0.42           # shoulder to fingertip, hanging
STRIDE = 0.8         # one full gait cycle (two steps) covers this fraction of the stature, metres per cycle
# Limb radii as fractions of the box width.
LEG_RADIUS = 0.18
ARM_RADIUS = 0.11
NECK_RADIUS = 0.14
# Legs part from the crotch: each hip joint this far (fraction of the box width) off the centre line,
# each foot at the box's side (an inverted V, the outline a people detector keys on).
HIP_Y = 0.2
FOOT_Y = 0.5 - LEG_RADIUS
SECTIONS = 12        # facets around a capsule or sphere: enough for a smooth silhouette at 300 px
SKIN = (224, 172, 138)
SHIRTS = ((200, 40, 40), (40, 90, 200), (240, 200, 40), (30, 140, 70), (240, 240, 235), (120, 60, 160), (250, 130, 30))
TROUSERS = ((40, 40, 50), (30, 50, 110), (90, 70, 50), (70, 70, 75), (20, 20, 25))


def clothing(name: str) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """(shirt, trousers) RGB of a pedestrian, seeded by its name (CRC-32: the same on every run and machine)."""
    rng = np.random.default_rng(zlib.crc32(name.encode("utf-8")))
    return SHIRTS[int(rng.integers(len(SHIRTS)))], TROUSERS[int(rng.integers(len(TROUSERS)))]


def gait_phase(pedestrian: Pedestrian, time: float) -> float:
    """The gait phase (radians) of a pedestrian at ``time`` seconds: 0 for one that stands.

    A walker's phase advances 2 pi per stride (STRIDE x its height) of the
    distance it walks, from an offset seeded by its name, so that a crowd does
    not step in unison.
    """
    if not pedestrian.path or pedestrian.speed <= 0.0:
        return 0.0
    offset = 2.0 * math.pi * (zlib.crc32(pedestrian.name.encode("utf-8")) % 1000) / 1000.0
    return offset + 2.0 * math.pi * pedestrian.speed * time / (STRIDE * pedestrian.height)


@dataclasses.dataclass(frozen=True, eq=False)
class Humanoid:
    """One pedestrian's body: its parts in the body frame at rest, and how each swings.

    parts : list of (mesh, pivot (3,), swing)
        Each part's mesh at phase 0, the joint it turns about (the body frame),
        and its swing amplitude in radians, signed (0: it does not swing). A
        part turns by ``swing * sin(phase)`` about the body's y axis (left).
    height, width : float
        The analytic box it fits in, metres.
    """

    parts: list
    height: float
    width: float

    @classmethod
    def build(cls, height: float = 1.8, width: float = 0.4, name: str = "") -> "Humanoid":
        """The body of a pedestrian ``height`` tall in a ``width`` square, dressed by ``name``."""
        shirt, trousers = clothing(name)
        half = width / 2.0
        r_leg, r_arm = LEG_RADIUS * width, ARM_RADIUS * width
        head_r = HEAD * height / 2.0
        hip_z, shoulder_z = HIP * height, SHOULDER * height
        arm_len = ARM * height
        hip_y, foot_y = HIP_Y * width, FOOT_Y * width   # the legs' axes at the hip and at the foot
        roll = math.atan2(foot_y - hip_y, hip_z - r_leg)
        leg_len = math.hypot(foot_y - hip_y, hip_z - r_leg)   # hip joint to the foot's centre
        arm_y = half - r_arm                # arms at the box's sides
        torso_r = half - 1.5 * r_arm        # the torso reaches half under the arms: square shoulders
        neck_top = height - 1.5 * head_r    # the neck runs into the head
        # Largest swings that keep the hand and foot (a sphere at the limb's end) inside +-half.
        leg_swing = math.asin(min(1.0, (half - r_leg) / leg_len))
        arm_swing = math.asin(min(1.0, (half - r_arm) / (arm_len - r_arm)))
        head = _sphere(head_r, (0.0, 0.0, height - head_r), SKIN)
        head.apply_transform(_scale_about((HEAD_WIDTH, HEAD_WIDTH, 1.0), (0.0, 0.0, height - head_r)))
        parts = [
            (head, np.zeros(3), 0.0),
            (_capsule(NECK_RADIUS * width, shoulder_z - 0.1 * height, neck_top, 0.0, 0.0, SKIN), np.zeros(3), 0.0),
            (_capsule(torso_r, hip_z - 0.5 * r_leg, shoulder_z + r_arm, 0.0, 0.0, shirt, depth=0.7), np.zeros(3), 0.0),
            # The shoulders: a bar across the top of the torso, from one arm joint to the other.
            (_bar(r_arm, arm_y, shoulder_z, shirt), np.zeros(3), 0.0),
        ]
        for side, sign in ((1.0, 1.0), (-1.0, -1.0)):   # left, right: the right leg leads when the left arm does
            hip = np.array([0.0, side * hip_y, hip_z])
            leg = _capsule(r_leg, hip_z - leg_len - r_leg, hip_z, 0.0, side * hip_y, trousers)
            leg.apply_transform(trimesh.transformations.rotation_matrix(-side * roll, (1.0, 0.0, 0.0), hip))
            leg.apply_translation((0.0, 0.0, -leg.bounds[0][2]))   # the sole's facets on the ground, not 0.2 mm above
            arm = _capsule(r_arm, shoulder_z - arm_len, shoulder_z, 0.0, side * arm_y, shirt)
            parts.append((leg, hip, sign * leg_swing))
            parts.append((arm, np.array([0.0, side * arm_y, shoulder_z]), -sign * arm_swing))
        return cls(parts, float(height), float(width))

    def __post_init__(self):
        # The parts joined once: posing moves vertices, it never rebuilds or re-joins meshes.
        meshes = [m for m, _, _ in self.parts]
        joined = trimesh.util.concatenate(meshes) if len(meshes) > 1 else meshes[0]
        bounds = np.cumsum([0] + [len(m.vertices) for m in meshes])
        swinging = [(slice(int(a), int(b)), pivot, swing)
                    for (_, pivot, swing), a, b in zip(self.parts, bounds[:-1], bounds[1:]) if swing]
        object.__setattr__(self, "_vertices", np.asarray(joined.vertices, dtype=float))
        object.__setattr__(self, "_faces", np.asarray(joined.faces))
        # One colour per part, per vertex: a renderer may shade the body smooth (vertex normals and colours).
        part_rgba = np.array([m.visual.face_colors[0] for m in meshes], dtype=np.uint8)
        object.__setattr__(self, "_vertex_colors", np.repeat(part_rgba, np.diff(bounds), axis=0))
        object.__setattr__(self, "_swinging", swinging)

    def posed(self, phase: float, heading_deg: float, feet: Sequence[float]) -> trimesh.Trimesh:
        """The body at gait ``phase``, turned to ``heading_deg`` (degrees from +x, anticlockwise), feet at ``feet`` (x, y, z).

        A new mesh (vertices in world metres, the parts' faces and face
        colours); the built parts are not changed.
        """
        s = math.sin(phase)
        v = self._vertices.copy()
        for rows, pivot, swing in self._swinging:
            if s:
                turn = trimesh.transformations.rotation_matrix(swing * s, (0.0, 1.0, 0.0), pivot)
                v[rows] = v[rows] @ turn[:3, :3].T + turn[:3, 3]
        place = trimesh.transformations.rotation_matrix(math.radians(heading_deg), (0.0, 0.0, 1.0))
        v = v @ place[:3, :3].T + np.asarray(feet, dtype=float)
        body = trimesh.Trimesh(vertices=v, faces=self._faces, process=False)
        body.visual = trimesh.visual.ColorVisuals(body, vertex_colors=self._vertex_colors)
        return body


@functools.lru_cache(maxsize=1024)
def built(height: float = 1.8, width: float = 0.4, name: str = "") -> Humanoid:
    """:meth:`Humanoid.build`, once per (height, width, name): later calls return the same object.

    A pedestrian's parts are built the first time it is drawn; each step then
    only poses them (:meth:`Humanoid.posed`). The cache holds the last 1,024
    distinct bodies (a crowd of 100 is a few megabytes).
    """
    return Humanoid.build(height, width, name)


def humanoid_bodies(pedestrians: Sequence[Pedestrian], ground_z: float | np.ndarray = 0.0,
                    time: float = 0.0) -> list[trimesh.Trimesh]:
    """Each pedestrian's posed body at ``time`` seconds, standing on ``ground_z`` (scalar or (n,)), in order.

    Bodies come from :func:`built` (built once per height, width and name) and
    are posed per call: a walker's limbs swing with its :func:`gait_phase`.
    """
    z = np.broadcast_to(np.asarray(ground_z, dtype=float), (len(pedestrians),))
    return [built(float(p.height), float(p.width), p.name).posed(gait_phase(p, time), p.heading, (*p.position, zi))
            for p, zi in zip(pedestrians, z)]


def _coloured(mesh: trimesh.Trimesh, rgb) -> trimesh.Trimesh:
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=np.array([*rgb, 255], dtype=np.uint8))
    return mesh


def _sphere(radius: float, centre, rgb) -> trimesh.Trimesh:
    m = trimesh.creation.uv_sphere(radius=radius, count=(SECTIONS, SECTIONS))
    m.apply_translation(centre)
    return _coloured(m, rgb)


def _scale_about(factors, centre) -> np.ndarray:
    """(4, 4): scale by ``factors`` (x, y, z) about the point ``centre``."""
    m = np.diag([*factors, 1.0])
    m[:3, 3] = np.asarray(centre, dtype=float) * (1.0 - np.asarray(factors, dtype=float))
    return m


def _bar(radius: float, y: float, z: float, rgb) -> trimesh.Trimesh:
    """A horizontal capsule along the body's y axis from -y to +y (its rounded ends included) at height z."""
    m = _capsule(radius, -y - radius, y + radius, 0.0, 0.0, rgb)
    m.apply_transform(trimesh.transformations.rotation_matrix(-math.pi / 2, (1.0, 0.0, 0.0)))
    m.apply_translation((0.0, 0.0, z))
    return m


def _capsule(radius: float, z0: float, z1: float, x: float, y: float, rgb, depth: float = 1.0) -> trimesh.Trimesh:
    """A vertical capsule from z0 to z1 (its rounded ends included), axis at (x, y); ``depth`` squashes it along x."""
    m = trimesh.creation.capsule(height=max(z1 - z0 - 2.0 * radius, 0.0), radius=radius, count=(SECTIONS, SECTIONS))
    m.apply_translation((0.0, 0.0, -m.bounds[0][2]))     # trimesh centres it: rest it on z = 0
    m.apply_transform(np.diag([depth, 1.0, 1.0, 1.0]))
    m.apply_translation((x, y, z0))
    return _coloured(m, rgb)
