"""A plan's goal (cameras, score or budget), the tolerances its stages share, and the knee of a curve."""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from ptz3d.errors import UsageError

GAIN_TOL = 1e-12          # a move must raise the score by more than this
SCORE_TOL = 1e-9          # a score within this of S reaches S (float sums)


@dataclasses.dataclass(frozen=True)
class Goal:
    """What a plan asks for: exactly one of ``cameras``, ``score`` (in [0, 1]) or ``budget``."""

    cameras: int | None = None
    score: float | None = None
    budget: float | None = None

    def __post_init__(self) -> None:
        given = [k for k in ("cameras", "score", "budget") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"a plan's goal is one of cameras, score or budget, got {given or 'none'}")

    @property
    def kind(self) -> str:
        return next(k for k in ("cameras", "score", "budget") if getattr(self, k) is not None)

    def describe(self) -> str:
        value = getattr(self, self.kind)
        return {"cameras": f"the best {value} cameras", "score": f"the fewest cameras reaching score {value:g}",
                "budget": f"the best score within cost {value:g}"}[self.kind]


def knee_of(x: Sequence[float], y: Sequence[float]) -> int | None:
    """The x of the point of (x, y) farthest above the straight line from the first point to the last; None under 3 points."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3 or x[-1] == x[0]:
        return None
    line = y[0] + (y[-1] - y[0]) * (x - x[0]) / (x[-1] - x[0])
    k = int(np.argmax(y - line))
    return int(x[k]) if y[k] - line[k] > 0 else None


def check_goal(goal: Goal, mount: np.ndarray, cost: np.ndarray) -> None:
    """Refuse a goal no choice of these candidates can meet, before any work (UsageError, one line)."""
    n_mounts = len(np.unique(mount))
    if goal.kind == "cameras" and not 1 <= goal.cameras <= n_mounts:
        raise UsageError(f"--cameras {goal.cameras} is above the {n_mounts} candidate mounts; ask for at most "
                         f"{n_mounts}, or add mounts (--mounts both, or [[mounts]] in the scene)"
                         if goal.cameras > n_mounts else f"--cameras {goal.cameras}: give at least 1")
    if goal.kind == "score" and not 0.0 < goal.score <= 1.0:
        raise UsageError(f"--score {goal.score:g} is outside (0, 1]; give the requirement score to reach, for example 0.9")
    if goal.kind == "budget" and (not len(cost) or goal.budget < cost.min() - 1e-9):
        cheapest = float(cost.min()) if len(cost) else float("nan")
        raise UsageError(f"--budget {goal.budget:g} is below the cheapest camera ({cheapest:g}: its mount's cost plus "
                         "its model's); give at least that")
