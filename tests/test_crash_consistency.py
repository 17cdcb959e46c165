"""Every writer killed with SIGKILL at random points leaves its output folder whole: the earlier set or the new one.

For solve, render, report, export, plan, patrol and the web tool's Save: a first run writes the earlier set
E into a folder; a reference run of the second command, N, writes the new set into a copy of it. Then, 20
times, a fresh copy of E takes the second command, killed (SIGKILL, which no handler sees) after a seeded
random time within N's own run time. What a run killed between its commit's renames leaves is finished by
the next set written there (``ptz3d.files.output_set``), so the check runs after that step. The folder must
then hold E byte for byte, or N's files: the same names, none of those that differ between E and N still
E's, and a manifest that lists them. The runs come from a fork server (tests/crash_runner.py), so each
costs its own work, not Python's start-up.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ptz3d.files.output_set import COMMIT_PREFIX, MANIFEST_PREFIX, STAGING_PREFIX, finish_commits, remove_stale_staging

ASSETS = Path(__file__).resolve().parents[1] / "assets"
PLAZA = str(ASSETS / "sample_plaza.toml")
KILLS = 20


class Runner:
    """The fork server: ``run(job)`` to the end (its seconds), ``kill_after(job, s)`` (SIGKILL after ``s`` s)."""

    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("crash_runner.py"))],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def _start(self, job: dict) -> int:
        self.proc.stdin.write(json.dumps(job) + "\n")
        return json.loads(self.proc.stdout.readline())["pid"]

    def _status(self) -> int:
        return json.loads(self.proc.stdout.readline())["status"]

    def run(self, job: dict) -> float:
        started = time.perf_counter()
        self._start(job)
        status = self._status()
        assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, f"{job}: status {status}"
        return time.perf_counter() - started

    def kill_after(self, job: dict, seconds: float) -> bool:
        """Whether the kill landed before the run ended."""
        pid = self._start(job)
        time.sleep(seconds)
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        status = self._status()
        return os.WIFSIGNALED(status)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


@pytest.fixture(scope="module")
def runner():
    r = Runner()
    yield r
    r.close()


@pytest.fixture(scope="module")
def solved(tmp_path_factory, runner):
    """Two solved plazas, greedy's and local-search's pointing: the inputs of the second runs."""
    root = tmp_path_factory.mktemp("solved")
    runner.run({"argv": ["solve", PLAZA, "--method", "greedy", "-o", str(root / "s1")]})
    runner.run({"argv": ["solve", PLAZA, "-o", str(root / "s2")]})
    return root


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def jobs(kind: str, solved: Path) -> tuple:
    """The first and the second run of each writer, as functions of the output folder."""
    s1, s2 = solved / "s1", solved / "s2"
    return {
        "solve": (lambda o: ["solve", PLAZA, "--method", "greedy", "-o", o], lambda o: ["solve", PLAZA, "-o", o]),
        "render": (lambda o: ["render", str(s1 / "scene.toml"), "-o", o], lambda o: ["render", str(s2 / "scene.toml"), "-o", o]),
        "report": (lambda o: ["report", str(s1 / "scene.toml"), "--result", str(s1 / "result.json"), "-o", o],
                   lambda o: ["report", str(s2 / "scene.toml"), "--result", str(s2 / "result.json"), "-o", o]),
        "export": (lambda o: ["export", str(s1 / "scene.toml"), "--format", "onvif", "-o", o],
                   lambda o: ["export", str(s2 / "scene.toml"), "--format", "onvif", "-o", o]),
        "plan": (lambda o: ["plan", PLAZA, "--mounts", "auto", "--cameras", "2", "-o", o],
                 lambda o: ["plan", PLAZA, "--mounts", "auto", "--cameras", "3", "-o", o]),
        "patrol": (lambda o: ["patrol", PLAZA, "--cycle", "30", "-o", o], lambda o: ["patrol", PLAZA, "--cycle", "45", "-o", o]),
        "serve": (lambda o: [PLAZA, o, 10.0], lambda o: [PLAZA, o, 200.0]),
    }[kind]


def job(kind: str, args) -> dict:
    return {"serve_save": args} if kind == "serve" else {"argv": args}


def assert_whole(out: Path, earlier: dict[str, bytes], new: dict[str, bytes], what: str) -> str:
    """``out`` holds ``earlier`` or a set shaped like ``new`` (module header); which ("earlier" or "new")."""
    assert not [p.name for p in out.iterdir() if p.name.startswith((STAGING_PREFIX, COMMIT_PREFIX))], what
    got = snapshot(out)
    if got == earlier:
        return "earlier"
    assert set(got) == set(new), f"{what}: files {sorted(set(got) ^ set(new))} of neither set"
    stale = [f for f in got if f in earlier and earlier[f] != new[f] and got[f] == earlier[f]]
    assert not stale, f"{what}: a mix: {stale} are the earlier set's"
    (manifest,) = [f for f in got if f.startswith(MANIFEST_PREFIX)]
    assert sorted(got[manifest].decode().splitlines()) == sorted(f for f in got if f != manifest), what
    return "new"


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["solve", "render", "report", "export", "plan", "patrol", "serve"])
def test_a_writer_killed_at_random_points_leaves_the_earlier_set_or_the_new_one(kind, runner, solved, tmp_path):
    first, second = jobs(kind, solved)
    earlier_dir, new_dir = tmp_path / "E", tmp_path / "N"
    runner.run(job(kind, first(str(earlier_dir))))
    earlier = snapshot(earlier_dir)
    shutil.copytree(earlier_dir, new_dir)
    seconds = runner.run(job(kind, second(str(new_dir))))
    new = snapshot(new_dir)
    assert any(earlier.get(f) != new[f] for f in new), "the second run must write something the first did not"
    rng = np.random.default_rng([7, len(kind)])
    outcomes = []
    for k in range(KILLS):
        out = tmp_path / f"K{k}"
        shutil.copytree(earlier_dir, out)
        killed = runner.kill_after(job(kind, second(str(out))), float(rng.uniform(0.0, seconds)))
        finish_commits(out)              # what the next set written there does first
        remove_stale_staging(out)
        outcomes.append((killed, assert_whole(out, earlier, new, f"{kind}, kill {k}")))
        shutil.rmtree(out)
    # The kills must have landed in the runs (most before their commit), not all after them.
    assert sum(killed for killed, _ in outcomes) >= KILLS // 2
    assert any(which == "earlier" for _, which in outcomes)
