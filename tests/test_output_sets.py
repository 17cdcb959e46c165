"""Complete output sets, the umask's file mode, errors that name the user's path, output formats by suffix."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from ptz3d.cli import main
from ptz3d.errors import Interrupted
from ptz3d.files import atomic
from ptz3d.files.atomic import atomic_path, atomic_write_text
from ptz3d.files.output_set import clear_stop, output_set, request_stop

ASSET = Path(__file__).resolve().parents[1] / "assets" / "sample_plaza.toml"


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too), by relative path, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def hidden(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.startswith(".")]


@pytest.fixture
def umask_027():
    """Run with umask 027 (group read, others nothing), the cached umask read again; restored after."""
    old = os.umask(0o027)
    atomic.umask.cache_clear()
    yield
    os.umask(old)
    atomic.umask.cache_clear()


def earlier_set(out: Path) -> dict[str, bytes]:
    out.mkdir()
    (out / "result.json").write_text('{"old": true}\n')
    (out / "map.png").write_bytes(b"old map")
    (out / "notes.txt").write_text("the user's own file\n")
    return snapshot(out)


def test_set_appears_whole_and_leaves_other_files(tmp_path):
    out = tmp_path / "OUT"
    before = earlier_set(out)
    with output_set(out, "test") as stage:
        atomic_write_text(stage / "result.json", "new\n")
        atomic_write_text(stage / "sub" / "a.md", "a\n")
        visible = {k: v for k, v in snapshot(out).items() if not k.startswith(".ptz3d-staging-")}
        assert visible == before  # nothing new visible until the block ends
    after = snapshot(out)
    assert after["result.json"] == b"new\n" and after["sub/a.md"] == b"a\n"
    assert after["map.png"] == b"old map" and after["notes.txt"] == before["notes.txt"]
    assert hidden(out) == [".ptz3d-set-test.txt"] and hidden(tmp_path) == []  # the manifest, no temp file
    assert (out / ".ptz3d-set-test.txt").read_text() == "result.json\nsub/a.md\n"


def test_a_new_set_removes_the_earlier_sets_files_it_does_not_write_again(tmp_path):
    out = tmp_path / "OUT"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own file\n")
    with output_set(out, "render") as stage:
        for name in ("C1.png", "C2.png"):
            atomic_write_text(stage / name, "old\n")
    with output_set(out, "views") as stage:  # another command's set in the same folder
        atomic_write_text(stage / "V1.png", "other\n")
    with output_set(out, "render") as stage:  # one camera fewer
        atomic_write_text(stage / "C1.png", "new\n")
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["C1.png", "V1.png", "notes.txt"]
    assert (out / "C1.png").read_text() == "new\n"


def test_a_tampered_manifest_cannot_remove_files_outside_the_folder(tmp_path):
    out = tmp_path / "OUT"
    (out / "sub").mkdir(parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep\n")
    (out / ".secret").write_text("keep\n")
    lines = ["../victim.txt", str(victim), "sub/../../victim.txt", ".secret", "sub"]
    (out / ".ptz3d-set-render.txt").write_text("\n".join(lines) + "\n")
    with output_set(out, "render") as stage:
        atomic_write_text(stage / "C1.png", "new\n")
    assert victim.read_text() == "keep\n" and (out / ".secret").read_text() == "keep\n" and (out / "sub").is_dir()
    assert (out / ".ptz3d-set-render.txt").read_text() == "C1.png\n"


@pytest.mark.parametrize("failure", [RuntimeError("boom"), Interrupted(15)])
def test_failure_keeps_the_earlier_set_byte_for_byte(tmp_path, failure):
    out = tmp_path / "OUT"
    before = earlier_set(out)
    with pytest.raises(type(failure)):
        with output_set(out, "test") as stage:
            atomic_write_text(stage / "result.json", "new\n")
            (stage / "half.png").write_bytes(b"")  # a file cut short
            raise failure
    assert snapshot(out) == before
    assert hidden(out) == [] and hidden(tmp_path) == []


def test_failure_into_a_new_folder_leaves_nothing(tmp_path):
    out = tmp_path / "a" / "b" / "OUT"
    with pytest.raises(RuntimeError):
        with output_set(out, "test") as stage:
            atomic_write_text(stage / "x.json", "{}\n")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []  # the folders this run created went too


def test_a_stop_request_refuses_the_commit(tmp_path):
    out = tmp_path / "OUT"
    before = earlier_set(out)
    request_stop(2)  # a signal whose exception some library swallowed
    try:
        with pytest.raises(Interrupted):
            with output_set(out, "test") as stage:
                atomic_write_text(stage / "result.json", "new\n")
    finally:
        clear_stop()
    assert snapshot(out) == before and hidden(out) == []


def test_a_folder_in_the_way_moves_nothing_and_names_the_users_path(tmp_path):
    out = tmp_path / "OUT"
    (out / "map.png").mkdir(parents=True)
    with pytest.raises(IsADirectoryError) as err:
        with output_set(out, "test") as stage:
            atomic_write_text(stage / "result.json", "new\n")
            atomic_write_text(stage / "map.png", "new\n")
    assert err.value.filename == str(out / "map.png")
    assert sorted(p.name for p in out.iterdir()) == ["map.png"]  # result.json was not moved in either


def test_files_and_folders_get_the_umask_mode(tmp_path, umask_027):
    with atomic_path(tmp_path / "one.txt") as tmp:
        tmp.write_text("x")
    assert (tmp_path / "one.txt").stat().st_mode & 0o777 == 0o640  # 0o666 & ~0o027, not mkstemp's 0o600
    with output_set(tmp_path / "OUT", "test") as stage:
        atomic_write_text(stage / "sub" / "a.txt", "a")
    assert (tmp_path / "OUT").stat().st_mode & 0o777 == 0o750
    assert (tmp_path / "OUT" / "sub").stat().st_mode & 0o777 == 0o750  # not mkdtemp's 0o700
    assert (tmp_path / "OUT" / "sub" / "a.txt").stat().st_mode & 0o777 == 0o640


def test_atomic_error_names_the_users_path_not_the_temp_name(tmp_path):
    (tmp_path / "v.png").mkdir()
    with pytest.raises(IsADirectoryError) as err:
        atomic_write_text(tmp_path / "v.png", "x")
    assert str(tmp_path / "v.png") in (err.value.filename, err.value.filename2)
    assert ".v.png." not in str(err.value)
    assert hidden(tmp_path) == []


def test_solve_writes_a_whole_set_with_the_umask_mode(tmp_path, capsys, umask_027):
    out = tmp_path / "OUT"
    before = earlier_set(out)
    assert main(["solve", str(ASSET), "--method", "initial", "-o", str(out)]) == 0
    after = snapshot(out)
    assert set(after) == {"result.json", "scene.toml", "map.png", "notes.txt", ".ptz3d-set-solve.txt"}
    assert after["notes.txt"] == before["notes.txt"] and json.loads(after["result.json"])["method"] == "initial"
    assert {(out / n).stat().st_mode & 0o777 for n in ("result.json", "scene.toml", "map.png")} == {0o640}
    assert hidden(out) == [".ptz3d-set-solve.txt"] and hidden(tmp_path) == []


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".jpg", b"\xff\xd8\xff"), (".tif", b"II*\x00")])
def test_pano_extract_writes_the_format_its_suffix_names(tmp_path, capsys, suffix, magic):
    from PIL import Image

    pano = tmp_path / "pano.png"
    rng = np.random.default_rng(0)
    Image.fromarray(rng.integers(0, 255, (32, 64, 3), dtype=np.uint8)).save(pano)
    out = tmp_path / f"v{suffix}"
    assert main(["pano", "extract", str(pano), "--pan", "0", "--tilt", "0", "--size", "16x12", "-o", str(out)]) == 0
    assert out.read_bytes()[:len(magic)] == magic
    with Image.open(out) as im:
        assert im.size == (16, 12)


@pytest.mark.parametrize("argv", [
    ["plot", str(ASSET), "-o", "map.xyz"],
    ["pano", "extract", "nope.png", "--pan", "0", "--tilt", "0", "-o", "v.gif"],
    ["pano", "stitch", "a.png", "--poses", "p.json", "-o", "pano.jpg"],  # no alpha in JPEG
    ["scene", "generate", "--kind", "empty", "--seed", "0", "-o", "scene.yaml"],
])
def test_an_unknown_output_suffix_is_one_line_before_any_work(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ptz3d: error: ") and "give a file ending in" in err[0]
    assert list(tmp_path.iterdir()) == []


def _dead_pid() -> int:
    """The id of a process that has ended (a child run and waited for)."""
    import subprocess
    import sys

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def staging_folders(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith(".ptz3d-staging-"))


def test_a_run_killed_mid_set_leaves_its_staging_folder_and_the_next_set_removes_it(tmp_path):
    import signal
    import subprocess
    import sys

    out = tmp_path / "OUT"
    before = earlier_set(out)
    writer = ("import sys, time\n"
              "from ptz3d.files.output_set import output_set\n"
              f"with output_set({str(out)!r}, 'test') as stage:\n"
              "    (stage / 'result.json').write_text('half')\n"
              "    print('staged', flush=True)\n"
              "    time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", writer], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline() == "staged\n"
        (left,) = staging_folders(out)
        assert left.startswith(f".ptz3d-staging-{child.pid}-")
        with output_set(out, "other"):           # the child still holds its lock: its folder stays
            assert left in staging_folders(out)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert staging_folders(out) == [left]
    with output_set(out, "test") as stage:
        atomic_write_text(stage / "result.json", "new\n")
    assert staging_folders(out) == []
    assert {k: v for k, v in snapshot(out).items() if k != "result.json" and not k.startswith(".ptz3d-set-")} == \
        {k: v for k, v in before.items() if k != "result.json"}


def test_only_unlocked_staging_folders_of_ended_processes_are_removed(tmp_path):
    from ptz3d.files.output_set import _lock, remove_stale_staging

    out = tmp_path / "OUT"
    out.mkdir()
    dead, alive = _dead_pid(), os.getpid()
    (out / f".ptz3d-staging-{dead}-abc").mkdir()                       # stale: removed
    (out / f".ptz3d-staging-{dead}-abc" / "half.png").write_bytes(b"")
    (out / f".ptz3d-staging-{alive}-def").mkdir()                      # its process lives (not locked yet): kept
    (out / ".ptz3d-staging-nopid").mkdir()                             # not a name output_set gives: kept
    (out / f".ptz3d-staging-{dead}-file").write_text("a file\n")      # not a folder: kept
    target = tmp_path / "elsewhere"
    target.mkdir()
    (out / f".ptz3d-staging-{dead}-link").symlink_to(target)          # a symlink: kept, and its target
    removed = remove_stale_staging(out)
    assert [p.name for p in removed] == [f".ptz3d-staging-{dead}-abc"]
    assert staging_folders(out) == sorted([f".ptz3d-staging-{alive}-def", ".ptz3d-staging-nopid",
                                           f".ptz3d-staging-{dead}-file", f".ptz3d-staging-{dead}-link"])
    assert target.is_dir()
    with output_set(out, "test") as stage:                             # a set in use (this process's) stays
        assert remove_stale_staging(out) == [] and stage.is_dir()
    # The lock alone keeps a folder whose named process is gone (its id reused for another run's, say).
    locked = out / f".ptz3d-staging-{dead}-held"
    locked.mkdir()
    fd = _lock(locked)
    try:
        assert remove_stale_staging(out) == [] and locked.is_dir()
    finally:
        os.close(fd)
    assert [p.name for p in remove_stale_staging(out)] == [locked.name]


@pytest.mark.parametrize("renames", [1, 2, 3])
def test_a_commit_killed_between_its_renames_is_finished_by_the_next_set(tmp_path, renames):
    # The earlier set wrote a, b and old; the new one writes a, b and c. The child is killed (SIGKILL) right
    # after its commit's `renames`-th rename: the folder then mixes the two sets, and holds the commit
    # folder. The next set written there finishes the commit first: the new set whole, old gone, the
    # user's notes kept, the manifest the new one's.
    import subprocess
    import sys

    out = tmp_path / "OUT"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own file\n")
    with output_set(out, "test") as stage:
        for name in ("a", "b", "old"):
            atomic_write_text(stage / f"{name}.txt", f"earlier {name}\n")
    writer = ("import os, signal\n"
              "from ptz3d.files.output_set import output_set\n"
              "real, done = os.replace, []\n"
              "def replace(src, dst):\n"
              "    real(src, dst)\n"
              "    done.append(dst)\n"
              f"    if len(done) == {renames}:\n"
              "        os.kill(os.getpid(), signal.SIGKILL)\n"
              f"with output_set({str(out)!r}, 'test') as stage:\n"
              "    for name in ('a', 'b', 'c'):\n"
              "        (stage / f'{name}.txt').write_text(f'new {name}\\n')\n"
              "    os.replace = replace\n")
    child = subprocess.run([sys.executable, "-c", writer])
    assert child.returncode == -9
    left = [p.name for p in out.iterdir() if p.name.startswith(".ptz3d-commit-")]
    assert len(left) == 1                                             # cut short: a mix, and the commit folder
    with output_set(out, "other") as stage:
        atomic_write_text(stage / "other.txt", "x\n")
    got = {k: v for k, v in snapshot(out).items() if k not in ("other.txt", ".ptz3d-set-other.txt")}
    assert got == {"a.txt": b"new a\n", "b.txt": b"new b\n", "c.txt": b"new c\n", "notes.txt": b"the user's own file\n",
                   ".ptz3d-set-test.txt": b"a.txt\nb.txt\nc.txt\n"}
