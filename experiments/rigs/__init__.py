"""Rig definitions: which scene, which parameters, sensors and drive limits each rig has.

The engine (leg_testbench) stays rig-agnostic; each module here describes one rig of DESIGN.md.
"""

from __future__ import annotations

from importlib import import_module

from leg_testbench.errors import BadInput
from leg_testbench.rig import RigDefinition

_MODULES = {"int2bot": "experiments.rigs.int2bot"}


def rig_names() -> tuple[str, ...]:
    return tuple(sorted(_MODULES))


def get_rig(name: str) -> RigDefinition:
    if name not in _MODULES:
        raise BadInput(f"unknown rig {name!r}; rigs: {', '.join(rig_names())}")
    return import_module(_MODULES[name]).RIG
