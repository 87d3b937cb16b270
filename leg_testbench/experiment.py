"""Experiments: a rig + a controller + a protocol + metrics, runnable from the command line.

An :class:`Experiment` declares its own parameters (``--set`` keys, typed and bounded), builds the
controller and devices for a rig, and turns a :class:`~leg_testbench.sim.RunResult` into metrics and
plots. :func:`run_experiment` does the rest: resolving overrides, recording, ``summary.json``.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .control import Controller
from .errors import BadInput
from .rig import Param, Rig, RigDefinition, resolve_params
from .sensing import SensorSuite
from .sim import RunResult, Runner, SafetyCheck, combine_checks, joint_range_check


@dataclass
class Setup:
    """What an experiment hands the runner."""

    controller: Controller
    devices: Sequence = ()
    initial_qpos: Mapping[str, float] = field(default_factory=dict)
    safety: SafetyCheck | None = None
    probes: Sequence = ()  # experiment-side measurements to trace and record (see sim.Probe)


class Experiment:
    """Base class; subclasses set the class attributes and implement ``setup`` and ``metrics``."""

    name: str = ""
    rig: str = ""
    controller: str = ""
    description: str = ""
    duration: float = 10.0  # default [s]
    params: tuple[Param, ...] = ()
    # Rig parameters this experiment needs set differently from the rig's defaults (a user's
    # --set still wins), e.g. a walker hung up for a muscle test.
    rig_defaults: Mapping[str, Any] = {}
    # For the optimiser: parameter name -> (low, high), and the metric to minimise.
    tunable: Mapping[str, tuple[float, float]] = {}
    cost_metric: str | None = None
    # Run statuses that still give a cost from metrics() (a walker's "fell": the staged objectives
    # of seed 001 score how long it walked); any other stopped run gets the optimiser's worst cost.
    scored_statuses: tuple[str, ...] = ()

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        raise NotImplementedError

    def baseline(self, p: Mapping[str, Any]) -> Mapping[str, Any] | None:
        """Overrides for a comparison run with the same seed (e.g. a feature switched off), or None.

        When given, run_experiment also runs the baseline (unrecorded) and hands it to metrics()."""
        return None

    def metrics(self, result: RunResult, rig: Rig, p: Mapping[str, Any],
                baseline: RunResult | None = None) -> dict[str, Any]:
        raise NotImplementedError

    def plots(self, result: RunResult, rig: Rig, p: Mapping[str, Any], out_dir: Path) -> list[Path]:
        return []


SCENE_PARAM = Param("scene", "", "", "path to an alternative MJCF scene for the rig (default: the rig's own)")


def split_overrides(experiment: Experiment, rig_def: RigDefinition,
                    overrides: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Sort --set keys into experiment and rig parameters; an unknown key is bad input."""
    exp_keys = {p.name for p in experiment.params} | {SCENE_PARAM.name}
    rig_keys = {p.name for p in rig_def.params}
    unknown = sorted(set(overrides) - exp_keys - rig_keys)
    if unknown:
        raise BadInput(f"unknown --set key {unknown[0]!r} for {experiment.name}; valid keys: "
                       f"{', '.join(sorted(exp_keys | rig_keys))}")
    exp = {k: v for k, v in overrides.items() if k in exp_keys}
    rig = {k: v for k, v in overrides.items() if k in rig_keys and k not in exp_keys}
    return exp, rig


@dataclass
class Prepared:
    """An experiment resolved and built, ready to run (also what the bench and optimiser reuse)."""

    experiment: Experiment
    rig: Rig
    params: dict[str, Any]
    setup: Setup
    sensors: SensorSuite
    seed: int

    def runner(self, recorder=None, progress=None) -> Runner:
        margin = self.rig.definition.joint_range_margin
        rig_safety = joint_range_check(self.rig.model, margin(self.rig.params)) if margin else None
        return Runner(self.rig, self.setup.controller, sensors=self.sensors,
                      devices=self.rig.devices + tuple(self.setup.devices),
                      recorder=recorder, safety=combine_checks(rig_safety, self.setup.safety), progress=progress,
                      probes=self.setup.probes)

    def config(self) -> dict[str, Any]:
        return {**self.rig.params, **self.params}


def prepare(experiment: Experiment, overrides: Mapping[str, Any] | None = None, seed: int = 0,
            duration: float | None = None, rig_cache: dict | None = None) -> Prepared:
    """Resolve overrides, build the rig and the experiment's setup. The experiment's parameters
    ``p`` also carry ``duration_s``, the run's length, for protocols that precompute tables.

    ``rig_cache`` (a dict kept by the caller) reuses a compiled rig when the rig's own overrides
    are unchanged, so an optimiser's worker compiles its model once for many candidates."""
    from .registry import get_rig

    rig_def = get_rig(experiment.rig)
    exp_over, rig_over = split_overrides(experiment, rig_def, {**experiment.rig_defaults, **(overrides or {})})
    params = resolve_params(experiment.params + (SCENE_PARAM,), exp_over, what=f"{experiment.name} experiment")
    params["duration_s"] = float(experiment.duration if duration is None else duration)
    key = (rig_def.name, params["scene"], tuple(sorted((k, str(v)) for k, v in rig_over.items())))
    rig = rig_cache.get(key) if rig_cache is not None else None
    if rig is None:
        rig = Rig(rig_def, rig_over, scene=params["scene"] or None)
        if rig_cache is not None:
            rig_cache[key] = rig
    setup = experiment.setup(rig, params, seed)
    period = float(setup.controller.period)
    sensors = SensorSuite(rig.model, rig.sensor_specs, period, seed=seed)
    return Prepared(experiment, rig, params, setup, sensors, seed)


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for dist in ("leg-testbench", "mujoco", "numpy", "scipy", "rerun-sdk", "foxglove-sdk", "mcap"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def run_experiment(experiment: Experiment, *, out_dir: Path, overrides: Mapping[str, Any] | None = None,
                   seed: int = 0, duration: float | None = None, rerun: bool = True, mcap: bool = True,
                   progress: bool = False, plots: bool = True) -> dict[str, Any]:
    """Run one experiment into out_dir; returns the summary (also written as summary.json)."""
    from .record import Recorder

    if duration is not None and not duration > 0:
        raise BadInput(f"--duration must be > 0, got {duration}")
    prepared = prepare(experiment, overrides, seed, duration)
    duration = prepared.params["duration_s"]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    recorder = Recorder(out_dir, rerun=rerun, mcap=mcap, name=f"leg_testbench-{experiment.name}") if (rerun or mcap) else None
    bar = _progress_bar(duration, experiment.name) if progress else None
    try:
        runner = prepared.runner(recorder, progress=(lambda t: bar.update(t - bar.n)) if bar else None)
        result = runner.run(duration, prepared.setup.initial_qpos)
    finally:
        if bar is not None:
            bar.close()
    baseline = None
    baseline_overrides = experiment.baseline(prepared.params)
    # the comparison run also follows a run that stopped in a way the experiment scores (a fall)
    if baseline_overrides is not None and (result.status == "ok" or result.status in experiment.scored_statuses):
        comparison = prepare(experiment, {**(overrides or {}), **baseline_overrides}, seed, duration)
        baseline = comparison.runner().run(duration, comparison.setup.initial_qpos)
    metrics = experiment.metrics(result, prepared.rig, prepared.params, baseline) if result.trace.t.size else {}
    metrics = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in metrics.items()}
    summary = {
        "experiment": experiment.name,
        "rig": experiment.rig,
        "controller": experiment.controller,
        "status": result.status,
        "seed": seed,
        "sim_time_s": result.sim_time,
        "wall_time_s": result.wall_time,
        "realtime_factor": result.realtime_factor,
        "metrics": metrics,
        "config": prepared.config(),
        "versions": versions(),
    }
    if result.message:
        summary["message"] = result.message
    files = []
    if plots and result.trace.t.size:
        files = [p.name for p in experiment.plots(result, prepared.rig, prepared.params, out_dir)]
    summary["files"] = sorted(files + [p.name for p in (recorder.paths.values() if recorder else [])]
                              + ["summary.json"])
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return summary


def _json_default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _progress_bar(total: float, label: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="sim s", file=sys.stderr, leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]")


def default_out_dir(name: str) -> Path:
    return Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
