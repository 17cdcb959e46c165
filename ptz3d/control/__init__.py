"""Controllers: choose every camera's pan, tilt and zoom. One interface, registered by name.

>>> from ptz3d.control import solve, CONTROLLERS
>>> result = solve(problem, "pq-vpf", iterations=50)           # doctest: +SKIP

Each controller lives in its own module and is imported only when used.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from ptz3d.control.base import CommonOptions, Controller, Problem, Result

# name -> "module:Class"; the modules are imported lazily.
CONTROLLERS: dict[str, str] = {
    "initial": "ptz3d.control.initial:Initial",
    "vpf": "ptz3d.control.rotational:RotationalVPF",
    "spm-vpf": "ptz3d.control.vpf:SPMVPF",
    "pq-vpf": "ptz3d.control.vpf:PQVPF",
    "dccs": "ptz3d.control.dccs:DCCS",
    "pba": "ptz3d.control.pba:PBA",
    "milp": "ptz3d.control.milp:MILP",
    "greedy": "ptz3d.control.milp:Greedy",
    "vsntmt": "ptz3d.control.vsntmt:VSNTMT",
    "csdvsn": "ptz3d.control.csdvsn:CSDVSN",
}


def get_controller(name: str) -> Controller:
    """The controller registered as ``name``."""
    if name not in CONTROLLERS:
        raise KeyError(f"unknown method {name!r}; use one of: {', '.join(CONTROLLERS)}")
    module, cls = CONTROLLERS[name].split(":")
    return getattr(importlib.import_module(module), cls)()


def options_for(name: str, **options: Any):
    """The options dataclass of a controller, with ``options`` over its defaults.

    Raises ``TypeError`` naming the unknown option and the known ones.
    """
    ctl = get_controller(name)
    fields = {f.name: f for f in dataclasses.fields(ctl.Options)}
    for key in options:
        if key not in fields:
            raise TypeError(f"method {name!r} has no option {key!r}; its options: {', '.join(fields)}")
    return ctl.Options(**options)


def solve(problem: Problem, method: str, **options: Any) -> Result:
    """Run the controller ``method`` on ``problem`` with ``options`` over its defaults."""
    return get_controller(method).solve(problem, options_for(method, **options))


__all__ = ["CONTROLLERS", "CommonOptions", "Controller", "Problem", "Result", "get_controller", "options_for", "solve"]
