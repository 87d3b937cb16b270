"""The Python entry points: ``leg_testbench.run`` and ``leg_testbench.describe``.

>>> import leg_testbench as lt
>>> s = lt.run("int2bot-squat", controller="my_ctrl.py:MyController", duration=5, seed=0)
>>> s.status, s.metrics["mean_abs_error_after_deg"], s.trace["true/knee"]

``run`` gives exactly the metrics of ``leg-testbench run`` with the same seed and settings; with
``out=None`` it writes nothing.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import controller_spec
from .control import SignalInfo, Slot


@dataclass
class RunSummary:
    """What one run gave: summary.json's fields as attributes, plus the control-rate trace."""

    experiment: str
    rig: str
    controller: dict[str, str]
    status: str
    seed: int
    sim_time_s: float
    wall_time_s: float
    metrics: dict[str, Any]
    config: dict[str, Any]
    trace: dict[str, np.ndarray] = field(repr=False)  # "time" and every traced column
    message: str = ""
    out: Path | None = None
    # metrics that came out null and why (a --duration shorter than the experiment's needs, ...)
    warnings: list[str] = field(default_factory=list)
    # wall_time_s split into setup, calibration, simulation, recording, baseline, metrics, plots [s]
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _experiment(experiment):
    from .registry import get_experiment

    return get_experiment(experiment) if isinstance(experiment, str) else experiment


def run(experiment, *, controller=None, duration: float | None = None, seed: int = 0,
        overrides: Mapping[str, Any] | None = None, out: str | Path | None = None,
        rerun: bool = True, mcap: bool = True) -> RunSummary:
    """Run an experiment by name (or object) with the shipped or your own controllers.

    ``controller``: a SPEC string (``"file.py:NAME"``, ``"package.module:NAME"``, ``"default"``,
    or ``"SLOT=SPEC"``), a class or function called with the slot's ControllerContext, or a dict
    slot -> either; None runs the shipped controllers. ``overrides``: parameter -> value, as
    ``--set``. ``out``: a directory for summary.json, recordings and plots (None: nothing written).
    A duration too short for the experiment's protocol is BadInput before any work; one too short for
    some metrics runs after a ``UserWarning`` (the line ``leg-testbench run`` prints), and ``warnings``
    names the metrics that came out null and why. ``wall_time_s`` is the whole call, ``timing`` its parts.
    """
    import time
    import warnings

    from .experiment import json_default, run_experiment

    started = time.perf_counter()
    exp = _experiment(experiment)
    main = main_slot_name(exp)
    summary = run_experiment(exp, out_dir=Path(out) if out is not None else None, overrides=dict(overrides or {}),
                             seed=seed, duration=duration, rerun=rerun, mcap=mcap,
                             controllers=controller_spec.as_assignments(controller, main), keep_result=True,
                             started=started, warn=lambda line: warnings.warn(line, UserWarning, stacklevel=4))
    result = summary.pop("result")
    # plain Python numbers, as summary.json holds them (numpy scalars -> float/int)
    metrics = json.loads(json.dumps(summary["metrics"], default=json_default))
    trace = {"time": result.trace.t}
    trace.update({name: result.trace.values[:, i] for i, name in enumerate(result.trace.names)})
    return RunSummary(summary["experiment"], summary["rig"], summary["controller"], summary["status"], seed,
                      summary["sim_time_s"], summary["wall_time_s"], metrics, summary["config"], trace,
                      summary.get("message", ""), Path(out) if out is not None else None,
                      list(summary["warnings"]), dict(summary["timing"]))


def main_slot_name(experiment) -> str:
    """The name of an experiment's main slot, without building its setup."""
    slots = experiment.slots or None
    if slots:
        return slots[0].name
    from .experiment import LEGACY_SLOT

    return LEGACY_SLOT.name


def _info(info: SignalInfo) -> dict[str, Any]:
    out: dict[str, Any] = {"name": info.name, "unit": info.unit}
    out["low"] = info.low if math.isfinite(info.low) else None
    out["high"] = info.high if math.isfinite(info.high) else None
    if info.description:
        out["description"] = info.description
    return out


def _param(p, scope: str) -> dict[str, Any]:
    out = {"name": p.name, "scope": scope, "default": p.default, "unit": p.unit, "description": p.help}
    for key in ("low", "high", "choices"):
        value = getattr(p, key, None)
        if value is not None:
            out[key] = list(value) if isinstance(value, tuple) else value
    return out


def describe(experiment, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What ``leg-testbench describe EXPERIMENT --json`` prints: parameters (default, unit, bounds),
    the controller slots (period, sensors and protocol inputs, actuators, with units and limits)
    and the protocol's inputs. Builds the rig (compiles its model), not the experiment's setup."""
    from .experiment import SCENE_PARAM, check_slots, split_overrides
    from .registry import get_rig
    from .rig import Rig, resolve_params
    from .sensing import SensorSuite
    from .sim import rig_io
    from .slots import slot_io

    exp = _experiment(experiment)
    rig_def = get_rig(exp.rig)
    exp_over, rig_over = split_overrides(exp, rig_def, exp.with_defaults(overrides))
    params = resolve_params(exp.params + (SCENE_PARAM,), exp_over, what=f"{exp.name} experiment")
    params["duration_s"] = float(exp.duration)
    rig = Rig(rig_def, rig_over, scene=params["scene"] or None)
    slots: tuple[Slot, ...] = exp.slot_table(rig, params)
    inputs = tuple(exp.input_table(rig, params))
    sensors = SensorSuite(rig.model, rig.sensor_specs, rig.definition.control_period)
    io = rig_io(rig, sensors, inputs, rig.devices)
    check_slots(exp, slots, io)
    described = []
    for k, slot in enumerate(slots):
        sub = slot_io(io, slot)
        described.append({
            "name": slot.name, "main": k == 0, "description": slot.description,
            "period_s": float(slot.period or rig.definition.control_period),
            "sensors": [_info(s) for s in sub.sensors],
            "actuators": [_info(a) for a in sub.actuators],
        })
    needs = exp.duration_needs({**rig.params, **params})
    return {
        "experiment": exp.name, "rig": exp.rig, "description": exp.description,
        "duration_s": float(exp.duration), "cost_metric": exp.cost_metric,
        # the shortest --duration whose metrics are all defined, and what needs it (fatal: shorter is bad input)
        "min_duration_s": max((n.seconds for n in needs), default=0.0),
        "duration_needs": [{"seconds": n.seconds, "metrics": list(n.metrics), "why": n.why, "fatal": n.fatal}
                           for n in needs],
        "parameters": [_param(p, "experiment") for p in exp.params]
                      + [_param(p, "rig") for p in rig_def.params if p.name not in {q.name for q in exp.params}],
        "slots": described,
        "inputs": [_info(i) for i in inputs],
        "constants": dict(rig.constants),
    }

