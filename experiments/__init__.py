"""The shipped rigs and experiments, one package per rig (``experiments/<rig>/``).

In each package ``rig.py`` defines ``RIG`` (a :class:`leg_testbench.rig.RigDefinition`) and every
module that defines ``EXPERIMENT`` (an :class:`leg_testbench.experiment.Experiment`) is an
experiment. They are found by scanning, so adding one needs no registry edit. The engine does not
import this package by name: it finds it through the ``leg_testbench.plugins`` entry point
(:mod:`leg_testbench.registry`).
"""

from __future__ import annotations

import pkgutil
from importlib import import_module


def _scan(attribute: str) -> list:
    found = []
    for package in pkgutil.iter_modules(__path__):
        if not package.ispkg:
            continue
        pkg = import_module(f"{__name__}.{package.name}")
        for info in pkgutil.iter_modules(pkg.__path__):
            value = getattr(import_module(f"{pkg.__name__}.{info.name}"), attribute, None)
            if value is not None:
                found.append(value)
    return found


def rigs() -> list:
    """Every shipped rig definition."""
    return _scan("RIG")


def experiments() -> list:
    """Every shipped experiment."""
    return _scan("EXPERIMENT")
