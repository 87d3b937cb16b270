"""Experiments: one module per experiment (rig + controller + protocol + metrics)."""

from __future__ import annotations

from importlib import import_module

from leg_testbench.errors import BadInput

_MODULES = {
    "int2bot-squat": "experiments.int2bot_squat",
    "int2bot-mirror": "experiments.int2bot_mirror",
}


def experiment_names() -> tuple[str, ...]:
    return tuple(sorted(_MODULES))


def get_experiment(name: str):
    if name not in _MODULES:
        raise BadInput(f"unknown experiment {name!r}; experiments: {', '.join(experiment_names())}")
    return import_module(_MODULES[name]).EXPERIMENT
