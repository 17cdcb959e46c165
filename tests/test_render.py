"""Offscreen rendering agrees with the camera model and the raycaster (marked slow: OpenGL)."""

import numpy as np
import pytest

from ptz3d.camera import PTZCamera, project_points, unproject_pixels
from ptz3d.raycast import raycasting_scene
from ptz3d.site import scene_mesh
from ptz3d.render import render_views
from ptz3d.render.views import render_mesh
from ptz3d.scene import Building, Scene

pytestmark = pytest.mark.slow


def test_depth_back_projects_onto_the_mesh_where_a_raycast_hits():
    cam = PTZCamera("C1", (5.0, 20.0, 10.0), resolution=(320, 240)).aimed_at(np.array([30.0, 20.0, 0.0]))
    scene = Scene("r", (60.0, 40.0), 1.0, buildings=(Building((35.0, 10.0), (6.0, 20.0, 12.0)),), cameras=(cam,))
    view = render_views(scene, [cam], scene_mesh(scene), depth=True)[0]
    assert view.color.shape == (240, 320, 3) and view.backend in ("egl", "osmesa")
    v, u = np.mgrid[4:240:8, 4:320:8]
    uv = np.column_stack([u.ravel() + 0.5, v.ravel() + 0.5])
    d = view.depth[v.ravel(), u.ravel()]
    ok = np.isfinite(d)
    assert ok.mean() > 0.5
    world = unproject_pixels(uv[ok], d[ok], cam)
    # The raycaster's first hit along each pixel ray, on the same geometry (through ptz3d.raycast,
    # which loads libusb before open3d where the system has none).
    from ptz3d.raycast import first_hits

    rc = raycasting_scene(render_mesh(scene, scene_mesh(scene)))
    dirs = world - cam.center
    dist = np.linalg.norm(dirs, axis=1)
    hit = first_hits(rc, cam.center, dirs / dist[:, None])
    agree = np.abs(hit - dist) <= 0.01 * dist
    # Within 1 % of range, but for the odd pixel on a silhouette edge, where the
    # rasteriser and the ray can fall on different sides.
    assert agree.mean() >= 0.99


def test_a_box_spans_the_predicted_pixels():
    # A 2 m wide, 3 m tall box 20 m in front of a horizontal camera against the sky.
    cam = PTZCamera("C1", (0.0, 20.0, 1.5), tilt=0.0, resolution=(640, 480))
    box = Building((19.0, 19.0), (2.0, 2.0, 3.0))
    scene = Scene("b", (40.0, 40.0), 1.0, buildings=(box,), cameras=(cam,), mesh=None)
    view = render_views(scene, [cam], scene_mesh(scene), depth=True)[0]
    # The front face x = 19: its corners project to these pixels.
    corners = np.array([[19.0, 21.0, 3.0], [19.0, 19.0, 0.0]])
    (u0, v0), (u1, v1) = project_points(corners, cam).uv
    # Above the box's bottom edge nothing but the box lies at 19 m (the ground meets it there).
    box_px = np.isfinite(view.depth) & (np.abs(view.depth - 19.0) < 1e-2)
    box_px[int(np.floor(v1)) - 2:] = False
    rows, cols = np.nonzero(box_px)
    assert abs(cols.min() - u0) <= 1.0 and abs(cols.max() + 1 - u1) <= 1.0
    assert abs(rows.min() - v0) <= 1.0


def test_render_cli_writes_one_png_and_depth_per_camera(tmp_path, capsys):
    from pathlib import Path

    from ptz3d.cli import main

    asset = Path(__file__).resolve().parents[1] / "assets" / "intersection.toml"
    assert main(["solve", str(asset), "--method", "pq-vpf", "--iterations", "3", "-o", str(tmp_path / "solved")]) == 0
    out = tmp_path / "views"
    assert main(["render", str(asset), "--result", str(tmp_path / "solved" / "result.json"), "-o", str(out), "--depth"]) == 0
    assert "rendered 4 views with" in capsys.readouterr().out
    for name in ("C1", "C2", "C3", "C4"):
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
        d = np.load(out / f"{name}.depth.npy")
        assert d.shape == (960, 1280) and d.dtype == np.float32 and np.isfinite(d).any()
    # A result that is not one: one line, exit 2, nothing written.
    (tmp_path / "bad.json").write_text("{}")
    assert main(["render", str(asset), "--result", str(tmp_path / "bad.json"), "-o", str(tmp_path / "never")]) == 2
    assert not (tmp_path / "never").exists()


def test_rendered_ground_footprint_matches_the_camera_model():
    # Per pixel: where the camera model says the pixel's ray meets the ROI's ground,
    # against where the render drew ground at that depth. IoU >= 0.98 (one projection).
    cam = PTZCamera("C1", (10.0, 15.0, 8.0), resolution=(400, 300)).aimed_at(np.array([25.0, 22.0, 0.0]))
    scene = Scene("f", (60.0, 40.0), 0.5, cameras=(cam,))
    view = render_views(scene, [cam], None, depth=True)[0]
    v, u = np.mgrid[0:300, 0:400]
    uv = np.column_stack([u.ravel() + 0.5, v.ravel() + 0.5])
    at_one = unproject_pixels(uv, np.ones(len(uv)), cam)       # each pixel's ray at depth 1
    dz = at_one[:, 2] - cam.center[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dz < 0, -cam.center[2] / dz, np.inf)       # axis depth where it meets z = 0
    hit = cam.center + (at_one - cam.center) * t[:, None]
    model = np.isfinite(t) & (hit[:, 0] >= 0) & (hit[:, 0] <= 60) & (hit[:, 1] >= 0) & (hit[:, 1] <= 40)
    d = view.depth.ravel()
    rendered = np.isfinite(d) & (np.abs(d - t) <= 0.01 * t)
    iou = (model & rendered).sum() / (model | rendered).sum()
    assert model.sum() > 20000 and iou >= 0.98


def test_segmentation_labels_ground_buildings_and_pedestrians():
    from ptz3d.render.views import LABELS
    from ptz3d.scene import Pedestrian

    cam = PTZCamera("C1", (0.0, 20.0, 1.5), tilt=0.0, resolution=(320, 240))
    scene = Scene("s", (40.0, 40.0), 1.0, buildings=(Building((25.0, 10.0), (2.0, 20.0, 6.0)),),
                  pedestrians=(Pedestrian("P1", (10.0, 20.0)),), cameras=(cam,))
    view = render_views(scene, [cam], scene_mesh(scene), depth=True, segmentation=True)[0]
    seg = view.segmentation
    assert seg.dtype == np.uint8 and set(np.unique(seg)) == {0, 1, 2, 3}
    # The pedestrian stands on the optical axis 10 m ahead: its box spans
    # 0.4 m x 1.8 m, i.e. about 11 x 50 px at f = 277 px, centred on column 160.
    rows, cols = np.nonzero(seg == LABELS["pedestrian"])
    assert abs(cols.mean() - 160) < 1.5 and abs((cols.max() - cols.min() + 1) - 0.4 * cam.focal_px / 9.8) <= 2
    # Sky above the horizon where no building stands; ground below it.
    assert seg[0, 0] == 0 and seg[-1, 0] == LABELS["ground"]
    # Labels agree with depth (nothing hit where the label is 0) but for a few
    # pixels on silhouette edges, where the two passes may rasterise differently.
    assert ((seg == 0) != np.isnan(view.depth)).mean() < 1e-3


def test_overview_puts_a_building_where_its_footprint_is():
    # Orthographic from above at 10 px/m over a 40 m x 30 m ROI, north up: the
    # building's roof spans columns 10*x and rows 10*(30 - y), exactly.
    from ptz3d.render.views import render_overview

    scene = Scene("o", (40.0, 30.0), 1.0, buildings=(Building((10.0, 5.0), (8.0, 6.0, 5.0)),))
    top = render_overview(scene, scene_mesh(scene), pixels_per_metre=10.0)
    assert top.color.shape == (300, 400, 3) and top.extent == (0.0, 40.0, 0.0, 30.0)
    rgb = top.color.astype(int)
    reddish = rgb[..., 0] - rgb[..., 2] > 30  # building colour; the ground is grey
    rows, cols = np.nonzero(reddish)
    assert abs(cols.min() - 100) <= 1 and abs(cols.max() + 1 - 180) <= 1
    assert abs(rows.min() - 190) <= 1 and abs(rows.max() + 1 - 250) <= 1


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return float(10 * np.log10(255.0 ** 2 / mse))


def test_view_extracted_from_a_rendered_panorama_matches_the_direct_render():
    """Round trip: pyrender's own view of a camera, and the same PTZ cut from the
    panorama rendered at its position, agree at PSNR >= 25 dB (also straight up
    and down, where the cube map's top and bottom faces meet the sides)."""
    import dataclasses
    from pathlib import Path

    from ptz3d.files.scene_file import read_scene
    from ptz3d.render.panorama import extract_view, pinhole_of
    from ptz3d.render.views import render_panorama

    scene = read_scene(Path(__file__).resolve().parents[1] / "assets" / "intersection.toml")
    mesh = scene_mesh(scene)
    cam = dataclasses.replace(scene.cameras[0], resolution=(480, 360), pano_yaw_offset=np.radians(30.0),
                              tilt_range=(-np.pi / 2, np.pi / 2))
    pano = render_panorama(scene, cam, mesh, width=2048)
    assert pano.color.shape == (1024, 2048, 3) and pano.yaw_offset == cam.pano_yaw_offset
    settings = [(cam.pan, cam.tilt, 1.0), (cam.pan + 1.0, 0.6, 2.0), (np.radians(200.0), -0.3, 1.0),
                (0.3, np.pi / 2, 1.0), (2.0, -np.pi / 2 + 0.01, 1.0)]
    for pan, tilt, zoom in settings:
        view_cam = cam.with_ptz(pan=pan % (2 * np.pi), tilt=tilt, zoom=zoom)
        direct = render_views(scene, [view_cam], mesh)[0].color
        cut = extract_view(pano.color, pinhole_of(view_cam), yaw_offset=pano.yaw_offset)
        assert psnr(direct, cut) >= 25.0, (pan, tilt, zoom, psnr(direct, cut))
