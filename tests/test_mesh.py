"""Scene geometry: box buildings and mesh files brought into the world frame."""

import numpy as np
import pytest
import trimesh

from ptz3d.errors import MeshError
from ptz3d.mesh import box_mesh, load_mesh
from ptz3d.site import scene_mesh
from ptz3d.scene import Building, Scene


def test_box_mesh_stands_on_the_ground_at_its_corner():
    m = box_mesh(Building((3.0, 4.0), (10.0, 5.0, 7.0)))
    np.testing.assert_allclose(m.bounds, [[3, 4, 0], [13, 9, 7]])
    assert m.is_watertight and m.volume == pytest.approx(350.0)


def test_y_up_mesh_with_units_and_origin(tmp_path):
    # A 2 x 6 x 4 (x, y=up, z) box in centimetres whose min corner is at (100, 0, -400) cm.
    box = trimesh.creation.box(extents=(200.0, 600.0, 400.0))
    box.apply_translation([200.0, 300.0, -200.0])
    path = tmp_path / "box.glb"
    box.export(path)
    m = load_mesh(path, up="y", units=0.01, origin=(1.0, 0.0, 0.0))
    # y-up to z-up: (x, y, z) -> (x, -z, y); then metres, then minus the origin.
    np.testing.assert_allclose(m.bounds, [[0.0, 0.0, 0.0], [2.0, 4.0, 6.0]], atol=1e-9)


def test_scene_mesh_joins_buildings_and_is_none_when_empty():
    s = Scene("s", (10.0, 10.0), 1.0, buildings=(Building((0.0, 0.0), (1.0, 1.0, 1.0)), Building((5.0, 5.0), (1.0, 1.0, 2.0))))
    assert len(scene_mesh(s).faces) == 24
    assert scene_mesh(Scene("s", (10.0, 10.0), 1.0)) is None


@pytest.mark.parametrize("name, content", [("bad.ply", "ply\nformat ascii 1.0\ngarbage\n"), ("empty.obj", "")])
def test_unreadable_or_empty_mesh_is_a_mesh_error(tmp_path, name, content):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(MeshError, match=name):
        load_mesh(path)
