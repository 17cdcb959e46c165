"""Mesh files from someone else: contained glTF resources, no URLs, finite vertices, units hints.

Hostile glTF files are a trimesh export (a 10 m x 10 m x 5 m box, its two
buffers beside it) with the JSON edited. Through the CLI each is exit code 2,
one stderr line naming the scene file, ``scene.mesh`` and the resource, and
nothing written.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from conftest import run_main
from ptz3d.errors import MeshError
from ptz3d.mesh import load_mesh, units_hint


def box_gltf(folder: Path, name: str = "box.gltf") -> tuple[Path, dict]:
    """A 10 x 10 x 5 m box as .gltf with external buffers in ``folder``; returns the path and its JSON."""
    folder.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=(10.0, 10.0, 5.0), transform=trimesh.transformations.translation_matrix((10, 10, 2.5)))
    files = trimesh.exchange.gltf.export_gltf(trimesh.Scene(box))
    for key, data in files.items():
        (folder / (name if key == "model.gltf" else key)).write_bytes(data)
    return folder / name, json.loads(files["model.gltf"])


def scene_for(mesh: Path, folder: Path, extra: str = "") -> Path:
    path = folder / "scene.toml"
    path.write_text(f'version = 1\n[scene]\nname = "m"\nsize = [20.0, 20.0]\ninterval = 1.0\nmesh = "{mesh.name}"\n{extra}',
                    encoding="utf-8")
    return path


def edited(path: Path, doc: dict, edit) -> Path:
    doc = json.loads(json.dumps(doc))
    edit(doc)
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def assert_mesh_refused(capsys, scene: Path, *words: str) -> str:
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert rc == 2 and out == ""
    assert err.startswith(f"ptz3d: error: {scene}: scene.mesh: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err, err
    assert "FilePathResolver" not in err and "allow_anywhere" not in err
    return err


# --------------------------------------------------------------------------
# resources
# --------------------------------------------------------------------------

def test_an_http_buffer_is_an_error_not_the_local_file_of_that_name(tmp_path, capsys):
    """trimesh's resolver fell back to the bare name: http://x/gltf_buffer_0.bin read ./gltf_buffer_0.bin."""
    path, doc = box_gltf(tmp_path)
    assert (tmp_path / "gltf_buffer_0.bin").is_file()  # the local namesake is there
    edited(path, doc, lambda d: d["buffers"][0].update(uri="http://x/gltf_buffer_0.bin"))
    assert_mesh_refused(capsys, scene_for(path, tmp_path), "'http://x/gltf_buffer_0.bin' is a URL", "download it")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.gltf", "gltf_buffer_0.bin", "gltf_buffer_1.bin", "scene.toml"]


@pytest.mark.parametrize("uri", ["https://example.com/t.png", "file:///etc/passwd"])
def test_url_images_are_errors_too(tmp_path, capsys, uri):
    """trimesh swallows a failed image; the resolver's record of the refusal still stops the load."""
    path, doc = box_gltf(tmp_path)
    edited(path, doc, lambda d: d.update(images=[{"uri": uri}]))
    with pytest.raises(MeshError, match="is a URL"):
        load_mesh(path)
    assert_mesh_refused(capsys, scene_for(path, tmp_path), f"{uri!r} is a URL")


@pytest.mark.parametrize("uri", ["../outside.bin", "/etc/passwd", "sub/../../outside.bin"])
def test_a_buffer_outside_the_mesh_folder_is_refused(tmp_path, capsys, uri):
    path, doc = box_gltf(tmp_path / "site")
    (tmp_path / "outside.bin").write_bytes((tmp_path / "site" / "gltf_buffer_0.bin").read_bytes())
    edited(path, doc, lambda d: d["buffers"][0].update(uri=uri))
    assert_mesh_refused(capsys, scene_for(path, tmp_path / "site"), f"{uri!r} lies outside the mesh's folder",
                        "copy it into that folder")


def test_a_missing_buffer_names_it(tmp_path, capsys):
    path, doc = box_gltf(tmp_path)
    edited(path, doc, lambda d: d["buffers"][1].update(uri="gone.bin"))
    assert_mesh_refused(capsys, scene_for(path, tmp_path), "resource 'gone.bin' does not exist")


def test_buffers_below_the_folder_and_embedded_data_uris_load(tmp_path):
    path, doc = box_gltf(tmp_path)
    (tmp_path / "bin").mkdir()
    (tmp_path / "gltf_buffer_0.bin").rename(tmp_path / "bin" / "gltf buffer 0.bin")
    data = base64.b64encode((tmp_path / "gltf_buffer_1.bin").read_bytes()).decode()
    (tmp_path / "gltf_buffer_1.bin").unlink()
    edited(path, doc, lambda d: (d["buffers"][0].update(uri="bin/gltf%20buffer%200.bin"),
                                 d["buffers"][1].update(uri=f"data:application/octet-stream;base64,{data}")))
    mesh = load_mesh(path)
    assert np.allclose(mesh.bounds, [[5.0, 5.0, 0.0], [15.0, 15.0, 5.0]], atol=1e-6)


# --------------------------------------------------------------------------
# vertices and units
# --------------------------------------------------------------------------

def test_nan_vertices_are_an_error_naming_the_count(tmp_path, capsys):
    box = trimesh.creation.box(extents=(10.0, 10.0, 5.0))
    text = trimesh.exchange.obj.export_obj(box).splitlines()
    verts = [i for i, line in enumerate(text) if line.startswith("v ")]
    text[verts[0]] = "v nan 0 0"
    text[verts[3]] = "v 1 inf 0"
    (tmp_path / "bad.obj").write_text("\n".join(text) + "\n", encoding="utf-8")
    assert_mesh_refused(capsys, scene_for(tmp_path / "bad.obj", tmp_path), "has 2 of 8 vertices that are not finite")


def centimetre_site(folder: Path) -> Path:
    """A 40 m x 30 m ground slab with a 10 x 10 x 12.15 m building at the origin, exported in centimetres."""
    folder.mkdir(parents=True, exist_ok=True)
    ground = trimesh.creation.box(extents=(40, 30, 0.2), transform=trimesh.transformations.translation_matrix((20, 15, -0.1)))
    house = trimesh.creation.box(extents=(10, 10, 12.15), transform=trimesh.transformations.translation_matrix((5, 5, 6.075)))
    mesh = trimesh.util.concatenate([ground, house])
    mesh.apply_scale(100.0)
    mesh.export(folder / "cm.glb")
    return folder / "cm.glb"


def mounted_scene(folder: Path, head: str) -> Path:
    path = folder / "scene.toml"
    path.write_text(f'version = 1\n[scene]\nname = "cm"\n{head}mesh = "cm.glb"\n'
                    '[[cameras]]\nname = "C1"\nposition = [5.0, 5.0, 10.0]\n', encoding="utf-8")
    return path


def test_a_centimetre_mesh_gets_a_units_hint_in_the_mount_check(tmp_path, capsys):
    """The camera "inside a building 1215 m tall": 12.15 m in centimetres, read as metres."""
    centimetre_site(tmp_path)
    scene = mounted_scene(tmp_path, "size = [40.0, 30.0]\ninterval = 1.0\n")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith(f"ptz3d: error: {scene}: cameras[0].position: (5, 5, 10) is inside a building of the mesh "
                          "(surface at 1215.00 m there)"), err
    assert err.endswith("; is the mesh in centimetres? set scene.units = 0.01\n"), err
    # Fixed units: the camera is inside the 12.15 m building for real, and no hint is given.
    scene = mounted_scene(tmp_path, "size = [40.0, 30.0]\ninterval = 1.0\nunits = 0.01\n")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert rc == 2 and "(surface at 12.15 m there)" in err and "centimetres" not in err, err


def test_a_mesh_that_misses_the_roi_is_an_error_with_a_units_hint_when_its_size_says_so(tmp_path, capsys):
    centimetre_site(tmp_path)
    # Shifted 5 km away at the right units: the bounds miss the ROI; no units hint.
    scene = mounted_scene(tmp_path, "size = [30.0, 20.0]\ninterval = 1.0\nunits = 0.01\norigin = [5000.0, 0.0, 0.0]\n")
    err = assert_mesh_refused(capsys, scene, "bounds x [-5000, -4960], y [0, 30] m miss the ROI [0, 30] x [0, 20] m",
                              "[-5000, 0, 0], to scene.origin")
    assert "centimetres" not in err
    # In centimetres read as metres and shifted: 4,000 m of mesh for a 30 m ROI (over 100x its side).
    scene = mounted_scene(tmp_path, "size = [30.0, 20.0]\ninterval = 1.0\norigin = [5000.0, 0.0, 0.0]\n")
    assert_mesh_refused(capsys, scene, "miss the ROI", "is the mesh in centimetres? set scene.units = 0.01")


def test_the_units_hint_rule():
    assert units_hint(1.0) == "" and units_hint(0.5) == ""
    assert units_hint(1.215) == "; is the mesh in centimetres? set scene.units = 0.01"
    assert units_hint(12.15) == "; is the mesh in millimetres? set scene.units = 0.001"
    assert units_hint(2.0, units=0.5) == "; is the mesh in centimetres? set scene.units = 0.005"


def test_scene_init_reads_a_mesh_by_the_same_rule(tmp_path, capsys):
    """``scene init`` must not read a URL buffer's local namesake either: it reads meshes as scenes do."""
    mesh, doc = box_gltf(tmp_path)
    local = doc["buffers"][0]["uri"]
    doc["buffers"][0]["uri"] = f"http://example.org/{local}"  # the local file of that name stays beside it
    mesh.write_text(json.dumps(doc), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "init", mesh, "-o", tmp_path / "draft.toml")
    assert rc == 2 and err.count("\n") == 1 and "is a URL" in err, err
    assert not (tmp_path / "draft.toml").exists()
