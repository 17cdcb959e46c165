"""A full disk, a used-up quota, a read-only disk: one line naming the output, exit 2, the earlier set or nothing.

The real cases write into a 1 MiB tmpfs (mounted as root; skipped with the reason otherwise): a scene
whose 2.9 MB mesh is copied into the output cannot fit. The quota case, which needs a quota set up,
is the same error raised where a file is written.
"""

from __future__ import annotations

import errno
import subprocess
from pathlib import Path

import pytest
import trimesh

from conftest import assert_bad_input, run_main

ASSETS = Path(__file__).resolve().parents[1] / "assets"
PLAZA = ASSETS / "sample_plaza.toml"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs at ``tmp_path / "disk"``, unmounted after."""
    import os

    if os.geteuid() != 0:
        pytest.skip("mounting a 1 MiB tmpfs needs root")
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(disk)], capture_output=True, text=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=False)


@pytest.fixture
def big_scene(tmp_path) -> Path:
    """A 40 m scene whose mesh (a box and a finely divided sphere, ASCII PLY) is 2.9 MB: more than the disk holds."""
    box = trimesh.creation.box((4.0, 4.0, 6.0))
    box.apply_translation((20.0, 20.0, 3.0))
    ball = trimesh.creation.icosphere(subdivisions=6, radius=1.0)
    ball.apply_translation((5.0, 5.0, 10.0))
    trimesh.util.concatenate([box, ball]).export(tmp_path / "big.ply", encoding="ascii")
    assert (tmp_path / "big.ply").stat().st_size > 2 * 2 ** 20
    path = tmp_path / "big.toml"
    path.write_text('version = 1\n[scene]\nname = "big"\nsize = [40.0, 40.0]\ninterval = 1.0\nmesh = "big.ply"\n'
                    'up = "z"\n[[cameras]]\nname = "C1"\nposition = [2.0, 2.0, 8.0]\n')
    return path


def test_a_full_disk_keeps_the_earlier_set_and_names_the_output_folder(small_disk, big_scene, capsys):
    out = small_disk / "OUT"
    rc, _, _ = run_main(capsys, "solve", PLAZA, "-o", out)
    assert rc == 0
    before = snapshot(out)
    rc, _, err = run_main(capsys, "solve", big_scene, "-o", out)
    assert_bad_input(rc, err, f"{out}: No space left on device", "the disk holding it is full", "-o")
    assert "big.ply" not in err                          # the output, not the mesh being copied
    assert snapshot(out) == before                        # the earlier set, byte for byte; no staging folder
    fresh = small_disk / "NEW"
    rc, _, err = run_main(capsys, "solve", big_scene, "-o", fresh)
    assert_bad_input(rc, err, f"{fresh}: No space left on device")
    assert not fresh.exists()                             # nothing: not even the folder


def test_a_read_only_disk_is_named_as_one(small_disk, capsys):
    out = small_disk / "OUT"
    rc, _, _ = run_main(capsys, "solve", PLAZA, "-o", out)
    assert rc == 0
    before = snapshot(out)
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    try:
        rc, _, err = run_main(capsys, "solve", PLAZA, "-o", out)
    finally:
        subprocess.run(["mount", "-o", "remount,rw", str(small_disk)], check=True)
    assert_bad_input(rc, err, str(out), "read-only file system", "writable disk")
    assert snapshot(out) == before


@pytest.mark.parametrize("code, words", [(errno.EDQUOT, "the disk quota there is used up"),
                                         (errno.ENOSPC, "the disk holding it is full"),
                                         (errno.EROFS, "it is on a read-only file system")])
def test_an_output_file_system_error_mid_write_names_the_output_folder(tmp_path, capsys, monkeypatch, code, words):
    # Raised where result.json is written, naming another file (as shutil.copyfile names its source first).
    import os

    from ptz3d.files import results

    def full(path, doc):
        raise OSError(code, os.strerror(code), str(ASSETS / "intersection.glb"))

    monkeypatch.setattr(results, "write_result", full)
    out = tmp_path / "OUT"
    rc, _, err = run_main(capsys, "solve", PLAZA, "-o", out)
    assert_bad_input(rc, err, f"{out}: {os.strerror(code)}", words)
    assert "intersection.glb" not in err and not out.exists()
