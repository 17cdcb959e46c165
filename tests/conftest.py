"""Shared fixtures: small protocol-like problems that every controller test can solve fast."""

import pytest

from ptz3d.control import Problem
from ptz3d.experiments.protocol import protocol_scene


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
