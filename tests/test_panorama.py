"""Equirectangular panoramas against truths derived by hand (module header of ptz3d.render.panorama)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from ptz3d.camera import PTZCamera, project_points, rotation
from ptz3d.render import panorama
from ptz3d.render.panorama import (
    Pinhole,
    e2p_kwargs,
    equirect_coords,
    equirect_directions,
    extract_view,
    extract_views,
    perspective_map,
    pinhole,
    pinhole_of,
    sample_equirect,
    stitch,
)

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
REAL_PANOS = ("pannellum_examplepano.jpg", "py360convert_demo_equirec.png", "py360convert_example_input_2019.jpg")


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)
    return float("inf") if mse == 0 else float(10 * np.log10(255.0 ** 2 / mse))


def ramp_pano(W: int, H: int) -> np.ndarray:
    """(H, W, 2) float64 whose value is the continuous coordinate (x, y) of each pixel centre.

    Bilinear interpolation reproduces a linear ramp exactly, so a view of it
    reads off where each of its pixels sampled (away from the wrap at x = 0).
    """
    rows, cols = np.mgrid[0:H, 0:W]
    return np.dstack([cols + 0.5, rows + 0.5]).astype(np.float64)


def smooth_pano(W: int, yaw: float = 0.0) -> np.ndarray:
    """(W/2, W, 3) uint8, a smooth function of the world direction: 127.5 + 120 * (d . a_k)."""
    return np.round(smooth_colour(equirect_directions((W, W // 2), yaw))).astype(np.uint8)


def smooth_colour(d: np.ndarray) -> np.ndarray:
    axes = np.array([[0.6, 0.8, 0.0], [-0.48, 0.36, 0.8], [0.64, -0.48, 0.6]])  # unit rows
    return 127.5 + 120.0 * (d @ axes.T)


def expected_xy(pan: float, tilt: float, W: int, H: int, yaw: float) -> tuple[float, float]:
    """Hand inversion of pan(x) = yaw - 2 pi (x - W/2)/W and elevation(y) = pi/2 - pi y/H, elevation = -tilt."""
    x = (W / 2 - (pan - yaw) * W / (2 * math.pi)) % W
    y = (math.pi / 2 + tilt) * H / math.pi
    return x, y


# --------------------------------------------------------------------------
# 1. conventions
# --------------------------------------------------------------------------

@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_centre_pixel_looks_at_yaw_offset_on_the_horizon(yaw):
    # W = 65, H = 33 (2:1 within one pixel): column 32 and row 16 have their
    # centres exactly at x = W/2 and y = H/2.
    d = equirect_directions((65, 33), yaw)
    assert d.shape == (33, 65, 3)
    np.testing.assert_allclose(d[16, 32], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-12)
    # Top rows point up, bottom rows down; one column to the right turns
    # clockwise (pan decreases) by 2 pi / W.
    assert (d[0, :, 2] > 0.99).all() and (d[-1, :, 2] < -0.99).all()
    pan_right = math.atan2(d[16, 33, 1], d[16, 33, 0])
    assert (pan_right - yaw + math.pi) % (2 * math.pi) - math.pi == pytest.approx(-2 * math.pi / 65, abs=1e-12)


def test_directions_are_the_camera_models_forward_axes():
    W, H, yaw = 24, 12, 0.4
    d = equirect_directions((W, H), yaw)
    for r, c in [(0, 0), (3, 7), (6, 12), (11, 23)]:
        pan = yaw - 2 * math.pi * (c + 0.5 - W / 2) / W
        elev = math.pi / 2 - math.pi * (r + 0.5) / H
        np.testing.assert_allclose(d[r, c], rotation(pan, -elev)[:, 2], atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 1.0, math.pi, -0.3])
def test_coords_round_trip_to_pixel_centres(yaw):
    W, H = 128, 64
    x, y = equirect_coords(equirect_directions((W, H), yaw), (W, H), yaw)
    rows, cols = np.mgrid[0:H, 0:W]
    # Tolerance 1e-3 px; x wraps, so compare on the circle.
    dx = (x - (cols + 0.5) + W / 2) % W - W / 2
    assert np.abs(dx).max() < 1e-3 and np.abs(y - (rows + 0.5)).max() < 1e-3
    assert (x >= 0).all() and (x < W).all()


@pytest.mark.parametrize("pan, tilt, yaw", [(0.0, 0.0, 0.0), (0.5, 0.3, 0.0), (2.0, -0.4, 1.0), (-1.0, 1.2, 0.2),
                                            (4.0, 0.0, -1.5)])
def test_view_centre_samples_the_expected_pano_location(pan, tilt, yaw):
    W, H = 256, 128
    view = pinhole(pan, tilt, zoom=2.0, size=(41, 31))  # odd: the centre pixel is on the optical axis
    got = extract_view(ramp_pano(W, H), view, yaw)[15, 20]
    x, y = expected_xy(pan, tilt, W, H, yaw)
    assert abs(got[0] - x) <= 0.5 and abs(got[1] - y) <= 0.5


def test_pinhole_matches_the_camera_record():
    cam = PTZCamera("C", (0.0, 0.0, 5.0), pan=1.0, tilt=0.4, zoom=3.0, resolution=(320, 240))
    a, b = pinhole_of(cam), pinhole(1.0, 0.4, 3.0, size=(320, 240))
    np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-15)
    assert a.focal_px == pytest.approx(b.focal_px, rel=1e-15) and a.size == b.size == (320, 240)


def test_sample_equirect_weights_by_hand_wrap_and_clamp():
    # A 4 x 8 grey pano, value = 10 * row + column.
    pano = (10 * np.arange(4)[:, None] + np.arange(8)[None, :]).astype(np.float32)
    # (1, 1) is the corner of pixels (0, 0), (0, 1), (1, 0), (1, 1): their mean 5.5.
    # x = 0.25 lies a quarter pixel left of column 0's centre: 0.25 of column 7, 0.75 of column 0.
    # y = 0.2 lies above row 0's centre: rows clamp, so row 0 alone.
    got = sample_equirect(pano, np.array([1.0, 0.25, 3.5]), np.array([1.0, 2.5, 0.2]))
    np.testing.assert_allclose(got, [5.5, 20 + 0.25 * 7 + 0.75 * 0, 3.0], atol=1e-6)
    assert got.dtype == np.float32
    # uint8 rounds to nearest, 3-D keeps its channels, map_x is taken modulo W.
    rgb = np.dstack([pano, pano + 1, pano + 2]).astype(np.uint8)
    out = sample_equirect(rgb, np.array([[1.0, 1.0 + 8.0]]), np.array([[1.0, 1.0]]))
    assert out.dtype == np.uint8 and out.shape == (1, 2, 3)
    np.testing.assert_array_equal(out[0], [[6, 7, 8], [6, 7, 8]])  # 5.5 -> 6 (half up)


# --------------------------------------------------------------------------
# 2. the seam
# --------------------------------------------------------------------------

def test_view_across_the_seam_equals_the_rolled_panorama():
    rng = np.random.default_rng(0)
    W, H, yaw = 256, 128, 0.3
    pano = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)  # texture: any seam error shows
    # x = 0 / W looks at pan = yaw + pi; this view straddles it.
    view = pinhole(yaw + math.pi + 0.05, 0.2, zoom=1.0, size=(80, 60))
    mx, _ = perspective_map((W, H), view, yaw)
    assert mx.min() < 5 and mx.max() > W - 5
    a = extract_view(pano, view, yaw)
    # np.roll by W/2 moves column c to c + W/2: the same world direction when the yaw turns by pi.
    b = extract_view(np.roll(pano, W // 2, axis=1), view, yaw + math.pi)
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


def test_no_seam_in_a_smooth_panorama():
    W, yaw = 256, 0.3
    view = pinhole(yaw + math.pi, 0.1, zoom=1.0, hfov=math.radians(90), size=(120, 90))
    got = extract_view(smooth_pano(W, yaw), view, yaw).astype(float)
    # Truth: the colour function at each pixel's ray, camera frame (u - w/2, v - h/2, f).
    v, u = np.mgrid[0:90, 0:120] + 0.5
    rays = np.stack([u - 60, v - 45, np.full(u.shape, view.focal_px)], axis=-1) @ view.rotation.T
    want = smooth_colour(rays / np.linalg.norm(rays, axis=-1, keepdims=True))
    err = np.abs(got - want)
    # Bilinear on a 1.4 px/deg pano plus uint8 rounding: <= 1.5 grey levels
    # everywhere, the columns where x wraps (about 60, the image centre) included.
    assert err.max() <= 1.5
    assert err[:, 55:66].max() <= 1.5


# --------------------------------------------------------------------------
# 3. any aspect ratio
# --------------------------------------------------------------------------

@pytest.mark.parametrize("size", [(640, 200), (200, 640), (641, 201), (201, 641)])
def test_any_aspect_ratio(size):
    W, H, pan, tilt, yaw = 256, 128, 1.0, 0.5, 0.2
    w, h = size
    view = pinhole(pan, tilt, zoom=1.0, size=size)
    img = extract_view(ramp_pano(W, H), view, yaw)
    assert img.shape == (h, w, 2)
    # The optical axis is at (w/2, h/2): the mean of the 1, 2 or 4 central pixels.
    centre = img[(h - 1) // 2:h // 2 + 1, (w - 1) // 2:w // 2 + 1].reshape(-1, 2).mean(axis=0)
    x, y = expected_xy(pan, tilt, W, H, yaw)
    assert abs(centre[0] - x) <= 0.5 and abs(centre[1] - y) <= 0.5
    # A corner pixel: its ray ((0.5 - w/2)/f, (0.5 - h/2)/f, 1) through the hand formulae.
    ray = view.rotation @ np.array([(0.5 - w / 2) / view.focal_px, (0.5 - h / 2) / view.focal_px, 1.0])
    p = math.atan2(ray[1], ray[0])
    e = math.atan2(ray[2], math.hypot(ray[0], ray[1]))
    x0, y0 = expected_xy(p, -e, W, H, yaw)
    assert abs(img[0, 0, 0] - x0) <= 0.01 and abs(img[0, 0, 1] - y0) <= 0.01


# --------------------------------------------------------------------------
# 4. batch
# --------------------------------------------------------------------------

def test_batch_equals_singles_exactly():
    rng = np.random.default_rng(1)
    pano = rng.integers(0, 256, size=(256, 512, 3), dtype=np.uint8)
    views = [pinhole(p, t, z, size=s) for p, t, z, s in
             [(0.1, 0.0, 1.0, (320, 240)), (3.2, 0.5, 2.0, (200, 300)), (5.0, -0.3, 3.0, (320, 240)),
              (1.5, 1.5, 1.0, (64, 48)), (2.0, -1.2, 1.5, (300, 300))]]
    batch = extract_views(pano, views, 0.4)
    panorama.clear_caches()
    for img, view in zip(batch, views):
        single = extract_view(pano, view, 0.4)
        assert single.shape == img.shape and np.array_equal(single, img)
    # 2-D panoramas too.
    grey = pano[..., 0]
    assert all(np.array_equal(a, extract_view(grey, v)) for a, v in zip(extract_views(grey, views), views))


# --------------------------------------------------------------------------
# 5. against py360convert
# --------------------------------------------------------------------------

def by_hand_e2p_args(pan: float, tilt: float, view: Pinhole, yaw: float) -> dict:
    """The verified mapping: u_deg = degrees(yaw - pan), v_deg = -degrees(tilt); fov for
    py360convert's grid, whose edge pixel centres (not edges) lie on the fov edge."""
    w, h = view.size
    f = view.focal_px
    return {"fov_deg": (math.degrees(2 * math.atan((w - 1) / (2 * f))), math.degrees(2 * math.atan((h - 1) / (2 * f)))),
            "u_deg": (math.degrees(yaw - pan) + 180) % 360 - 180, "v_deg": -math.degrees(tilt), "out_hw": (h, w)}


SETTINGS = [(0.3, 0.2, 1.0), (math.pi + 0.05, 0.0, 1.5), (4.0, 0.8, 2.0), (1.0, -0.3, 3.0), (2.5, 1.2, 1.0)]


@pytest.mark.parametrize("yaw", [0.0, 0.6])
def test_py360convert_samples_where_perspective_map_says(yaw):
    py360convert = pytest.importorskip("py360convert")
    W, H = 512, 256
    ramp = ramp_pano(W, H)
    for pan, tilt, zoom in SETTINGS:
        view = pinhole(pan, tilt, zoom, size=(65, 49))
        kw = by_hand_e2p_args(pan, tilt, view, yaw)
        got = e2p_kwargs(view, yaw)
        assert got["out_hw"] == kw["out_hw"] and got["fov_deg"] == pytest.approx(kw["fov_deg"], abs=1e-9)
        assert (got["u_deg"] - kw["u_deg"] + 180) % 360 - 180 == pytest.approx(0, abs=1e-9)
        assert got["v_deg"] == pytest.approx(kw["v_deg"], abs=1e-9)
        peer = py360convert.e2p(ramp, mode="bilinear", **kw)
        mx, my = perspective_map((W, H), view, yaw)
        # Away from the wrap and the poles (where the two pad differently) the
        # ramp reads off the sampling coordinate: equal within 1e-2 px, or 1/32 px
        # when py360convert samples with OpenCV's remap (5 fractional bits).
        tol = 1.0 / 32.0 if importlib.util.find_spec("cv2") else 1e-2
        ok = (mx > 2) & (mx < W - 2) & (my > 2) & (my < H - 2)
        assert ok.mean() > 0.5
        assert np.abs(peer[..., 0] - mx)[ok].max() < tol and np.abs(peer[..., 1] - my)[ok].max() < tol


@pytest.mark.realdata
@pytest.mark.parametrize("name", REAL_PANOS)
def test_psnr_against_py360convert_on_real_panoramas(name):
    py360convert = pytest.importorskip("py360convert")
    path = REALDATA / name
    if not path.is_file():
        pytest.skip(f"real panorama not found at {path}")
    from PIL import Image

    pano = np.asarray(Image.open(path).convert("RGB"))
    yaw = 0.0
    for pan, tilt, zoom in SETTINGS:  # the second straddles the seam (pan = yaw + pi)
        view = pinhole(pan, tilt, zoom, size=(480, 360))
        ours = extract_view(pano, view, yaw)
        peer = py360convert.e2p(pano, mode="bilinear", **by_hand_e2p_args(pan, tilt, view, yaw))
        assert ours.shape == peer.shape and psnr(ours, peer) >= 35.0, (name, pan, tilt, zoom, psnr(ours, peer))


# --------------------------------------------------------------------------
# 6. stitch
# --------------------------------------------------------------------------

def analytic_union(views, W, H, yaw):
    """Pano pixels whose centre projects into some image in front of its camera (camera.project_points)."""
    d = equirect_directions((W, H), yaw).reshape(-1, 3)
    union = np.zeros(len(d), bool)
    for v in views:
        w, h = v.size
        pan = math.atan2(v.rotation[0, 0], -v.rotation[1, 0])
        tilt = -math.asin(v.rotation[2, 2])
        cam = PTZCamera("c", (0.0, 0.0, 0.0), pan=pan, tilt=tilt, resolution=(w, h),
                        hfov=2 * math.atan(w / (2 * v.focal_px)), tilt_range=(-math.pi / 2, math.pi / 2))
        proj = project_points(d, cam)
        u, vv = proj.uv[:, 0], proj.uv[:, 1]
        union |= (proj.depth > 0) & (u >= 0) & (u <= w) & (vv >= 0) & (vv <= h)
    return union.reshape(H, W)


def one_pixel_border(mask):
    """Pixels within one pixel (8-neighbourhood, columns wrapping) of the mask's boundary."""
    from scipy import ndimage

    padded = np.pad(mask, ((0, 0), (1, 1)), mode="wrap")
    grown = ndimage.binary_dilation(padded, np.ones((3, 3), bool))[:, 1:-1]
    shrunk = ndimage.binary_erosion(padded, np.ones((3, 3), bool), border_value=1)[:, 1:-1]
    return grown & ~shrunk


def test_stitch_reproduces_the_covered_part_and_marks_the_rest():
    W, H, yaw = 256, 128, 0.5
    pano = smooth_pano(W, yaw)
    views = [pinhole(0.0, 0.0, 1.0, math.radians(90), (200, 150)),
             pinhole(1.2, 0.3, 1.0, math.radians(80), (160, 160)),
             pinhole(math.pi, -0.6, 1.5, math.radians(90), (240, 120))]
    images = extract_views(pano, views, yaw)
    out, covered = stitch(images, views, (W, H), yaw)
    assert out.shape == (H, W, 3) and out.dtype == np.uint8 and covered.dtype == bool
    assert 0.1 < covered.mean() < 0.6
    assert psnr(out[covered], pano[covered]) >= 30.0
    assert (out[~covered] == 0).all()
    # The mask is the union of the frusta, but for pixels on its 1-px border.
    truth = analytic_union(views, W, H, yaw)
    assert not ((covered != truth) & ~one_pixel_border(truth)).any()


def test_stitch_of_a_cube_map_covers_the_sphere():
    W, H = 256, 128
    pano = smooth_pano(W)
    hfov = math.radians(100)  # faces overlap by 5 deg each side
    views = [pinhole(p, 0.0, 1.0, hfov, (96, 96)) for p in (0, math.pi / 2, math.pi, 3 * math.pi / 2)]
    views += [pinhole(0.0, math.pi / 2, 1.0, hfov, (96, 96)), pinhole(0.0, -math.pi / 2, 1.0, hfov, (96, 96))]
    out, covered = stitch(extract_views(pano, views), views, (W, H))
    assert covered.all()
    assert psnr(out, pano) >= 30.0


@pytest.mark.realdata
def test_stitch_of_a_real_panorama_cube_map():
    path = REALDATA / "py360convert_example_input_2019.jpg"
    if not path.is_file():
        pytest.skip(f"real panorama not found at {path}")
    from PIL import Image

    pano = np.asarray(Image.open(path).convert("RGB"))
    H, W = pano.shape[:2]
    hfov = math.radians(100)
    size = (480, 480)  # about 4.8 px/deg, finer than the pano's 2.8 px/deg
    views = [pinhole(p, 0.0, 1.0, hfov, size) for p in (0, math.pi / 2, math.pi, 3 * math.pi / 2)]
    views += [pinhole(0.0, math.pi / 2, 1.0, hfov, size), pinhole(0.0, -math.pi / 2, 1.0, hfov, size)]
    out, covered = stitch(extract_views(pano, views), views, (W, H))
    assert covered.all()
    assert psnr(out, pano) >= 30.0


def test_stitch_grey_images_and_a_camera_behind():
    # One view looking east: the west half of the sphere (behind it) stays uncovered.
    W, H = 128, 64
    grey = smooth_pano(W)[..., 0]
    view = pinhole(0.0, 0.0, 1.0, math.radians(120), (100, 100))
    out, covered = stitch([extract_view(grey, view)], [view], (W, H))
    assert out.shape == (H, W) and not covered[:, :W // 4].any() and not covered[:, 3 * W // 4:].any()
    assert covered[H // 2, W // 2] and (out[~covered] == 0).all()


# --------------------------------------------------------------------------
# 7. bad input, one test per class
# --------------------------------------------------------------------------

def test_refuses_a_panorama_that_is_not_2_to_1():
    view = pinhole(0.0, 0.0, size=(32, 24))
    with pytest.raises(ValueError, match=r"2:1.*\(100, 150, 3\)"):
        extract_view(np.zeros((100, 150, 3), np.uint8), view)
    with pytest.raises(ValueError, match="2:1"):
        equirect_directions((300, 100))
    with pytest.raises(ValueError, match="2:1"):
        stitch([np.zeros((24, 32, 3), np.uint8)], [view], (300, 100))
    assert extract_view(np.zeros((33, 65), np.uint8), view).shape == (24, 32)  # one pixel of slack


def test_stitch_refuses_wrong_counts():
    view = pinhole(0.0, 0.0, size=(32, 24))
    img = np.zeros((24, 32, 3), np.uint8)
    with pytest.raises(ValueError, match="2 images and 1 views"):
        stitch([img, img], [view], (64, 32))
    with pytest.raises(ValueError, match="0 images and 0 views"):
        stitch([], [], (64, 32))


def test_stitch_refuses_an_image_that_does_not_match_its_view():
    view = pinhole(0.0, 0.0, size=(32, 24))
    with pytest.raises(ValueError, match=r"images\[1\] has shape \(32, 24, 3\).*\(32, 24\)"):
        stitch([np.zeros((24, 32, 3), np.uint8), np.zeros((32, 24, 3), np.uint8)], [view, view], (64, 32))


@pytest.mark.parametrize("bad", [{"pan": math.nan}, {"tilt": math.inf}, {"zoom": math.nan}, {"hfov": -math.inf}])
def test_refuses_non_finite_angles(bad):
    args = {"pan": 0.0, "tilt": 0.0, "zoom": 1.0, "hfov": 1.0} | bad
    with pytest.raises(ValueError, match=f"{next(iter(bad))} must be finite"):
        pinhole(**args)
    view = pinhole(0.0, 0.0, size=(8, 6))
    with pytest.raises(ValueError, match="yaw_offset must be finite"):
        extract_view(np.zeros((32, 64), np.uint8), view, yaw_offset=math.nan)
    with pytest.raises(ValueError, match="rotation must be a finite"):
        extract_view(np.zeros((32, 64), np.uint8), view._replace(rotation=np.full((3, 3), np.nan)))
