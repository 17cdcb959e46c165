"""Presets for a video management system: plain PTZ tables, ONVIF ``AbsoluteMove`` requests, and preset tours.

ptz3d's pan, tilt and zoom (``docs/conventions.md``) map to a camera's ONVIF
*generic* spaces: pan x and tilt y in [-1, 1], zoom x in [0, 1]. The mapping
of each camera is its :class:`~ptz3d.camera.OnvifMapping` (the scene file's
``onvif`` table); ``docs/conventions.md``, "ONVIF presets", states it:

* mechanical pan ``m = pan_sense (pan - pan_zero)``, wrapped into
  ``[lo, lo + 360)`` of ``pan_range = [lo, hi]``; ``x = -1 + 2 (m - lo) / (hi - lo)``;
* mechanical tilt ``t = tilt_sense tilt``; ``y = -1 + 2 (t - lo) / (hi - lo)``
  over ``tilt_range``;
* zoom ``z = (L - lo) / (hi - lo)`` over ``zoom_range`` (linear in the zoom factor,
  so in the focal length).

A value outside its range is clamped to the nearest end (for pan, the nearer
end round the circle) and reported in :attr:`GenericPosition.clamped`; the
CLI prints a warning line. :func:`to_generic` and :func:`from_generic` are
each other's inverse on the ranges. Radians inside; the files written here
speak degrees.

Preset tours (``export --format onvif --tours tours.json``, :func:`tour_requests`):
for each camera, the ONVIF PTZ requests that install and start its tour of
:mod:`ptz3d.files.tours`, in sending order: per stop ``AbsoluteMove`` (the
mapping above) then ``SetPreset``; then ``CreatePresetTour``;
``ModifyPresetTour`` with one ``TourSpot`` per stop (``PresetDetail/PresetToken``,
``StayTime`` the dwell as an ``xs:duration``); ``OperatePresetTour`` ``Start``.
A camera with one stop gets its ``AbsoluteMove`` and ``SetPreset`` only: it
holds still.

**The token rule.** A camera makes the tokens: ``SetPreset`` without a
``PresetToken`` creates a preset and answers its token (ONVIF refuses a token
the camera does not hold yet, ``ter:NoToken``), and ``CreatePresetTour`` answers
the tour's. So a request that needs an earlier answer carries a placeholder
(:func:`answer_placeholder`), ``{NN-Operation.Field}``: the text ``Field`` of the
answer to request ``NN-Operation.xml`` of the same camera, for example
``{02-SetPreset.PresetToken}`` and ``{07-CreatePresetTour.PresetTourToken}``.
The sender sends the files in order and replaces each placeholder with that
answer before sending a file. ``ProfileToken`` is the mapping's ``profile``; the
presets are named :data:`PRESET_NAME` and the tour :data:`TOUR_NAME`.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import xml.etree.ElementTree as ET
from typing import NamedTuple, Sequence

import numpy as np

from ptz3d.camera import OnvifMapping, PTZCamera
from ptz3d.files.tours import CameraTour

SOAP_NS = "http://www.w3.org/2003/05/soap-envelope"
PTZ_NS = "http://www.onvif.org/ver20/ptz/wsdl"
SCHEMA_NS = "http://www.onvif.org/ver10/schema"
PAN_TILT_SPACE = "http://www.onvif.org/ver10/tptz/PanTiltSpaces/PositionGenericSpace"
ZOOM_SPACE = "http://www.onvif.org/ver10/tptz/ZoomSpaces/PositionGenericSpace"
# The prefixes ElementTree writes these namespaces with (a process-wide table; ptz3d uses no others for them).
for _prefix, _uri in (("s", SOAP_NS), ("tptz", PTZ_NS), ("tt", SCHEMA_NS)):
    ET.register_namespace(_prefix, _uri)

# Digits after the point of the values written: 1e-6 of the generic range is under 2e-4 degrees of a full turn.
DIGITS = 6
# How far (radians, or zoom factor) a value may stray past its range before it counts as clamped: rounding.
CLAMP_TOL = 1e-9

PLAIN_COLUMNS = ("camera", "pan", "tilt", "zoom")
ONVIF_COLUMNS = PLAIN_COLUMNS + ("onvif_pan", "onvif_tilt", "onvif_zoom")


# --------------------------------------------------------------------------
# the mapping
# --------------------------------------------------------------------------

def camera_mapping(camera: PTZCamera) -> OnvifMapping:
    """The camera's mapping with every range resolved: the scene's ``onvif`` table, else the defaults.

    An unset ``tilt_range`` is the camera's own times ``tilt_sense``, an unset
    ``zoom_range`` the camera's own, an unset ``profile`` the camera's name.
    """
    m = camera.onvif if camera.onvif is not None else OnvifMapping()
    tilt = m.tilt_range
    if tilt is None:
        ends = sorted(m.tilt_sense * t for t in camera.tilt_range)
        # A camera whose tilt is fixed: the generic tilt spans [-90, 90] degrees.
        tilt = (ends[0], ends[1]) if ends[0] < ends[1] else (-math.pi / 2.0, math.pi / 2.0)
    zoom = m.zoom_range if m.zoom_range is not None else camera.zoom_range
    if not zoom[0] < zoom[1]:  # a fixed lens: its one zoom is generic 0
        zoom = (zoom[0], zoom[0] + 1.0)
    return dataclasses.replace(m, tilt_range=tilt, zoom_range=zoom, profile=m.profile if m.profile is not None else camera.name)


class GenericPosition(NamedTuple):
    """ONVIF generic position(s) from :func:`to_generic`.

    pan, tilt : (...,) float
        Generic x and y, in [-1, 1].
    zoom : (...,) float
        Generic zoom x, in [0, 1].
    clamped : (..., 3) bool
        Whether pan, tilt and zoom lay outside the mapping's ranges (and were clamped).
    """

    pan: np.ndarray
    tilt: np.ndarray
    zoom: np.ndarray
    clamped: np.ndarray


def _resolved(mapping: OnvifMapping) -> OnvifMapping:
    if mapping.tilt_range is None or mapping.zoom_range is None:
        raise ValueError("the mapping's tilt_range and zoom_range must be set; use camera_mapping(camera)")
    return mapping


def mechanical_pan(mapping: OnvifMapping, pan: np.ndarray) -> np.ndarray:
    """The mechanical pan (radians, wrapped into ``[lo, lo + 2 pi)``) of world pans ``(...,)`` radians."""
    lo = mapping.pan_range[0]
    return lo + np.mod(mapping.pan_sense * (np.asarray(pan, dtype=float) - mapping.pan_zero) - lo, 2.0 * np.pi)


def to_generic(mapping: OnvifMapping, pan: np.ndarray, tilt: np.ndarray, zoom: np.ndarray) -> GenericPosition:
    """ONVIF generic pan, tilt and zoom of ptz3d angles; values outside the ranges clamped.

    Parameters
    ----------
    mapping : OnvifMapping
        Resolved (:func:`camera_mapping`): its tilt and zoom ranges set.
    pan, tilt : (...,) float
        Radians: pan counter-clockwise from east, tilt below the horizon.
    zoom : (...,) float
        Zoom factors.
    """
    m = _resolved(mapping)
    plo, phi = m.pan_range
    p = mechanical_pan(m, pan)
    beyond = p > phi + CLAMP_TOL
    # Past the range's upper end: the nearer end round the circle.
    to_hi = (p - phi) <= (plo + 2.0 * np.pi - p)
    p = np.where(beyond, np.where(to_hi, phi, plo), np.minimum(p, phi))
    tlo, thi = m.tilt_range
    t = m.tilt_sense * np.asarray(tilt, dtype=float)
    t_out = (t < tlo - CLAMP_TOL) | (t > thi + CLAMP_TOL)
    t = np.clip(t, tlo, thi)
    zlo, zhi = m.zoom_range
    z = np.asarray(zoom, dtype=float)
    z_out = (z < zlo - CLAMP_TOL) | (z > zhi + CLAMP_TOL)
    z = np.clip(z, zlo, zhi)
    return GenericPosition(
        pan=-1.0 + 2.0 * (p - plo) / (phi - plo),
        tilt=-1.0 + 2.0 * (t - tlo) / (thi - tlo),
        zoom=(z - zlo) / (zhi - zlo),
        clamped=np.stack(np.broadcast_arrays(beyond, t_out, z_out), axis=-1),
    )


def from_generic(mapping: OnvifMapping, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inverse of :func:`to_generic`: ptz3d pan (in ``[0, 2 pi)``), tilt (radians) and zoom factor.

    Parameters
    ----------
    x, y : (...,) float
        Generic pan and tilt, [-1, 1].
    z : (...,) float
        Generic zoom, [0, 1].
    """
    m = _resolved(mapping)
    plo, phi = m.pan_range
    p = plo + 0.5 * (np.asarray(x, dtype=float) + 1.0) * (phi - plo)
    tlo, thi = m.tilt_range
    t = tlo + 0.5 * (np.asarray(y, dtype=float) + 1.0) * (thi - tlo)
    zlo, zhi = m.zoom_range
    return (np.mod(m.pan_zero + m.pan_sense * p, 2.0 * np.pi), m.tilt_sense * t,
            zlo + np.asarray(z, dtype=float) * (zhi - zlo))


# --------------------------------------------------------------------------
# presets
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Preset:
    """One camera's preset: ptz3d's values (degrees, zoom factor) and its ONVIF generic ones.

    ``clamped`` names the axes ("pan", "tilt", "zoom") whose value lay outside the mapping's range.
    """

    camera: str
    profile: str
    pan: float
    tilt: float
    zoom: float
    onvif_pan: float
    onvif_tilt: float
    onvif_zoom: float
    clamped: tuple[str, ...] = ()

    def plain(self) -> dict[str, object]:
        """The plain preset: camera, pan, tilt (degrees), zoom."""
        return {k: getattr(self, k) for k in PLAIN_COLUMNS}

    def row(self) -> dict[str, object]:
        """The row of ``presets.csv`` written with the ONVIF requests."""
        return {k: getattr(self, k) for k in ONVIF_COLUMNS}


def presets(cameras: Sequence[PTZCamera]) -> list[Preset]:
    """Every camera's preset, in the cameras' order, values rounded to :data:`DIGITS` decimals."""
    out = []
    for cam in cameras:
        m = camera_mapping(cam)
        g = to_generic(m, cam.pan, cam.tilt, cam.zoom)
        clamped = tuple(axis for axis, c in zip(("pan", "tilt", "zoom"), g.clamped) if c)
        out.append(Preset(camera=cam.name, profile=m.profile, pan=round(math.degrees(cam.pan) % 360.0, DIGITS),
                          tilt=round(math.degrees(cam.tilt), DIGITS) + 0.0, zoom=round(float(cam.zoom), DIGITS),
                          onvif_pan=round(float(g.pan), DIGITS) + 0.0, onvif_tilt=round(float(g.tilt), DIGITS) + 0.0,
                          onvif_zoom=round(float(g.zoom), DIGITS) + 0.0, clamped=clamped))
    return out


def clamp_warnings(cameras: Sequence[PTZCamera], made: Sequence[Preset]) -> list[str]:
    """One line per camera whose preset (of ``made``, :func:`presets` of ``cameras``) was clamped: which values, and the ranges."""
    return [_clamp_line(f"camera {cam.name}", cam, p) for cam, p in zip(cameras, made) if p.clamped]


def _clamp_line(who: str, cam: PTZCamera, p: Preset) -> str:
    """The warning line of preset ``p`` of ``cam``, whose ``clamped`` is not empty."""
    m = camera_mapping(cam)
    ranges = {"pan": ("pan_range", [round(math.degrees(v), 3) for v in m.pan_range], f"pan {p.pan:g} deg"),
              "tilt": ("tilt_range", [round(math.degrees(v), 3) for v in m.tilt_range], f"tilt {p.tilt:g} deg"),
              "zoom": ("zoom_range", [round(v, 3) for v in m.zoom_range], f"zoom {p.zoom:g}")}
    parts = [f"{ranges[a][2]} is outside onvif.{ranges[a][0]} {ranges[a][1]}" for a in p.clamped]
    return (f"{who}: {'; '.join(parts)}; the request goes to the nearest end "
            "(widen the camera's onvif ranges if the camera reaches further)")


def absolute_move_xml(preset: Preset) -> str:
    """A SOAP 1.2 envelope holding the ONVIF PTZ ``AbsoluteMove`` request of one preset (UTF-8 XML text).

    ``Position/PanTilt`` in the generic position space (x pan, y tilt, [-1, 1]),
    ``Position/Zoom`` in the generic zoom space ([0, 1]). It carries no
    security header: the program that sends it adds the camera's credentials.
    """
    envelope, move = _request("AbsoluteMove", preset.profile)
    position = ET.SubElement(move, f"{{{PTZ_NS}}}Position")
    ET.SubElement(position, f"{{{SCHEMA_NS}}}PanTilt", x=_number(preset.onvif_pan), y=_number(preset.onvif_tilt),
                  space=PAN_TILT_SPACE)
    ET.SubElement(position, f"{{{SCHEMA_NS}}}Zoom", x=_number(preset.onvif_zoom), space=ZOOM_SPACE)
    return _text(envelope)


def _request(operation: str, profile: str) -> tuple[ET.Element, ET.Element]:
    """A SOAP 1.2 envelope whose body holds ``tptz:<operation>`` with its ``ProfileToken``: (envelope, operation)."""
    envelope = ET.Element(f"{{{SOAP_NS}}}Envelope")
    body = ET.SubElement(envelope, f"{{{SOAP_NS}}}Body")
    op = ET.SubElement(body, f"{{{PTZ_NS}}}{operation}")
    ET.SubElement(op, f"{{{PTZ_NS}}}ProfileToken").text = profile
    return envelope, op


def _text(envelope: ET.Element) -> str:
    ET.indent(envelope)
    return f'<?xml version="1.0" encoding="UTF-8"?>\n{ET.tostring(envelope, encoding="unicode")}\n'


def _number(v: float) -> str:
    return f"{v:.{DIGITS}f}"


# A spreadsheet runs a cell that starts with one of these as a formula (CSV injection).
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(text: str) -> str:
    """``text`` with a leading ``'`` where a spreadsheet would read it as a formula (OWASP's advice);
    camera names come from scene files, which may come from strangers."""
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def presets_csv(rows: Sequence[dict[str, object]], columns: Sequence[str]) -> str:
    """CSV text with a header of ``columns`` and one line per row; text cells made :func:`spreadsheet_safe`."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: spreadsheet_safe(v) if isinstance(v, str) else v for k, v in row.items()} for row in rows)
    return buf.getvalue()


def presets_json(scene_name: str, rows: Sequence[dict[str, object]]) -> str:
    """The plain presets as one JSON document: ``{"scene": ..., "units": ..., "presets": [...]}``."""
    doc = {"scene": scene_name,
           "units": {"pan": "degrees counter-clockwise from east", "tilt": "degrees below the horizon",
                     "zoom": "optical zoom factor"},
           "presets": list(rows)}
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


# --------------------------------------------------------------------------
# preset tours
# --------------------------------------------------------------------------

# The name of the tour on the camera (tt:Name: at most 64 characters), and of each stop's preset (``n`` from 1).
TOUR_NAME = "ptz3d patrol"
PRESET_NAME = "ptz3d stop {n}"
# StayTime is written to the millisecond.
DURATION_DIGITS = 3


def answer_placeholder(file_stem: str, field: str) -> str:
    """The text standing, in a request, for ``field`` of the answer to the request ``file_stem`` (``"02-SetPreset"``).

    ``{02-SetPreset.PresetToken}``: the sender replaces it with the
    ``PresetToken`` that camera answered to ``02-SetPreset.xml`` (see the
    module header's token rule). At most 64 characters, as a ``tt:ReferenceToken``.
    """
    return f"{{{file_stem}.{field}}}"


def xs_duration(seconds: float) -> str:
    """``seconds`` (>= 0, finite) as an ``xs:duration`` to the millisecond: ``PT12.5S``, ``PT0S``, ``PT75S``."""
    if not (math.isfinite(seconds) and seconds >= 0.0):
        raise ValueError(f"a duration must be a finite number of seconds >= 0, got {seconds}")
    ms = round(seconds * 10**DURATION_DIGITS)
    whole, frac = divmod(ms, 10**DURATION_DIGITS)
    return f"PT{whole}S" if frac == 0 else f"PT{whole}.{frac:0{DURATION_DIGITS}d}".rstrip("0") + "S"


@dataclasses.dataclass(frozen=True)
class Request:
    """One ONVIF PTZ request of a camera's tour: its place in the sending order and its SOAP text.

    ``file_name`` is ``NN-<operation>.xml``, ``NN`` from ``01`` (wider when a
    camera has 100 requests or more, so that the names sort in sending order).
    """

    file_stem: str
    operation: str
    xml: str

    @property
    def file_name(self) -> str:
        return f"{self.file_stem}.xml"


@dataclasses.dataclass(frozen=True)
class TourRequests:
    """The requests that install and start one camera's tour (:func:`tour_requests`).

    presets : tuple of Preset
        One per stop, in the tour's order: the values its ``AbsoluteMove`` sends.
    preset_tokens : tuple of str
        One per stop: the placeholder of its ``SetPreset`` answer, as the ``TourSpot`` names it.
    tour_token : str or None
        The placeholder of ``CreatePresetTour``'s answer; None for a camera that holds still.
    requests : tuple of Request
        In sending order.
    """

    camera: str
    profile: str
    presets: tuple[Preset, ...]
    preset_tokens: tuple[str, ...]
    tour_token: str | None
    requests: tuple[Request, ...]


def set_preset_xml(profile: str, name: str) -> str:
    """``SetPreset`` of the camera's current position, named ``name``, with no ``PresetToken``: the camera makes one."""
    envelope, op = _request("SetPreset", profile)
    ET.SubElement(op, f"{{{PTZ_NS}}}PresetName").text = name
    return _text(envelope)


def create_preset_tour_xml(profile: str) -> str:
    """``CreatePresetTour``: an empty tour, whose token the camera answers."""
    return _text(_request("CreatePresetTour", profile)[0])


def modify_preset_tour_xml(profile: str, tour_token: str, spots: Sequence[tuple[str, float]]) -> str:
    """``ModifyPresetTour``: the tour ``tour_token`` runs ``spots``, each ``(preset token, stay seconds)``, in order.

    The tour is named :data:`TOUR_NAME`, status ``Idle``, ``AutoStart`` false
    (``OperatePresetTour`` starts it), and runs forward, round after round (no
    ``RecurringTime`` or ``RecurringDuration``). Each ``TourSpot`` names its
    preset (``PresetDetail/PresetToken``) and holds it ``StayTime``; it gives no
    ``Speed``, so the camera moves at its own default speed.
    """
    envelope, op = _request("ModifyPresetTour", profile)
    tour = ET.SubElement(op, f"{{{PTZ_NS}}}PresetTour", token=tour_token)
    ET.SubElement(tour, f"{{{SCHEMA_NS}}}Name").text = TOUR_NAME
    status = ET.SubElement(tour, f"{{{SCHEMA_NS}}}Status")
    ET.SubElement(status, f"{{{SCHEMA_NS}}}State").text = "Idle"
    ET.SubElement(tour, f"{{{SCHEMA_NS}}}AutoStart").text = "false"
    start = ET.SubElement(tour, f"{{{SCHEMA_NS}}}StartingCondition")
    ET.SubElement(start, f"{{{SCHEMA_NS}}}Direction").text = "Forward"
    for token, stay in spots:
        spot = ET.SubElement(tour, f"{{{SCHEMA_NS}}}TourSpot")
        detail = ET.SubElement(spot, f"{{{SCHEMA_NS}}}PresetDetail")
        ET.SubElement(detail, f"{{{SCHEMA_NS}}}PresetToken").text = token
        ET.SubElement(spot, f"{{{SCHEMA_NS}}}StayTime").text = xs_duration(stay)
    return _text(envelope)


def operate_preset_tour_xml(profile: str, tour_token: str, operation: str = "Start") -> str:
    """``OperatePresetTour``: ``Start`` (or ``Stop``, ``Pause``) the tour ``tour_token``."""
    if operation not in ("Start", "Stop", "Pause"):
        raise ValueError(f"operation must be Start, Stop or Pause, got {operation!r}")
    envelope, op = _request("OperatePresetTour", profile)
    ET.SubElement(op, f"{{{PTZ_NS}}}PresetTourToken").text = tour_token
    ET.SubElement(op, f"{{{PTZ_NS}}}Operation").text = operation
    return _text(envelope)


def tour_requests(camera: PTZCamera, tour: CameraTour) -> TourRequests:
    """The ONVIF requests, in sending order, that install ``tour`` on ``camera`` and start it.

    Per stop ``AbsoluteMove`` (through :func:`camera_mapping`, as :func:`presets`)
    then ``SetPreset``; then ``CreatePresetTour``, ``ModifyPresetTour`` (one
    ``TourSpot`` per stop, its ``StayTime`` the stop's ``dwell_s``) and
    ``OperatePresetTour`` ``Start``. A tour of one stop gets its
    ``AbsoluteMove`` and ``SetPreset`` only. Tokens follow the module header's
    token rule: placeholders of the earlier answers, :func:`answer_placeholder`.
    ``tour.move_s`` is not sent: the camera moves at its own speed.
    """
    if tour.name != camera.name:
        raise ValueError(f"the tour of {tour.name!r} is not camera {camera.name!r}'s")
    made = tuple(presets([camera.with_ptz(pan=s.pan, tilt=s.tilt, zoom=s.zoom)])[0] for s in tour.stops)
    profile = camera_mapping(camera).profile
    total = 2 * len(made) + (0 if tour.holds_still else 3)
    width = max(2, len(str(total)))
    requests: list[Request] = []

    def add(operation: str, xml: str) -> str:
        stem = f"{len(requests) + 1:0{width}d}-{operation}"
        requests.append(Request(stem, operation, xml))
        return stem

    tokens = []
    for n, p in enumerate(made, start=1):
        add("AbsoluteMove", absolute_move_xml(p))
        tokens.append(answer_placeholder(add("SetPreset", set_preset_xml(profile, PRESET_NAME.format(n=n))), "PresetToken"))
    tour_token = None
    if not tour.holds_still:
        tour_token = answer_placeholder(add("CreatePresetTour", create_preset_tour_xml(profile)), "PresetTourToken")
        add("ModifyPresetTour", modify_preset_tour_xml(profile, tour_token, [(t, s.dwell_s) for t, s in zip(tokens, tour.stops)]))
        add("OperatePresetTour", operate_preset_tour_xml(profile, tour_token, "Start"))
    return TourRequests(camera=camera.name, profile=profile, presets=made, preset_tokens=tuple(tokens),
                        tour_token=tour_token, requests=tuple(requests))


def tour_clamp_warnings(camera: PTZCamera, made: TourRequests) -> list[str]:
    """One line per stop of ``made`` (:func:`tour_requests` of ``camera``) whose values were clamped, as :func:`clamp_warnings`."""
    return [_clamp_line(f"camera {camera.name}, stop {n}", camera, p)
            for n, p in enumerate(made.presets, start=1) if p.clamped]
