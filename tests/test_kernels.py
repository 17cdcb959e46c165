"""The compiled kernels give the bits of their numpy versions; the batched coverage those of one camera at a time."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest

from ptz3d import defaults, kernels
from ptz3d.coverage import PoseArrays, covered_by_camera, covered_in_frames, footprint_windows
from ptz3d.procedural import box_city
from ptz3d.site import Site

needs_numba = pytest.mark.skipif(not kernels.compiled(), reason="numba is not installed: only the numpy versions run")


@pytest.fixture(scope="module")
def city():
    return Site.from_scene(box_city(150.0, 3))


def _random_poses(cam, rng, n):
    # Every tilt the range allows, zooms to 20: windows from a few cells to far and narrow.
    return np.column_stack([rng.uniform(0, 2 * np.pi, n), rng.uniform(0.0, np.pi / 2, n), rng.uniform(1.0, 20.0, n)])


@contextlib.contextmanager
def numpy_kernels(monkeypatch):
    """Run the numpy versions inside."""
    monkeypatch.setenv(kernels.ENV_VAR, "numpy")
    kernels._numba.cache_clear()
    try:
        assert not kernels.compiled()
        yield
    finally:
        monkeypatch.delenv(kernels.ENV_VAR)
        kernels._numba.cache_clear()


@needs_numba
def test_compiled_windows_and_cells_are_the_numpy_ones(city, monkeypatch):
    rng = np.random.default_rng(7)
    grid = city.grid
    cells = (grid.ground_flat, grid.xs, grid.ys, grid.height_flat)
    for cam in city.cameras[:8]:
        poses = PoseArrays.of_poses(cam, _random_poses(cam, rng, 40))
        compiled = footprint_windows(poses, grid, 25.0)
        with numpy_kernels(monkeypatch):
            plain = footprint_windows(poses, grid, 25.0)
        assert compiled.tolist() == plain.tolist()
        args = (compiled, poses.center, poses.rotation, poses.focal, poses.size, 25.0, 1.0 + defaults.BORDER_RTOL)
        fast, slow = kernels.window_cells(*args, *cells), kernels.window_cells_numpy(*args, *cells)
        assert len(slow[0]) > 0
        for a, b in zip(fast, slow):
            assert a.dtype == b.dtype and np.array_equal(a, b)    # the same bits, camera frame included


@needs_numba
def test_compiled_row_sums_are_the_bincount_ones():
    rng = np.random.default_rng(1)
    lengths = rng.integers(0, 50, 30)
    lengths[[3, 17]] = 0                                          # empty rows sum to 0
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    local = rng.integers(0, 400, indptr[-1]).astype(np.uint16)
    value = rng.normal(size=400) * 1e-5
    assert np.array_equal(kernels.row_sums(indptr, local, value), kernels.row_sums_numpy(indptr, local, value))


def test_batched_coverage_is_one_camera_at_a_time_with_either_kernel(city, monkeypatch):
    rng = np.random.default_rng(3)
    cams = [c.with_ptz(*pose) for c in city.cameras[:10] for pose in _random_poses(c, rng, 4)]
    batched = covered_in_frames(cams, city.grid, city.visibility)
    with numpy_kernels(monkeypatch):
        numpy_batched = covered_in_frames(cams, city.grid, city.visibility)
    for cam, a, b in zip(cams, batched, numpy_batched):
        reference = covered_by_camera(cam, city.grid, city.visibility, cull=False)   # every sample of the grid
        assert np.array_equal(a.indices, reference) and np.array_equal(b.indices, reference)
        assert np.array_equal(a.frame, b.frame)


def test_passes_of_a_few_cells_give_the_one_pass_answer(city, monkeypatch):
    rng = np.random.default_rng(11)
    cams = [c.with_ptz(*pose) for c in city.cameras[:6] for pose in _random_poses(c, rng, 5)]
    whole = covered_in_frames(cams, city.grid, city.visibility)
    monkeypatch.setattr(defaults, "COVERAGE_BATCH_CELLS", 500)       # many passes, some of one pose only
    split = covered_in_frames(cams, city.grid, city.visibility)
    assert all(np.array_equal(a.indices, b.indices) and np.array_equal(a.frame, b.frame) for a, b in zip(whole, split))
