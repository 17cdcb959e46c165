"""The sampling grid: cell centres, masks, lookups."""

import numpy as np
import pytest

from ptz3d.grid import make_grid
from ptz3d.scene import Building, Scene


def test_grid_has_the_papers_100_by_100_samples():
    grid = make_grid(Scene("s", (100.0, 100.0), 1.0))
    assert grid.shape == (100, 100) and grid.n_samples == 10000
    assert grid.xs[0] == 0.5 and grid.xs[-1] == 99.5
    assert grid.edge.sum() == 4 * 100 - 4


def test_buildings_are_not_samples():
    b = Building((10.0, 20.0), (5.0, 4.0, 3.0))
    grid = make_grid(Scene("s", (40.0, 40.0), 1.0, buildings=(b,)))
    assert grid.building.sum() == 5 * 4
    assert grid.n_samples == 1600 - 20
    assert np.all(grid.index[grid.building] == -1)
    np.testing.assert_array_equal(grid.index[grid.ground], np.arange(grid.n_samples))
    np.testing.assert_allclose(grid.points[grid.index[25, 3]], [3.5, 25.5, 0.0])


def test_samples_in_disk_and_nearest_sample():
    grid = make_grid(Scene("s", (20.0, 20.0), 1.0))
    # Radius 1 around a cell centre: the centre and its 4 neighbours.
    assert len(grid.samples_in_disk((10.5, 10.5), 1.0)) == 5
    # Radius 3 around a centre: lattice points with i^2 + j^2 <= 9, i.e. 29.
    assert len(grid.samples_in_disk((10.5, 10.5), 3.0)) == 29
    np.testing.assert_array_equal(grid.nearest_sample(np.array([[0.0, 0.0], [19.99, 0.2], [20.0, 20.0], [-1.0, 5.0]])), [0, 19, 399, -1])


def test_window_is_clipped_to_the_grid():
    grid = make_grid(Scene("s", (10.0, 10.0), 1.0))
    rows, cols = grid.window(-5.0, 2.0, 8.2, 30.0)
    assert (rows.start, rows.stop, cols.start, cols.stop) == (8, 10, 0, 2)
    rows, cols = grid.window(11.0, 12.0, 0.0, 1.0)
    assert cols.start == cols.stop


def test_to_raster_round_trip():
    grid = make_grid(Scene("s", (6.0, 4.0), 1.0, buildings=(Building((1.0, 1.0), (2.0, 2.0, 1.0)),)))
    v = np.arange(grid.n_samples, dtype=float)
    r = grid.to_raster(v)
    assert np.isnan(r[grid.building]).all()
    np.testing.assert_array_equal(r[grid.ground], v)


def test_interval_that_does_not_divide_the_size():
    grid = make_grid(Scene("s", (10.0, 10.0), 3.0))
    assert grid.shape == (3, 3)
    assert grid.xs.tolist() == pytest.approx([1.5, 4.5, 7.5])
