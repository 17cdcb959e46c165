"""Every path in a scene file follows one containment rule (ptz3d.files.scene_file's header).

A relative path must stay inside the scene file's folder, symlinks resolved; an
absolute path is taken as written; either way the file must exist. The
per-camera ``panorama`` once escaped the rule (``"../../../../etc/passwd"``
passed ``scene check`` and ``views`` opened it). Hostile files are built in
``tmp_path``; each refusal is exit code 2, one stderr line naming the file and
the field, and nothing written.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import run_main
from ptz3d.cli import main
from ptz3d.files.scene_file import read_scene
from ptz3d.files.scene_writer import write_scene

HEAD = 'version = 1\n[scene]\nname = "p"\nsize = [20.0, 20.0]\ninterval = 1.0\n'


def camera(panorama: str) -> str:
    return f'[[cameras]]\nname = "C1"\nposition = [5.0, 5.0, 3.0]\nresolution = [16, 12]\npanorama = "{panorama}"\n'


def write_pano(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((32, 64, 3), 128, np.uint8)).save(path)
    return path


@pytest.mark.parametrize("command", ["check", "views"])
def test_a_panorama_path_that_leaves_the_folder_is_refused(tmp_path, capsys, command):
    scene = tmp_path / "a" / "b" / "scene.toml"
    scene.parent.mkdir(parents=True)
    write_pano(tmp_path / "secret.png")  # exists: only the rule refuses it
    scene.write_text(HEAD + camera("../../secret.png"), encoding="utf-8")
    argv = ["scene", "check", scene] if command == "check" else ["views", scene, "-o", tmp_path / "views"]
    rc, out, err = run_main(capsys, *argv)
    assert rc == 2 and out == ""
    assert err.startswith(f"ptz3d: error: {scene}: cameras[0].panorama: '../../secret.png' leaves the scene file's folder")
    assert err.count("\n") == 1
    assert not (tmp_path / "views").exists()


def test_etc_passwd_through_dot_dots_is_refused(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(HEAD + camera("../../../../etc/passwd"), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert rc == 2 and err.count("\n") == 1
    assert f"{scene}: cameras[0].panorama: " in err and "leaves the scene file's folder" in err


def test_a_symlink_inside_the_folder_that_points_out_is_refused(tmp_path, capsys):
    outside = write_pano(tmp_path / "outside" / "pano.png")
    scene = tmp_path / "site" / "scene.toml"
    scene.parent.mkdir()
    os.symlink(outside, scene.parent / "pano.png")
    scene.write_text(HEAD + camera("pano.png"), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert rc == 2 and err.count("\n") == 1
    assert f"{scene}: cameras[0].panorama: 'pano.png' leaves the scene file's folder" in err


def test_a_missing_panorama_is_refused_at_read_time(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(HEAD + camera("gone.png"), encoding="utf-8")
    rc, out, err = run_main(capsys, "scene", "check", scene)
    assert rc == 2 and err.count("\n") == 1
    assert f"{scene}: cameras[0].panorama: panorama file 'gone.png' does not exist" in err


def test_mesh_heightmap_roi_mask_and_panorama_share_the_rule(tmp_path):
    """The same words for every path field: one rule, not four."""
    from ptz3d.errors import SceneError

    scene = tmp_path / "in" / "scene.toml"
    scene.parent.mkdir()
    lines = {
        "scene.mesh": HEAD.replace('interval = 1.0\n', 'interval = 1.0\nmesh = "../m.glb"\n'),
        "scene.heightmap": HEAD.replace('interval = 1.0\n', 'interval = 1.0\nheightmap = "../h.npy"\n').replace("size = [20.0, 20.0]\n", ""),
        "scene.roi_mask": HEAD.replace('interval = 1.0\n', 'interval = 1.0\nroi_mask = "../r.png"\n'),
        "cameras[0].panorama": HEAD + camera("../p.png"),
    }
    for field, text in lines.items():
        scene.write_text(text, encoding="utf-8")
        with pytest.raises(SceneError) as info:
            read_scene(scene)
        assert info.value.field == field
        assert "leaves the scene file's folder; put the" in str(info.value), str(info.value)


def test_an_absolute_path_is_refused_and_a_written_scene_brings_its_files(tmp_path, capsys):
    """A scene file names only files in its folder; write_scene brings an outside file in (a hard link)."""
    inside = write_pano(tmp_path / "site" / "panos" / "c1.png")
    elsewhere = write_pano(tmp_path / "elsewhere" / "c1.png")
    scene_path = tmp_path / "site" / "scene.toml"
    scene_path.write_text(HEAD + camera("panos/c1.png"), encoding="utf-8")
    scene = read_scene(scene_path)
    assert Path(scene.cameras[0].panorama) == inside.resolve()
    # Written into another folder: the panorama comes along, at its path relative to the scene.
    out = write_scene(scene, tmp_path / "out" / "scene.toml")
    assert 'panorama = "panos/c1.png"' in out.read_text(encoding="utf-8")
    copied = Path(read_scene(out).cameras[0].panorama)
    assert copied == (tmp_path / "out" / "panos" / "c1.png").resolve() and copied.samefile(inside)
    # Written beside it: relative, and nothing brought.
    beside = write_scene(scene, tmp_path / "site" / "copy.toml")
    assert 'panorama = "panos/c1.png"' in beside.read_text(encoding="utf-8")
    assert sorted(p.name for p in (tmp_path / "site").iterdir()) == ["copy.toml", "panos", "scene.toml"]
    # An absolute path given by hand is refused, whatever it names.
    for target in (elsewhere, inside):
        scene_path.write_text(HEAD + camera(str(target)), encoding="utf-8")
        assert main(["scene", "check", str(scene_path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "cameras[0].panorama" in err[0] and "is an absolute path" in err[0]
    # A camera moved to an outside panorama in Python: brought in by its bare name.
    moved = dataclasses.replace(scene.cameras[0], panorama=str(elsewhere))
    back = read_scene(write_scene(dataclasses.replace(scene, cameras=(moved,)), tmp_path / "third" / "abs.toml"))
    assert Path(back.cameras[0].panorama) == (tmp_path / "third" / "c1.png").resolve()
