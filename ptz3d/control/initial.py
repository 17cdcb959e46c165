"""``initial``: the cameras as the scene sets them, for the tables' first row."""

from __future__ import annotations

import dataclasses
import time

from ptz3d.control.base import CommonOptions, Problem, Result, finish, history_entry


@dataclasses.dataclass(frozen=True)
class InitialOptions(CommonOptions):
    """No options of its own; ``iterations`` and ``seed`` are ignored."""


class Initial:
    name = "initial"
    Options = InitialOptions

    def solve(self, problem: Problem, options: InitialOptions) -> Result:
        started = time.perf_counter()
        cams = problem.cameras
        return finish(self.name, problem, cams, [history_entry(problem, 0, cams, 0.0)], started, options, 0)
