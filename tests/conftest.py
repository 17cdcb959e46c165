"""Shared fixtures and helpers: small protocol-like problems that every controller test can solve fast, the CLI run
in-process, the web tool's page."""

import pytest

from ptz3d.control import Problem
from ptz3d.experiments.protocol import protocol_scene


# A 60 m x 40 m yard at 2 m, one building and two cameras at opposite corners: the patrol tests' scene.
PATROL_YARD = """version = 1
[scene]
name = "yard"
size = [60.0, 40.0]
interval = 2.0
[[buildings]]
corner = [25.0, 15.0]
size = [10.0, 10.0, 12.0]
[[cameras]]
name = "C1"
position = [5.0, 5.0, 6.0]
tilt = 30.0
[[cameras]]
name = "C2"
position = [55.0, 35.0, 6.0]
pan = 200.0
tilt = 30.0
"""


def run_main(capsys, *argv) -> tuple[int, str, str]:
    """Run ``ptz3d ARGV`` in-process: its exit code, stdout and stderr (what was printed before is dropped)."""
    from ptz3d.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_bad_input(rc: int, err: str, *words: str) -> None:
    """Exit code 2 and exactly one ``ptz3d: error:`` line on stderr, holding every word."""
    assert rc == 2
    assert err.startswith("ptz3d: error:") and err.count("\n") == 1, err
    for w in words:
        assert w in err, err


def small_problem(kind: str = "empty", seed: int = 0, cameras: int = 6, size: float = 40.0, interval: float = 1.0) -> Problem:
    """A reduced protocol scene (40 m x 40 m, 6 nadir cameras at 10 m) ready to solve."""
    return Problem.from_scene(protocol_scene(kind, seed, n_cameras=cameras, size=size, interval=interval))


@pytest.fixture
def small_empty() -> Problem:
    return small_problem("empty")


@pytest.fixture
def small_buildings() -> Problem:
    return small_problem("buildings")


@pytest.fixture
def small_targets() -> Problem:
    return small_problem("targets")


@pytest.fixture
def free_port() -> int:
    """A loopback TCP port that nothing listens on (the OS's pick)."""
    from ptz3d.serve.app import free_port as pick

    return pick()


@pytest.fixture(scope="module")
def serve_app(tmp_path_factory):
    """``ptz3d serve``'s page of the sample intersection on a free loopback port; Save writes into a temporary folder."""
    from pathlib import Path

    from ptz3d.files.scene_file import read_scene
    from ptz3d.serve.app import ServeApp, free_port
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    site = Site.from_scene(read_scene(Path(__file__).resolve().parents[1] / "assets" / "intersection.toml"))
    app = ServeApp(ServeState(site), tmp_path_factory.mktemp("serve") / "out", port=free_port())
    yield app
    app.close()
