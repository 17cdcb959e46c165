"""The design report: one ``report.html`` with its images beside it, to send as a folder or a zip.

:func:`gather_report` gathers every number the report shows into a plain
dict (the same metrics as ``ptz3d evaluate --json``: coverage, overlap,
reachable, targets, pedestrians and ``pedestrian_details``, the operational
requirements with their shares and the requirement score, plus a camera
table with DORI distances, a plan's ``plan`` section when the cameras come
from ``ptz3d plan``, checked by :func:`read_plan_section`, and the preset tours of a
``tours.json`` (``ptz3d patrol``, read by :func:`ptz3d.files.tours.read_tours`) when
given); :func:`write_report` draws the figures, renders
each camera's view (and cuts it from the camera's panorama where it has one)
and writes ``report.html`` and ``images/*.png`` into a folder. The HTML has no
network resources, an inline stylesheet, and a page break before each camera
section, so a browser prints it as it shows it (:func:`print_pdf`).

Every name from the scene (scene, cameras, pedestrians) is HTML-escaped: a
scene file may come from a stranger.
"""

from __future__ import annotations

import html
import math
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np

from ptz3d.camera import PTZCamera
from ptz3d.files.results import read_plan_section
from ptz3d.files.tours import Tours, tours_document

# Views in the report are scaled down to this width (pixels): enough to read, small enough to e-mail.
VIEW_WIDTH = 640
# Seconds a headless browser may take to print report.pdf.
PDF_TIMEOUT_S = 120.0
# Browsers :func:`find_browser` looks for on PATH, in this order.
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
# Rows of the Placement section's table of unused candidate mounts; the others are counted ("and N more").
UNUSED_MOUNT_ROWS = 50


class ReportData(NamedTuple):
    """What :func:`gather_report` computes once for the numbers and the maps.

    numbers : dict
        Every number the report shows, plain and JSON-ready (see :func:`gather_report`).
    coverage : Coverage
        Of the reported cameras, the model of ``ptz3d evaluate``.
    evaluation : Evaluation
    levels : (N,) int8
        Best DORI level per ground sample (:func:`ptz3d.dori.dori_levels`).
    requirements : RequirementReport
        How the cameras meet the scene's requirements (the implicit one without), reachable shares included.
    requirement_samples : tuple of (n_r,) int64
        Each requirement's sample numbers (``Problem.requirements.samples``).
    requirement_met : list of (n_r,) bool
        Which of them are met, or for a pedestrian requirement which pedestrians (``Problem.requirement_met``).
    """

    numbers: dict[str, Any]
    coverage: Any
    evaluation: Any
    levels: np.ndarray
    requirements: Any
    requirement_samples: tuple[np.ndarray, ...]
    requirement_met: list[np.ndarray]


def gather_report(site, cameras: Sequence[PTZCamera], method: str | None = None,
                  versions: dict[str, str] | None = None, plan: dict | None = None,
                  tours: Tours | None = None) -> ReportData:
    """Every number of the report, computed with the same functions as ``ptz3d evaluate``.

    Parameters
    ----------
    site : Site
    cameras : sequence of PTZCamera
        With the pan, tilt and zoom to report (the scene's, or a result's).
    method : str or None
        The method that chose them (a result's ``method``); None for the scene file's own.
    versions : dict or None
        Package versions (``ptz3d.files.results.versions``).
    plan : dict or None
        A result's ``plan`` section (``ptz3d plan``, :func:`ptz3d.cli.plan.plan_section`): the report
        gets a Placement section. Checked by :func:`read_plan_section` (a ValueError names the field).
    tours : Tours or None
        Preset tours of these cameras (:func:`ptz3d.files.tours.read_tours` of a ``tours.json``, checked
        against the scene there): the report gets a Tours section.

    Returns
    -------
    ReportData
        Its ``numbers``: ``scene``, ``samples``, ``method``, ``versions``; ``metrics``: the keys of
        ``ptz3d evaluate --json`` (``coverage``, ``overlap``, ``reachable``, ...);
        ``dori``: share of samples at each DORI level or better;
        ``requirements``, ``requirement_score``, ``requirements_implicit``: as
        ``evaluate --json`` (:meth:`ptz3d.control.Problem.site_scores`);
        ``cameras``: one row per camera (degrees, metres, ``covered`` samples);
        ``pedestrian_details``: as ``evaluate --json``; ``plan``: :func:`read_plan_section` of ``plan``, or None;
        ``tours``: ``tours`` as the JSON document of a tours.json (:func:`ptz3d.files.tours.tours_document`:
        degrees, an infinite gap null), or None.
    """
    from ptz3d.control import Problem
    from ptz3d.dori import dori_coverage, dori_distances, site_dori_levels
    from ptz3d.metrics import evaluate_coverage
    from ptz3d.reachable import reachable_share

    placement = None if plan is None else read_plan_section(plan)
    scene = site.scene.with_cameras(list(cameras))
    problem = Problem(site)
    cov = problem.coverage(scene.cameras)
    ev = evaluate_coverage(scene, site.grid, cov)
    # What Problem.site_scores gives evaluate --json, kept as its two records: the figure draws the requirements.
    reach = reachable_share(site, scene.cameras, cov)
    met = problem.requirement_met(scene.cameras, cov)
    required = problem.requirement_score(scene.cameras, reachable=True, met=met)
    levels = site_dori_levels(site, scene.cameras)
    metrics = {k: v for k, v in ev.to_dict().items() if k != "cameras"} | reach.to_dict()
    rows = []
    if scene.cameras:
        r, c = site.grid.cell_under(np.array([cam.position[:2] for cam in scene.cameras]))
    for i, (cam, ev_row) in enumerate(zip(scene.cameras, ev.cameras)):
        rows.append({
            "name": cam.name,
            "position": [float(v) for v in cam.position],
            "height": float(cam.position[2] - site.grid.height[r[i], c[i]]),  # above the ground under it
            "pan": ev_row["pan"], "tilt": ev_row["tilt"], "zoom": ev_row["zoom"],
            "hfov": math.degrees(cam.fov[0]),
            "dori": dori_distances(cam),
            "covered": ev_row["covered"],
            "panorama": cam.panorama is not None,
        })
    numbers = {"scene": scene.name, "samples": ev.samples, "rho_min": float(site.rho_min), "method": method, "versions": dict(versions or {}),
               "metrics": metrics, "dori": dori_coverage(levels)} | required.to_dict() | {
               "cameras": rows, "pedestrian_details": problem.pedestrian_details(scene.cameras), "plan": placement,
               "tours": None if tours is None else tours_document(tours)}
    return ReportData(numbers, cov, ev, levels, required, problem.requirements.samples, met)


class Report(NamedTuple):
    """What :func:`write_report` wrote: ``html`` (report.html), ``images`` (paths relative to it), the GL ``backend``."""

    html: Path
    images: tuple[str, ...]
    backend: str


def write_report(folder: str | Path, site, cameras: Sequence[PTZCamera], data: ReportData,
                 backend: str = "egl", status=None) -> Report:
    """Write ``report.html`` and ``images/*.png`` into ``folder`` (a staging folder: see ``ptz3d.files.output_set``).

    ``data`` is :func:`gather_report` of the same site and cameras.
    ``status(text)``, when given, is told what is being done. Raises
    :class:`~ptz3d.errors.RenderError` when no OpenGL platform renders.
    """
    from ptz3d import viz
    from ptz3d.files.atomic import atomic_write_text
    from ptz3d.render import render_views
    from ptz3d.render.views import render_overview

    say = status or (lambda text: None)
    folder = Path(folder)
    (folder / "images").mkdir(exist_ok=True)
    scene = site.scene.with_cameras(list(cameras))
    grid, cov, ev = site.grid, data.coverage, data.evaluation
    images: list[str] = []

    def figure(fig, name: str) -> str:
        viz.save_figure(fig, folder / "images" / name)
        images.append(f"images/{name}")
        return images[-1]

    say("drawing the maps...")
    top = render_overview(scene, site.mesh, backend=backend, grid=grid)
    overview = figure(viz.overview_figure(scene, top.color, top.extent, grid=grid, cov=cov,
                                          rho_min=site.rho_min), "overview.png")
    coverage = figure(viz.coverage_figure(scene, grid, cov, evaluation=ev), "coverage.png")
    dori = figure(viz.dori_figure(scene, grid, data.levels), "dori.png")
    required = figure(viz.requirements_figure(scene, grid, data.requirements, data.requirement_samples,
                                              data.requirement_met), "requirements.png")
    maps = {"overview": overview, "coverage": coverage, "dori": dori, "requirements": required}
    if data.numbers.get("plan") is not None:
        maps["plan"] = figure(viz.plan_curve_figure(data.numbers["plan"]), "plan-curve.png")
    say(f"rendering {len(scene.cameras)} camera views...")
    views = render_views(scene, scene.cameras, site.mesh, backend=backend, grid=grid) if scene.cameras else []
    shown: dict[str, tuple[str, str | None]] = {}
    for i, (cam, view) in enumerate(zip(scene.cameras, views)):
        # Image files by index, not by name: names are the scene author's, files are the report's.
        rendered = _save_view(view.color, folder, f"camera-{i + 1}-render.png", images)
        cut = None
        if cam.panorama is not None:
            from ptz3d.files.images import read_panorama
            from ptz3d.render.panorama import extract_view, pinhole_of

            pano = read_panorama(cam.panorama)
            cut = _save_view(extract_view(pano, pinhole_of(cam), yaw_offset=cam.pano_yaw_offset), folder,
                             f"camera-{i + 1}-panorama.png", images)
        shown[cam.name] = (rendered, cut)
    used = views[0].backend if views else top.backend
    page = report_html(data.numbers, maps, shown, used)
    path = folder / "report.html"
    atomic_write_text(path, page)
    return Report(path, tuple(images), used)


def _save_view(image: np.ndarray, folder: Path, name: str, images: list[str]) -> str:
    from PIL import Image

    from ptz3d.files.atomic import atomic_path

    im = Image.fromarray(np.ascontiguousarray(image[..., :3]))
    if im.width > VIEW_WIDTH:
        im = im.resize((VIEW_WIDTH, max(1, round(im.height * VIEW_WIDTH / im.width))), Image.LANCZOS)
    with atomic_path(folder / "images" / name) as tmp:
        im.save(tmp, format="PNG")
    images.append(f"images/{name}")
    return images[-1]


# --------------------------------------------------------------------------
# the HTML
# --------------------------------------------------------------------------

STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #222; margin: 2em auto;
       max-width: 60em; padding: 0 1em; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f2f2f2; } td.name, th.name { text-align: left; }
img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figure { margin: 0.6em 0; } figcaption { font-size: 0.85em; color: #555; }
.views { display: flex; flex-wrap: wrap; gap: 1em; } .views figure { flex: 1 1 18em; }
.camera { break-before: page; page-break-before: always; }
.muted { color: #666; font-size: 0.85em; }
@media print { body { margin: 0; max-width: none; } h2 { break-after: avoid; } figure, table { break-inside: avoid; } }
"""


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _pct(x: float) -> str:
    return f"{100.0 * x:.2f} %"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], names: int = 1) -> str:
    """An HTML table; the first ``names`` columns are left-aligned text. Cells are already escaped."""
    cls = lambda j: ' class="name"' if j < names else ""  # noqa: E731
    out = ["<table><tr>" + "".join(f"<th{cls(j)}>{h}</th>" for j, h in enumerate(head)) + "</tr>"]
    for row in rows:
        out.append("<tr>" + "".join(f"<td{cls(j)}>{v}</td>" for j, v in enumerate(row)) + "</tr>")
    return "\n".join(out + ["</table>"])


def report_html(numbers: dict[str, Any], maps: dict[str, str], views: dict[str, tuple[str, str | None]],
                backend: str = "") -> str:
    """The report's HTML: ``maps`` (overview, coverage, dori, requirements; plan, a plan's curve) and ``views``
    (camera name -> render, cut) are image paths."""
    m = numbers["metrics"]
    name = _e(numbers["scene"])
    method = numbers["method"]
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>ptz3d report: {name}</title><style>{STYLE}</style></head><body>",
             f"<h1>{name}</h1>",
             f"<p>{len(numbers['cameras'])} cameras, {numbers['samples']} ground samples. Pointing: "
             + (f"chosen by <b>{_e(method)}</b>" if method else "as the scene file sets it") + ".</p>"]
    rows = [("coverage", _pct(m["coverage"])), ("overlap", _pct(m["overlap"])),
            ("reachable", _pct(m["reachable"])), ("coverage of reachable", _pct(m["coverage_of_reachable"])),
            ("rho", f"{m['rho']:.4f}"), ("requirement score", f"{numbers['requirement_score']:.4f}")]
    if m["targets"]:
        rows += [("target coverage", _pct(m["target_coverage"])),
                 ("targets that succeed", f"{m['target_successes']} / {m['targets']}")]
    if m["pedestrians"]:
        rows += [("pedestrians covered", f"{_pct(m['pedestrian_coverage'])} of {m['pedestrians']}")]
    parts += ["<h2>Metrics</h2>", _table(("metric", "value"), rows)]
    parts += ["<h2>Site and coverage</h2>",
              f'<figure><img src="{_e(maps["overview"])}" alt="overview"><figcaption>The cameras over a top-down '
              "render: footprints (before occlusion), aim lines, cells covered once (green) and twice or more "
              "(orange).</figcaption></figure>",
              f'<figure><img src="{_e(maps["coverage"])}" alt="coverage map"><figcaption>Coverage map: each ground '
              f"sample uncovered, covered, or covered by two or more cameras (line of sight and "
              f"&ge; {numbers['rho_min']:g} px/m).</figcaption></figure>"]
    from ptz3d.dori import DORI_LEVELS

    dori_rows = [(_e(k), f"{v:g} px/m", _pct(numbers["dori"][k])) for k, v in DORI_LEVELS.items()]
    parts += ["<h2>DORI</h2>",
              f'<figure><img src="{_e(maps["dori"])}" alt="DORI map"><figcaption>The best EN 62676-4 level any '
              "camera reaches at each ground sample.</figcaption></figure>",
              _table(("level", "density", "samples at it or better"), dori_rows)]
    parts += requirements_html(numbers, maps.get("requirements"))
    cam_rows = []
    for c in numbers["cameras"]:
        x, y, z = c["position"]
        d = c["dori"]
        cam_rows.append((_e(c["name"]), f"{x:.2f}, {y:.2f}, {z:.2f}", f"{c['height']:.2f}", f"{c['pan']:.1f}",
                         f"{c['tilt']:.1f}", f"{c['zoom']:.2f}", f"{c['hfov']:.1f}",
                         *(f"{d[k]:.1f}" for k in DORI_LEVELS), str(c["covered"])))
    parts += ["<h2>Cameras</h2>",
              _table(("camera", "position x, y, z (m)", "height (m)", "pan (&deg;)", "tilt (&deg;)", "zoom",
                      "hfov (&deg;)", *(f"{_e(k)} (m)" for k in DORI_LEVELS), "samples covered"), cam_rows),
              '<p class="muted">Pan counter-clockwise from east, tilt below the horizon; hfov at the zoom shown; '
              "DORI columns: the distance out to which the camera reaches each level; height above the ground "
              "under the camera.</p>"]
    if numbers.get("plan") is not None:
        parts += placement_html(numbers["plan"], maps.get("plan"))
    if numbers.get("tours") is not None:
        parts += tours_html(numbers["tours"])
    peds = numbers["pedestrian_details"]
    if peds:
        ped_rows = [(_e(p["name"]), "yes" if p["covered"] else "no", _e(p["camera"] or "-"),
                     f"{p['q_pr']:.4f}", f"{p['q_pv']:.4f}", f"{p['q_p']:.4f}") for p in peds]
        parts += ["<h2>Pedestrians</h2>", _table(("pedestrian", "covered", "camera", "Q_pr", "Q_pv", "Q_p"),
                                                 ped_rows, names=3),
                  '<p class="muted">Each pedestrian in the camera that sees it best (highest Q_p, 2026 eq. 18-23), '
                  "as <code>ptz3d evaluate --json</code>'s <code>pedestrian_details</code>.</p>"]
    for c in numbers["cameras"]:
        rendered, cut = views.get(c["name"], (None, None))
        figs = []
        if rendered:
            figs.append(f'<figure><img src="{_e(rendered)}" alt="rendered view"><figcaption>rendered'
                        f"{' (' + _e(backend) + ')' if backend else ''}</figcaption></figure>")
        if cut:
            figs.append(f'<figure><img src="{_e(cut)}" alt="view cut from the panorama"><figcaption>cut from its '
                        "panorama</figcaption></figure>")
        parts += [f'<section class="camera"><h2>Camera {_e(c["name"])}</h2>',
                  f"<p>pan {c['pan']:.1f}&deg;, tilt {c['tilt']:.1f}&deg;, zoom {c['zoom']:.2f} "
                  f"(hfov {c['hfov']:.1f}&deg;); {c['covered']} samples covered.</p>",
                  '<div class="views">' + "".join(figs) + "</div></section>"]
    vers = numbers["versions"]
    parts += ['<section><h2>Method and versions</h2>',
              "<p>Coverage model: a ground sample is covered by a camera when it projects inside the image, the "
              "line of sight is not blocked by the scene mesh, and its pixel density (focal length in pixels over "
              f"the distance) is at least {numbers['rho_min']:g} px/m. Pointing: "
              + (f"<b>{_e(method)}</b>" if method else "the scene file's") + ".</p>",
              _table(("package", "version"), [(_e(k), _e(v)) for k, v in vers.items()]) if vers else "",
              "</section></body></html>\n"]
    return "\n".join(parts)


def requirements_html(numbers: dict[str, Any], figure: str | None = None) -> list[str]:
    """The "Operational requirements" section: the score, its map (``figure``, an image path) and one row per requirement.

    The rows are ``numbers["requirements"]`` (``evaluate --json``'s): name,
    level, px/m, weight, min share, area, share, reachable share, met.
    """
    reqs = numbers["requirements"]
    n_met = sum(r["met"] for r in reqs)
    if numbers["requirements_implicit"]:
        what = ("The scene names no <code>[[requirements]]</code>: the implicit one, every ground sample of the "
                f"ROI seen at {reqs[0]['px_per_m']:g} px/m (the coverage model's density), weighted as in rho.")
    else:
        what = f"{n_met} of {len(reqs)} requirements met."
    rows = []
    for r in reqs:
        area = f"{r['samples']} pedestrians" if r["area"] == "pedestrians" else f"{_e(r['area'])}, {r['samples']} samples"
        rows.append((_e(r["name"]), _e(r["level"] or "-"), f"{r['px_per_m']:g}", f"{r['weight']:g}",
                     _pct(r["min_share"]), area, _pct(r["share"]),
                     "-" if r["reachable"] is None else _pct(r["reachable"]), "&#x2713; met" if r["met"] else "&#x2717; not met"))
    parts = ["<h2>Operational requirements</h2>",
             f"<p>Requirement score <b>{numbers['requirement_score']:.4f}</b>. {what}</p>"]
    if figure:
        parts.append(f'<figure><img src="{_e(figure)}" alt="requirements map"><figcaption>Each zone outlined, its '
                     "samples met (green) or not (red) at its level; pedestrians of a pedestrian requirement "
                     "ringed, filled green when met.</figcaption></figure>")
    parts += [_table(("requirement", "level", "px/m", "weight", "min share", "area", "share", "reachable", "met"),
                     rows, names=2),
              '<p class="muted">A sample is met when some camera covers it at a pixel density (focal length in '
              "pixels over the distance) of at least the level's; a pedestrian when its whole box is in some "
              "camera's image, in sight, at least that many pixels per metre of its height. Share: the part of the "
              "area met; reachable: the part some camera could meet at some pan, tilt and zoom. The score is "
              "&sum; w min(share / min share, 1) / &sum; w, as <code>ptz3d evaluate --json</code>'s "
              "<code>requirement_score</code>.</p>"]
    return parts


# --------------------------------------------------------------------------
# the placement (a plan's result)
# --------------------------------------------------------------------------

MOUNT_SOURCES = {"scene": "the scene's <code>[[mounts]]</code> and its cameras' places",
                 "auto": "automatic mounts (poles on open ground, wall brackets, roof edges)",
                 "both": "the scene's <code>[[mounts]]</code> and cameras, and automatic mounts"}


def placement_html(plan: dict[str, Any], figure: str | None = None) -> list[str]:
    """The "Placement" section: the goal, the curve (``figure``, an image path), the knee and the chosen point,
    the chosen mounts, the unused candidates (the first :data:`UNUSED_MOUNT_ROWS`) and the removable cameras.

    ``plan`` is :func:`read_plan_section`' (every name in it is escaped here).
    """
    from ptz3d.placement import Goal

    kind, value = plan["goal"]["kind"], plan["goal"]["value"]
    source = MOUNT_SOURCES.get(plan["mounts_source"], _e(plan["mounts_source"]))
    parts = ["<h2>Placement</h2>",
             f"<p>Goal: <b>{_e(Goal(**{kind: value}).describe())}</b>, chosen by <code>ptz3d plan</code> from "
             f"{plan['candidates']} candidates (a mount and a camera model each) on {plan['mounts']} mounts: "
             f"{source}.</p>"]
    if figure:
        parts.append(f'<figure><img src="{_e(figure)}" alt="placement curve"><figcaption>The best requirement score '
                     f"found for each {'total cost' if kind == 'budget' else 'number of cameras'}; the knee (square), "
                     "the chosen point (star) and, dotted, the ceiling: what all the candidates together could "
                     "reach.</figcaption></figure>")
    n = plan["cameras"]
    chose = (f"The plan chose <b>{n} camera{'s' if n != 1 else ''}</b>, total cost {plan['cost']:g}, requirement "
             f"score <b>{plan['score']:.4f}</b> (the candidates' ceiling: {plan['ceiling']:.4f}).")
    knee = next((p for p in plan["curve"] if p["cameras"] == plan["knee"]), None)
    if knee is None:
        bend = " The curve has no knee (under three points, or no bend)."
    else:
        here = ": the chosen point" if knee["cameras"] == n else ""
        bend = (f" The knee of the curve, past which each camera adds less, is at {knee['cameras']} cameras "
                f"(cost {knee['cost']:g}, score {knee['score']:.4f}){here}.")
    parts.append(f"<p>{chose}{bend}</p>")
    rows = [(_e(c["name"]), _e(c["mount"]), _e(c["kind"]), _e(c["model"]), f"{c['cost']:g}", f"{c['pan']:.1f}",
             f"{c['tilt']:.1f}", f"{c['zoom']:.2f}") for c in plan["chosen"]]
    parts += ["<h3>Chosen mounts</h3>",
              _table(("camera", "mount", "kind", "model", "cost", "pan (&deg;)", "tilt (&deg;)", "zoom"), rows, names=4),
              '<p class="muted">Kind: scene, a <code>[[mounts]]</code> entry; camera, where a scene camera stands; '
              "pole, wall, roof: an automatic mount. Cost: the mount's plus the model's; an installed camera costs nothing.</p>"]
    unused = plan["unused"]
    if unused:
        rows = [(_e(m["name"]), _e(m["kind"]), ", ".join(f"{v:.2f}" for v in m["position"]))
                for m in unused[:UNUSED_MOUNT_ROWS]]
        parts += [f"<h3>Unused candidates ({len(unused)})</h3>",
                  _table(("mount", "kind", "position x, y, z (m)"), rows, names=2)]
        if len(unused) > UNUSED_MOUNT_ROWS:
            parts.append(f'<p class="muted">and {len(unused) - UNUSED_MOUNT_ROWS} more.</p>')
    if plan["removable"]:
        parts.append("<p>Removable: the scene's cameras the plan does not keep, "
                     f"<b>{', '.join(_e(name) for name in plan['removable'])}</b>.</p>")
    return parts


# --------------------------------------------------------------------------
# the preset tours (a patrol's tours.json)
# --------------------------------------------------------------------------

def _seconds(value: float | None) -> str:
    """A revisit gap as the Tours section writes it: seconds, or "never" for an infinite one (null in tours.json)."""
    return "never" if value is None else f"{value:.1f}"


def tours_html(tours: dict[str, Any]) -> list[str]:
    """The "Tours" section: the cycle, one table per camera of its stops (pan, tilt, zoom, dwell, move) and the
    requirements over the cycle (time share, seen per cycle, revisit gaps: median, p95, max).

    ``tours`` is the document of a tours.json (:func:`ptz3d.files.tours.tours_document`: degrees, seconds, a gap of
    null never ends); every name in it is escaped here.
    """
    cycle = tours["cycle_s"]
    cams = tours["cameras"]
    stops = sum(len(c["stops"]) for c in cams)
    still = [c["name"] for c in cams if len(c["stops"]) == 1]
    parts = ["<h2>Tours</h2>",
             f"<p>Preset tours of {len(cams)} camera{'s' if len(cams) != 1 else ''} over a <b>{cycle:g} s</b> cycle, "
             f"{stops} stops in all"
             + (f"; {', '.join(_e(n) for n in still)} hold{'s' if len(still) == 1 else ''} still (one stop)" if still else "")
             + ". Every tour starts at its stop 1 at t = 0, holds each stop its dwell, then moves to the next (the "
             "last back to the first), so the network's view repeats every cycle. While a camera moves it is counted "
             "as seeing nothing.</p>"]
    for c in cams:
        rows = [(str(j + 1), f"{s['pan']:.1f}", f"{s['tilt']:.1f}", f"{s['zoom']:.2f}", f"{s['dwell_s']:.1f}",
                 f"{s['move_s']:.2f}") for j, s in enumerate(c["stops"])]
        total = sum(s["dwell_s"] + s["move_s"] for s in c["stops"])
        parts += [f"<h3>Camera {_e(c['name'])}</h3>",
                  _table(("stop", "pan (&deg;)", "tilt (&deg;)", "zoom", "dwell (s)", "move (s)"), rows),
                  f'<p class="muted">{len(c["stops"])} stop{"s" if len(c["stops"]) != 1 else ""}, '
                  f"{total:.1f} s of dwells and moves in the {cycle:g} s cycle.</p>"]
    reqs = tours["requirements"]
    if not reqs:
        parts.append("<p>The tours file gives no requirement's shares (run <code>ptz3d patrol</code> to score them).</p>")
        return parts
    rows = []
    for r in reqs:
        gap = r["gap_s"]
        gaps = ("no reachable sample", "-", "-") if gap is None else tuple(_seconds(gap[k]) for k in ("median", "p95", "max"))
        rows.append((_e(r["name"]), _pct(r["time_share"]), _pct(r["seen_per_cycle"]), *gaps))
    parts += ["<h3>Requirements over the cycle</h3>",
              _table(("requirement", "time share", "seen per cycle", "gap median (s)", "gap p95 (s)", "gap max (s)"), rows),
              '<p class="muted">Time share: the part of the requirement met, averaged over the cycle; seen per cycle: '
              "the part met at some time in it; gaps: over the samples some camera could meet at some pose, the "
              "longest time each goes unmet, going round the cycle (median, 95th percentile and largest); never: some "
              "such sample is met at no time of the cycle.</p>"]
    return parts


# --------------------------------------------------------------------------
# the PDF
# --------------------------------------------------------------------------

def find_browser() -> str | None:
    """A headless-capable Chromium on PATH (:data:`BROWSERS`), or None."""
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    return None


def print_pdf(html_path: str | Path, pdf_path: str | Path, browser: str,
              timeout: float = PDF_TIMEOUT_S) -> str | None:
    """Print ``html_path`` to ``pdf_path`` with headless ``browser``; None on success, else why not (one line)."""
    html_path, pdf_path = Path(html_path).resolve(), Path(pdf_path).resolve()
    cmd = [browser, "--headless", "--disable-gpu", "--no-sandbox", "--no-pdf-header-footer",
           "--print-to-pdf-no-header", f"--print-to-pdf={pdf_path}", html_path.as_uri()]
    env = os.environ | {"HOME": os.environ.get("HOME", str(html_path.parent))}
    try:
        done = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return f"{browser} did not print within {timeout:g} s"
    except OSError as err:
        return f"{browser} did not start ({err.strerror or err})"
    if done.returncode != 0 or not pdf_path.is_file() or pdf_path.stat().st_size == 0:
        tail = done.stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
        return f"{browser} exited with {done.returncode} and no PDF ({tail[0][:200]})"
    return None
