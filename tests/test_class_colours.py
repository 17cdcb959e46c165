"""Class colours of uncoloured meshes (ground grey, walls beige, roofs red-brown) and the colourised labels."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image

from ptz3d.render.views import (
    GROUND_COLOUR, LABEL_PALETTE, LABELS, ROOF_COLOUR, SKY_COLOUR, WALL_COLOUR, class_coloured, has_own_colours,
    label_colours, labelled_parts,
)
from ptz3d.scene import Building, Scene


def flat_roof_box() -> trimesh.Trimesh:
    """A 10 m x 10 m x 6 m box: 2 roof triangles (normal +z), 8 wall triangles, 2 floor triangles."""
    return trimesh.creation.box((10.0, 10.0, 6.0), trimesh.transformations.translation_matrix((20.0, 20.0, 3.0)))


def test_an_uncoloured_box_gets_roof_and_wall_colours_by_its_normals():
    box = flat_roof_box()
    assert not has_own_colours(box)
    coloured = class_coloured(box, np.ones(len(box.faces), dtype=bool))
    colours = coloured.visual.face_colors
    up = box.face_normals[:, 2]
    assert np.all(colours[up > 0.99] == ROOF_COLOUR) and np.count_nonzero(up > 0.99) == 2
    assert np.all(colours[np.abs(up) < 1e-9] == WALL_COLOUR) and np.count_nonzero(np.abs(up) < 1e-9) == 8
    ground = class_coloured(box, np.zeros(len(box.faces), dtype=bool))
    assert np.all(ground.visual.face_colors == GROUND_COLOUR)


def test_own_colours_are_told_from_none_and_from_a_one_colour_placeholder():
    box = flat_roof_box()
    two = box.copy()
    two.visual = trimesh.visual.ColorVisuals(two, face_colors=np.where(np.arange(12)[:, None] < 6, [255, 0, 0, 255], [0, 255, 0, 255]))
    assert has_own_colours(two)
    flat = box.copy()
    flat.visual = trimesh.visual.ColorVisuals(flat, face_colors=[100, 100, 100, 255])
    assert not has_own_colours(flat)
    # A texture of one colour (as trimesh makes for a PLY with UVs and no image): uncoloured.
    tex = box.copy()
    tex.visual = trimesh.visual.TextureVisuals(uv=np.zeros((len(box.vertices), 2)),
                                               image=Image.new("RGB", (2, 2), (100, 100, 100)))
    assert not has_own_colours(tex)


def test_a_terrain_mesh_splits_into_grey_ground_and_a_coloured_building(tmp_path):
    ground = trimesh.Trimesh([[0, 0, 0], [40, 0, 0], [40, 40, 0], [0, 40, 0]], [[0, 1, 2], [0, 2, 3]])
    mesh = trimesh.util.concatenate([ground, flat_roof_box()])
    mesh.export(tmp_path / "m.ply")
    scene = Scene("m", (40.0, 40.0), 1.0, mesh=tmp_path / "m.ply")
    parts = labelled_parts(scene, mesh)
    assert np.all(parts["ground"].visual.face_colors == GROUND_COLOUR)
    b = parts["building"]
    up = b.face_normals[:, 2]
    assert np.all(b.visual.face_colors[up > 0.99] == ROOF_COLOUR)
    assert np.all(b.visual.face_colors[np.abs(up) < 1e-9] == WALL_COLOUR)


def test_a_coloured_mesh_keeps_its_colours(tmp_path):
    ground = trimesh.Trimesh([[0, 0, 0], [40, 0, 0], [40, 40, 0], [0, 40, 0]], [[0, 1, 2], [0, 2, 3]])
    mesh = trimesh.util.concatenate([ground, flat_roof_box()])
    green = np.tile([0, 200, 0, 255], (len(mesh.faces), 1))
    green[:2] = [200, 0, 200, 255]  # the ground magenta
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=green)
    scene = Scene("m", (40.0, 40.0), 1.0, mesh=tmp_path / "m.ply")
    parts = labelled_parts(scene, mesh)
    assert np.all(parts["building"].visual.face_colors == [0, 200, 0, 255])
    # The ground part: the plane's two magenta faces, and the box's two floor faces (green, at ground level).
    ground = parts["ground"].visual.face_colors
    assert len(ground) == 4 and np.all(ground == [200, 0, 200, 255], axis=1).sum() == 2


def test_label_colours_is_the_palette_per_label():
    labels = np.array([[0, 1], [2, 3]], dtype=np.uint8)
    out = label_colours(labels)
    assert out.dtype == np.uint8 and out.shape == (2, 2, 3)
    assert tuple(out[0, 0]) == SKY_COLOUR
    assert tuple(out[0, 1]) == GROUND_COLOUR[:3]
    assert tuple(out[1, 0]) == WALL_COLOUR[:3]
    assert np.array_equal(out[1, 1], LABEL_PALETTE[LABELS["pedestrian"]])
    assert tuple(label_colours(np.array([[9]], dtype=np.uint8))[0, 0]) == (0, 0, 0)  # unknown: black


def redness(rgb) -> float:
    """Red minus blue: red-brown roofs well above beige walls, well above grey ground."""
    r, _, b = (float(v) for v in rgb)
    return r - b


@pytest.mark.slow
def test_the_overview_of_a_flat_roof_box_shows_a_red_brown_roof_on_grey_ground():
    from ptz3d.render.views import render_overview
    from ptz3d.site import scene_mesh

    scene = Scene("b", (40.0, 40.0), 1.0, buildings=(Building((10.0, 10.0), (20.0, 20.0, 8.0)),))
    top = render_overview(scene, scene_mesh(scene), pixels_per_metre=4)
    h, w, _ = top.color.shape
    roof, ground = top.color[h // 2, w // 2], top.color[8, 8]  # the box's centre, and a corner of the ROI
    # Shading scales all channels alike, so the class shows in red minus blue:
    # roof 140 - 46 = 94, ground 150 - 140 = 10 in the colours themselves.
    assert redness(roof) > 50 and redness(ground) < 15


@pytest.mark.slow
def test_render_segmentation_writes_the_colourised_labels(tmp_path, capsys):
    from ptz3d.cli import main
    from ptz3d.files.scene_writer import write_scene
    from ptz3d.camera import PTZCamera

    cam = PTZCamera("C1", (20.0, 1.0, 6.0), resolution=(160, 120)).aimed_at(np.array([20.0, 9.0, 2.0]))
    scene = Scene("b", (40.0, 40.0), 1.0, buildings=(Building((10.0, 10.0), (20.0, 20.0, 8.0)),), cameras=(cam,))
    write_scene(scene, tmp_path / "s.toml")
    assert main(["render", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out"), "--segmentation"]) == 0
    labels = np.asarray(Image.open(tmp_path / "out" / "C1.seg.png"))
    colour = np.asarray(Image.open(tmp_path / "out" / "C1.seg.color.png"))
    assert colour.shape == (*labels.shape, 3)
    assert np.array_equal(colour, LABEL_PALETTE[labels])
    assert {1, 2} <= set(np.unique(labels))  # ground and the building are both in view
    # The walls seen from the south are beige, the pixels of the rendered colour too: redder than the ground.
    view = np.asarray(Image.open(tmp_path / "out" / "C1.png")).astype(float)
    wall, ground = view[labels == LABELS["building"]].mean(axis=0), view[labels == LABELS["ground"]].mean(axis=0)
    assert redness(wall) > redness(ground) + 5
