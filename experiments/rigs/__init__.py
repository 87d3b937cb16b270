"""Rig definitions: which scene, which parameters, sensors and drive limits each rig has.

The engine (leg_testbench) stays rig-agnostic; each module here that defines ``RIG`` (a
:class:`leg_testbench.rig.RigDefinition`) describes one rig of DESIGN.md, found by scanning.
"""

from __future__ import annotations

import pkgutil
from functools import cache
from importlib import import_module

from leg_testbench.errors import BadInput
from leg_testbench.rig import RigDefinition


@cache
def _registry() -> dict[str, RigDefinition]:
    found = {}
    for info in pkgutil.iter_modules(__path__):
        rig = getattr(import_module(f"{__name__}.{info.name}"), "RIG", None)
        if rig is not None:
            found[rig.name] = rig
    return found


def rig_names() -> tuple[str, ...]:
    return tuple(sorted(_registry()))


def get_rig(name: str) -> RigDefinition:
    registry = _registry()
    if name not in registry:
        raise BadInput(f"unknown rig {name!r}; rigs: {', '.join(sorted(registry))}")
    return registry[name]
