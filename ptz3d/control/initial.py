"""``initial``: the cameras as the scene sets them, for the tables' first row."""

from __future__ import annotations

import dataclasses

from ptz3d.control.base import CommonOptions, Controller, Problem, Run, history_entry


@dataclasses.dataclass(frozen=True)
class InitialOptions(CommonOptions):
    """No options of its own; ``iterations`` and ``seed`` are ignored."""


class Initial(Controller):
    name = "initial"
    Options = InitialOptions

    def run(self, problem: Problem, options: InitialOptions) -> Run:
        cams = problem.cameras
        return Run(cams, [history_entry(problem, 0, cams, 0.0)], 0)
