"""The rigs and experiments the engine knows, found through plugins rather than imported by name.

A plugin is a module with ``rigs()`` and ``experiments()`` functions, named by an entry point in the
``leg_testbench.plugins`` group (the project's own is ``leg_testbench.experiments``; another package
can add rigs of its own the same way). In a source checkout without installed metadata the shipped
plugin is used.
"""

from __future__ import annotations

from functools import cache
from importlib import import_module
from importlib.metadata import entry_points

from .errors import BadInput

GROUP = "leg_testbench.plugins"
SHIPPED = "leg_testbench.experiments"


def _plugins() -> list:
    names = {ep.value for ep in entry_points(group=GROUP)} or {SHIPPED}
    return [import_module(name) for name in sorted(names)]


@cache
def _rigs() -> dict:
    found = {}
    for plugin in _plugins():
        for rig in plugin.rigs():
            if rig.name in found:
                raise RuntimeError(f"two rigs named {rig.name!r}")
            found[rig.name] = rig
    return found


@cache
def _experiments() -> dict:
    found = {}
    for plugin in _plugins():
        for experiment in plugin.experiments():
            if experiment.name in found:
                raise RuntimeError(f"two experiments named {experiment.name!r}")
            found[experiment.name] = experiment
    return found


def rig_names() -> tuple[str, ...]:
    return tuple(sorted(_rigs()))


def experiment_names() -> tuple[str, ...]:
    return tuple(sorted(_experiments()))


def get_rig(name: str):
    registry = _rigs()
    if name not in registry:
        raise BadInput(f"unknown rig {name!r}; rigs: {', '.join(sorted(registry))}")
    return registry[name]


def get_experiment(name: str):
    registry = _experiments()
    if name not in registry:
        raise BadInput(f"unknown experiment {name!r}; experiments: {', '.join(sorted(registry))}")
    return registry[name]
