"""Experiments: one module per experiment (rig + controller + protocol + metrics).

A module here that defines ``EXPERIMENT`` (an :class:`leg_testbench.experiment.Experiment`) is an
experiment; it is found by scanning the package, so adding one needs no registry edit.
"""

from __future__ import annotations

import pkgutil
from functools import cache
from importlib import import_module

from leg_testbench.errors import BadInput


@cache
def _registry() -> dict:
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.ispkg:
            continue
        module = import_module(f"{__name__}.{info.name}")
        experiment = getattr(module, "EXPERIMENT", None)
        if experiment is not None:
            if experiment.name in found:
                raise RuntimeError(f"two experiments named {experiment.name!r}")
            found[experiment.name] = experiment
    return found


def experiment_names() -> tuple[str, ...]:
    return tuple(sorted(_registry()))


def get_experiment(name: str):
    registry = _registry()
    if name not in registry:
        raise BadInput(f"unknown experiment {name!r}; experiments: {', '.join(sorted(registry))}")
    return registry[name]
