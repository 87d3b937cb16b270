"""Experiments: a rig + controllers in named slots + a protocol + metrics, runnable from the command line.

An :class:`Experiment` declares its own parameters (``--set`` keys, typed and bounded), its controller
slots (:class:`~leg_testbench.control.Slot`) and the protocol's inputs to them, builds the devices
and the shipped controllers for a rig, and turns one run (:class:`RunContext`) into metrics and
plots. :func:`run_experiment` does the rest: resolving overrides and controllers, recording,
``summary.json``.
"""

from __future__ import annotations

import fnmatch
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import controller_spec
from .control import Controller, ControllerContext, SignalInfo, Slot
from .errors import BadInput
from .rig import Param, Rig, RigDefinition, resolve_params
from .sensing import SensorSuite
from .sim import Device, RunResult, Runner, SafetyCheck, combine_checks, joint_range_check, rig_io
from .slots import SlotBank, slot_io

ControllerFactory = Callable[[ControllerContext], Controller]


def initial_perturbation_param(what: str, high: float = 0.1) -> Param:
    """The ``initial_perturbation`` setting of a walking or chaotic experiment (DESIGN: a walking claim
    must hold with the initial state perturbed by 1e-9)."""
    return Param("initial_perturbation", 0.0, "m, rad", f"std of a perturbation of the initial positions ({what}), "
                 "drawn from the run's seed; walking is chaotic: check a claim over seeds with e.g. 1e-9", 0.0, high)


def perturbed(initial: Mapping[str, float], std: float, seed: int) -> dict[str, float]:
    """``initial`` with every position moved by N(0, std²), drawn in key order from ``seed``."""
    if not std > 0:
        return dict(initial)
    import numpy as np

    rng = np.random.default_rng(seed)
    return {k: v + std * float(rng.standard_normal()) for k, v in initial.items()}


@dataclass
class Setup:
    """What an experiment hands the runner.

    ``controllers`` maps each slot to the factory of its shipped controller (called with the slot's
    :class:`ControllerContext`); ``inputs`` are the protocol's signals to the controllers
    (:class:`~leg_testbench.sim.Input`). ``controller`` alone is the older form: one slot named
    ``controller`` that reads every sensor. ``state`` holds what the protocol measured or built for this
    one run (a calibration, a fitted model) for metrics() and plots(): never module-level state.
    """

    controller: Controller | None = None
    devices: Sequence[Device] = ()
    initial_qpos: Mapping[str, float] = field(default_factory=dict)
    safety: SafetyCheck | None = None
    probes: Sequence = ()  # experiment-side measurements to trace and record (see sim.Probe)
    controllers: Mapping[str, ControllerFactory] = field(default_factory=dict)
    inputs: Sequence = ()
    state: dict[str, Any] = field(default_factory=dict)
    files: Sequence[str | Path] = ()  # data files the protocol read (summary.json: input_files, SHA-256)
    # wall-clock seconds of named protocol work inside setup() (a calibration, a fit, an optimisation):
    # summary.json's timing lists them apart from "setup"
    timing: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class DurationNeed:
    """What a run shorter than ``seconds`` loses: the metrics matching ``metrics`` (fnmatch patterns,
    ``"*"``: all) are null, because ``why``. ``fatal``: a shorter run cannot work at all (an evaluation or
    fit window longer than the run), which is bad input before any work."""

    seconds: float
    metrics: tuple[str, ...] = ("*",)
    why: str = "its metrics"
    fatal: bool = False

    def matches(self, metric: str) -> bool:
        return any(fnmatch.fnmatchcase(metric, pattern) for pattern in self.metrics)

    def requirement(self) -> str:
        return f"--duration >= {self.seconds:.4g} s ({self.why})"

    def describe(self) -> str:
        """'all metrics need --duration >= 4.25 s (why)', 'x_* need ...', 'x needs ...'."""
        what = "all metrics" if self.metrics == ("*",) else ", ".join(self.metrics)
        one = len(self.metrics) == 1 and not any(c in self.metrics[0] for c in "*?[")
        return f"{what} {'needs' if one else 'need'} {self.requirement()}"


LEGACY_SLOT = Slot("controller", "the experiment's controller (all sensors, all actuators)")


@dataclass
class RunContext:
    """One run, as metrics() and plots() see it: nothing of it lives on the experiment object."""

    result: RunResult
    rig: Rig
    params: Mapping[str, Any]
    setup: Setup
    seed: int
    baseline: RunResult | None = None


class Experiment:
    """Base class; subclasses set the class attributes and implement ``setup`` and ``metrics``."""

    name: str = ""
    rig: str = ""
    controller: str = ""
    description: str = ""
    duration: float = 10.0  # default [s]
    # The shortest run [s] whose metrics are all defined at the default parameters (0: any run); a
    # shorter --duration is warned about and summary.json's ``warnings`` name the null metrics.
    # duration_needs() gives the needs for a run's own parameters (and which are fatal).
    min_duration: float = 0.0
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
    # Controller slots, the first is the main one (``--controller SPEC`` replaces it); empty: one
    # slot "controller" over all sensors and actuators. See slot_table() for rig-dependent slots.
    slots: tuple[Slot, ...] = ()
    # The protocol's inputs to the controllers (names in y, units, ranges).
    inputs: tuple[SignalInfo, ...] = ()
    # What `compare` overlays and summarises (trace columns; metric names). Empty: chosen for you.
    main_signals: tuple[str, ...] = ()
    main_metrics: tuple[str, ...] = ()

    def implied_defaults(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """Defaults that follow from what the user set (e.g. a mode with its own parameter set);
        the user's own values still win. Default: none."""
        return {}

    def with_defaults(self, overrides: Mapping[str, Any] | None) -> dict[str, Any]:
        """The user's overrides over the experiment's rig defaults and its implied defaults: what
        every path that resolves a run's parameters starts from."""
        given = {**self.rig_defaults, **(overrides or {})}
        return {**self.rig_defaults, **self.implied_defaults(given), **(overrides or {})}

    def slot_table(self, rig: Rig, p: Mapping[str, Any]) -> tuple[Slot, ...]:
        """The slots of a run with these parameters (default: the class's ``slots``)."""
        return self.slots or (LEGACY_SLOT,)

    def input_table(self, rig: Rig, p: Mapping[str, Any]) -> tuple[SignalInfo, ...]:
        """The protocol inputs of a run with these parameters (default: the class's ``inputs``)."""
        return self.inputs

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        """The durations this run's metrics (or protocol) need, for the parameters ``p`` (cheap: no rig
        is built). Default: all metrics need ``min_duration``."""
        return (DurationNeed(float(self.min_duration)),) if self.min_duration > 0 else ()

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        raise NotImplementedError

    def baseline(self, p: Mapping[str, Any]) -> Mapping[str, Any] | None:
        """Overrides for a comparison run with the same seed (e.g. a feature switched off), or None.

        When given, run_experiment also runs the baseline (unrecorded) and hands it to metrics()."""
        return None

    def metrics(self, run: RunContext) -> dict[str, Any]:
        raise NotImplementedError

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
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
    slots: tuple[Slot, ...] = ()
    controllers: dict[str, Controller] = field(default_factory=dict)  # slot -> its controller
    controller: Controller | None = None  # what the runner calls (one slot's, or a SlotBank)
    specs: dict[str, str] = field(default_factory=dict)  # slot -> SPEC ("default" or the user's)

    def runner(self, recorder=None, progress=None) -> Runner:
        margin = self.rig.definition.joint_range_margin
        rig_safety = joint_range_check(self.rig.model, margin(self.rig.params)) if margin else None
        return Runner(self.rig, self.controller, sensors=self.sensors,
                      devices=self.rig.devices + tuple(self.setup.devices),
                      recorder=recorder, safety=combine_checks(rig_safety, self.setup.safety), progress=progress,
                      probes=self.setup.probes, inputs=self.setup.inputs)

    def config(self) -> dict[str, Any]:
        return {**self.rig.params, **self.params}

    def context(self, result: RunResult, baseline: RunResult | None = None) -> RunContext:
        return RunContext(result, self.rig, self.params, self.setup, self.seed, baseline)

    def metrics(self, result: RunResult, baseline: RunResult | None = None) -> dict[str, Any]:
        return self.experiment.metrics(self.context(result, baseline))


def check_slots(experiment: Experiment, slots: Sequence[Slot], io: RigIO) -> None:
    """A slot must name sensors, inputs and actuators the run has (an experiment's own mistake)."""
    for slot in slots:
        try:
            slot_io(io, slot)
        except KeyError as exc:
            raise RuntimeError(f"{experiment.name}: slot {slot.name!r}: {exc.args[0]}") from None


def prepare(experiment: Experiment, overrides: Mapping[str, Any] | None = None, seed: int = 0,
            duration: float | None = None, rig_cache: dict | None = None,
            controllers: Mapping[str, Any] | None = None) -> Prepared:
    """Resolve overrides, build the rig, the experiment's setup and a controller for every slot.
    The experiment's parameters ``p`` also carry ``duration_s``, the run's length, for protocols that
    precompute tables.

    ``controllers`` maps slot names to a SPEC string, a class or function, or "default" (see
    :mod:`leg_testbench.controller_spec`); slots not named get their shipped controller.
    ``rig_cache`` (a dict kept by the caller) reuses a compiled rig when the rig's own overrides
    are unchanged, so an optimiser's worker compiles its model once for many candidates."""
    from .registry import get_rig

    rig_def = get_rig(experiment.rig)
    exp_over, rig_over = split_overrides(experiment, rig_def, experiment.with_defaults(overrides))
    params = resolve_params(experiment.params + (SCENE_PARAM,), exp_over, what=f"{experiment.name} experiment")
    params["duration_s"] = float(experiment.duration if duration is None else duration)
    key = (rig_def.name, params["scene"], tuple(sorted((k, str(v)) for k, v in rig_over.items())))
    rig = rig_cache.get(key) if rig_cache is not None else None
    if rig is None:
        rig = Rig(rig_def, rig_over, scene=params["scene"] or None)
        if rig_cache is not None:
            rig_cache[key] = rig
    slots = experiment.slot_table(rig, params)
    chosen = dict(controllers or {})
    unknown = sorted(set(chosen) - {s.name for s in slots})
    if unknown:
        raise BadInput(f"{experiment.name} has no controller slot {unknown[0]!r}; slots: "
                       f"{', '.join(s.name for s in slots)} (main: {slots[0].name})")
    setup = experiment.setup(rig, params, seed)
    factories = dict(setup.controllers)
    if setup.controller is not None:
        shipped = setup.controller
        factories.setdefault(slots[0].name, lambda ctx: shipped)
    missing = [s.name for s in slots if s.name not in factories]
    if missing:
        raise RuntimeError(f"{experiment.name}: setup() gave no controller for slot {missing[0]!r}")
    inputs = tuple(info for source in setup.inputs for info in source.infos)
    declared = tuple(experiment.input_table(rig, params))
    if [i.name for i in inputs] != [i.name for i in declared]:
        raise RuntimeError(f"{experiment.name}: setup() inputs {[i.name for i in inputs]} differ from the "
                           f"declared {[i.name for i in declared]}")
    devices = rig.devices + tuple(setup.devices)
    full_params = {**rig.params, **params}
    periods = {s.name: float(s.period or rig.definition.control_period) for s in slots}
    # sensor infos do not depend on the period; the suite is rebuilt below if the controllers' differs
    sensors = SensorSuite(rig.model, rig.sensor_specs, min(periods.values()), seed=seed)
    io = rig_io(rig, sensors, inputs, devices)
    check_slots(experiment, slots, io)
    built: dict[str, Controller] = {}
    for slot in slots:
        ctx = ControllerContext(slot.name, slot_io(io, slot), full_params, seed, periods[slot.name], factories[slot.name])
        built[slot.name] = controller_spec.build(chosen.get(slot.name), ctx)
    controller = (built[slots[0].name] if len(slots) == 1 and slots[0].sensors is None and slots[0].actuators is None
                  else SlotBank(slots, [built[s.name] for s in slots], io))
    period = float(controller.period)
    if period != sensors.period:
        sensors = SensorSuite(rig.model, rig.sensor_specs, period, seed=seed)
    specs = {s.name: controller_spec.describe_spec(chosen.get(s.name, controller_spec.DEFAULT)) for s in slots}
    return Prepared(experiment, rig, params, setup, sensors, seed, tuple(slots), built, controller, specs)


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for dist in ("leg-testbench", "mujoco", "numpy", "scipy", "rerun-sdk", "foxglove-sdk", "mcap"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def experiment_params(experiment: Experiment, overrides: Mapping[str, Any] | None = None,
                      duration: float | None = None) -> dict[str, Any]:
    """The run's parameters as prepare() resolves them (rig and experiment, ``duration_s``), without
    building the rig or the setup: what duration_needs() sees."""
    from .registry import get_rig

    rig_def = get_rig(experiment.rig)
    exp_over, rig_over = split_overrides(experiment, rig_def, experiment.with_defaults(overrides))
    params = resolve_params(experiment.params + (SCENE_PARAM,), exp_over, what=f"{experiment.name} experiment")
    params["duration_s"] = float(experiment.duration if duration is None else duration)
    rig_params = resolve_params(rig_def.params, rig_over, what=f"{rig_def.name} rig")
    return {**rig_params, **params}


def check_duration_needs(experiment: Experiment, params: Mapping[str, Any]) -> list[DurationNeed]:
    """Bad input if the run's duration is shorter than a fatal need; the needs it falls short of."""
    duration = params["duration_s"]
    needs = [n for n in experiment.duration_needs(params) if duration < n.seconds - 1e-9]
    for need in needs:
        if need.fatal:
            raise BadInput(f"--duration {duration:g} s is too short for {experiment.name}: it needs "
                           f"{need.requirement()}")
    return needs


def metric_warnings(name: str, metrics: Mapping[str, Any], short: Sequence[DurationNeed], duration: float,
                    status: str, scored: bool) -> list[str]:
    """summary.json's ``warnings``: each need the duration falls short of, with the metrics it left null,
    then every other null (NaN, inf) metric, and an empty metrics table, with the reason where known."""
    out: list[str] = []
    null = [k for k, v in metrics.items() if v is None]
    explained: set[str] = set()
    for need in short:
        hit = [k for k in null if k not in explained and need.matches(k)]
        explained.update(hit)
        if hit:
            lost = f"{hit[0]} is null: it needs" if len(hit) == 1 else f"{', '.join(hit)} are null: they need"
            out.append(f"{name}: {lost} {need.requirement()}; got {duration:g} s")
        else:
            out.append(f"{name}: {need.describe()}; got {duration:g} s")
    rest = [k for k in null if k not in explained]
    if rest:
        one = len(rest) == 1
        why = (f"the run's data do not define {'it' if one else 'them'}" if status == "ok"
               else f"the run stopped early: {status}")
        out.append(f"{name}: {', '.join(rest)} {'is' if one else 'are'} null ({why})")
    if not metrics:
        out.append(f"{name}: no metrics (" + ("the run stopped before any metric: " + status if not scored
                                             else "the run's data define none") + ")")
    return out


def _finite(value: Any) -> Any:
    """NaN and inf become None (JSON null), in nested tables too."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if type(value).__module__ == "numpy" and getattr(value, "dtype", None) is not None and value.dtype.kind == "f" \
            and value.ndim == 0 and not math.isfinite(float(value)):
        return None  # a numpy float32 scalar (float64 is a float)
    return value


class _Clock:
    """Contiguous wall-clock phases of one command: each lap() closes the phase that ran since the last."""

    def __init__(self, started: float | None = None):
        self.start = time.perf_counter() if started is None else started
        self.last = self.start
        self.parts: dict[str, float] = {}

    def lap(self, part: str) -> float:
        now = time.perf_counter()
        self.add(part, now - self.last)
        self.last = now
        return now

    def add(self, part: str, seconds: float) -> None:
        if seconds != 0.0:
            self.parts[part] = self.parts.get(part, 0.0) + seconds

    def move(self, source: str, part: str, seconds: float) -> None:
        """Book ``seconds`` of what ran as ``source`` under ``part`` instead (what setup() reported)."""
        seconds = max(0.0, min(float(seconds), self.parts.get(source, 0.0)))
        self.add(source, -seconds)
        self.add(part, seconds)

    def total(self) -> float:
        return self.last - self.start


class _TimedRecorder:
    """The recorder, with the wall time spent in it (scene, samples, flushing, closing) counted."""

    def __init__(self, recorder):
        self._recorder = recorder
        self.seconds = 0.0
        self.due = recorder.due  # asked at every physics step: the recorder's own method, no wrapper

    def __getattr__(self, name):
        return getattr(self._recorder, name)

    def _timed(self, method, *args):
        t0 = time.perf_counter()
        try:
            return method(*args)
        finally:
            self.seconds += time.perf_counter() - t0

    def open(self, *args):
        return self._timed(self._recorder.open, *args)

    def sample(self, *args):
        return self._timed(self._recorder.sample, *args)

    def flush_if_full(self):  # where the compiled loop took the samples: their flush
        return self._timed(self._recorder.flush_if_full)

    def close(self):
        return self._timed(self._recorder.close)


TIMING_ORDER = ("setup", "calibration", "fitting", "optimisation", "simulation", "recording", "baseline", "metrics",
                "plots")


def format_timing(summary: Mapping[str, Any]) -> str:
    """'12.3 s (setup 0.5, simulation 9.1, ...)': the command's wall time and its parts."""
    parts = summary.get("timing") or {}
    order = [k for k in TIMING_ORDER if k in parts] + [k for k in parts if k not in TIMING_ORDER]
    inner = ", ".join(f"{k} {parts[k]:.2f}" for k in order if parts[k] >= 0.005)
    return f"{summary['wall_time_s']:.2f} s" + (f" ({inner} s)" if inner else "")


def run_experiment(experiment: Experiment, *, out_dir: Path | None, overrides: Mapping[str, Any] | None = None,
                   seed: int = 0, duration: float | None = None, rerun: bool = True, mcap: bool = True,
                   progress: bool = False, plots: bool = True, controllers: Mapping[str, Any] | None = None,
                   keep_result: bool = False, unique_out: bool = False,
                   warn: Callable[[str], None] | None = None, started: float | None = None) -> dict[str, Any]:
    """Run one experiment; returns the summary, also written as summary.json into out_dir (with the
    recordings and plots). ``out_dir=None`` writes nothing; ``unique_out`` takes the first of
    out_dir, out_dir-2, out_dir-3, ... that this process creates itself (default directories).
    ``keep_result`` adds the RunResult under the key ``"result"`` (not JSON; for the Python API).

    A duration shorter than one of the experiment's fatal needs (Experiment.duration_needs) is bad
    input before any work; one shorter than another need is passed to ``warn`` (one line each) before
    the run, and summary.json's ``warnings`` name the metrics that came out null and why.
    ``wall_time_s`` runs from ``started`` (a time.perf_counter() value, default: this call) to the end,
    ``timing`` splits it into setup, calibration (what setup() reported), simulation, recording,
    baseline, metrics and plots (those that apply)."""
    clock = _Clock(started)
    from .record import Recorder

    check_run_inputs(duration, seed)
    short = check_duration_needs(experiment, experiment_params(experiment, overrides, duration))
    prepared = prepare(experiment, overrides, seed, duration, controllers=controllers)
    if warn is not None:  # after prepare(): a bad input (a controller SPEC...) is the one line printed
        for need in short:
            warn(f"{experiment.name}: {need.describe()}; got {prepared.params['duration_s']:g} s")
    duration = prepared.params["duration_s"]
    check_trace_memory(prepared, duration)
    if out_dir is not None:
        out_dir = claim_out_dir(Path(out_dir), unique=unique_out)
    else:
        rerun = mcap = plots = False
    recorder = Recorder(out_dir, rerun=rerun, mcap=mcap, name=f"leg_testbench-{experiment.name}") if (rerun or mcap) else None
    timed = _TimedRecorder(recorder) if recorder is not None else None
    bar = _progress_bar(duration, experiment.name) if progress else None
    clock.lap("setup")
    for part, seconds in prepared.setup.timing.items():
        clock.move("setup", part, seconds)
    try:
        runner = prepared.runner(timed, progress=(lambda t: bar.update(t - bar.n)) if bar else None)
        result = runner.run(duration, prepared.setup.initial_qpos)
    finally:
        if bar is not None:
            bar.close()
        clock.lap("simulation")
        if timed is not None:
            clock.move("simulation", "recording", timed.seconds)
    baseline = None
    baseline_overrides = experiment.baseline(prepared.params)
    # the comparison run also follows a run that stopped in a way the experiment scores (a fall)
    if baseline_overrides is not None and (result.status == "ok" or result.status in experiment.scored_statuses):
        comparison = prepare(experiment, {**(overrides or {}), **baseline_overrides}, seed, duration,
                             controllers=controllers)
        baseline = comparison.runner().run(duration, comparison.setup.initial_qpos)
        clock.lap("baseline")
        for part, seconds in comparison.setup.timing.items():  # its own calibration, fit...: counted as such
            clock.move("baseline", part, seconds)
    run = prepared.context(result, baseline)
    scored = bool(result.trace.t.size) and result.status not in ("controller_error", "interrupted", "write_failed")
    metrics = experiment.metrics(run) if scored else {}
    metrics = {k: _finite(v) for k, v in metrics.items()}
    warnings = metric_warnings(experiment.name, metrics, short, duration, result.status, scored)
    summary = {
        "experiment": experiment.name,
        "rig": experiment.rig,
        "controller": dict(prepared.specs),
        "status": result.status,
        "seed": seed,
        "sim_time_s": result.sim_time,
        "wall_time_s": None,  # the whole command, filled in below
        "realtime_factor": result.realtime_factor,
        "metrics": metrics,
        "warnings": warnings,
        "config": prepared.config(),
        "versions": versions(),
    }
    if result.message:
        summary["message"] = result.message
    if prepared.setup.files:
        summary["input_files"] = [{"path": str(Path(f).resolve()), "sha256": sha256(f)} for f in prepared.setup.files]
    clock.lap("metrics")
    files = []
    if out_dir is not None and plots and scored:
        files = [p.name for p in experiment.plots(run, out_dir)]
        clock.lap("plots")
    summary["wall_time_s"] = clock.total()
    summary["timing"] = {k: clock.parts[k] for k in TIMING_ORDER if k in clock.parts}
    summary["timing"].update({k: v for k, v in clock.parts.items() if k not in summary["timing"]})
    if out_dir is not None:
        summary["files"] = sorted(files + [p.name for p in (recorder.paths.values() if recorder else [])]
                                  + ["summary.json"])
        try:
            (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=json_default) + "\n")
        except OSError as exc:  # a full disk: the run's outcome is still printed and returned
            summary["status"], summary["message"] = "write_failed", f"{out_dir / 'summary.json'}: {exc.strerror}"
    if out_dir is not None:
        summary["out_dir"] = str(out_dir)
    if keep_result:
        summary["result"] = result
    return summary


def sha256(path: str | Path) -> str:
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


MAX_TRACE_FRACTION = 0.5  # of this machine's memory that one run's control-rate trace may take


def check_duration(duration: float | None) -> None:
    """A --duration (of a run, an evaluation, a timing) is a finite number of seconds > 0, or None."""
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise BadInput(f"--duration must be a finite number of seconds > 0, got {duration}")


def check_run_inputs(duration: float | None, seed: int) -> None:
    check_duration(duration)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise BadInput(f"--seed must be a non-negative integer, got {seed}")


def check_trace_memory(prepared: Prepared, duration: float) -> None:
    """Refuse a run whose trace (one row per control tick) cannot fit in memory."""
    rows = duration / float(prepared.controller.period)
    columns = (len(prepared.sensors.names) + sum(len(s.infos) for s in prepared.setup.inputs)
               + prepared.rig.model.nu + prepared.rig.model.njnt
               + sum(len(p.names) for p in prepared.setup.probes))
    need = rows * columns * 8.0
    try:
        have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        have = 8 * 2**30
    if need > MAX_TRACE_FRACTION * have:
        raise BadInput(f"--duration {duration:g} s would need {need / 2**30:.3g} GiB for the control-rate trace "
                       f"({rows:.3g} ticks x {columns} columns); this machine has {have / 2**30:.3g} GiB")


def claim_out_dir(path: Path, unique: bool = False) -> Path:
    """Create the run's directory; with ``unique``, one that no other run has (path, path-2, ...)."""
    try:
        if not unique:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / f".write-test-{os.getpid()}"
            probe.touch()  # a read-only directory (or file system) is bad input now, not a failure later
            probe.unlink()
            return path
        path.parent.mkdir(parents=True, exist_ok=True)
        for k in range(1, 10_000):
            candidate = path if k == 1 else path.with_name(f"{path.name}-{k}")
            try:
                candidate.mkdir()  # exclusive: fails if another run made it first
                return candidate
            except FileExistsError:
                continue
        raise BadInput(f"no free output directory next to {path}")
    except FileExistsError:
        raise BadInput(f"--out {path}: exists and is not a directory") from None
    except NotADirectoryError:
        raise BadInput(f"--out {path}: a parent is not a directory") from None
    except PermissionError:
        raise BadInput(f"--out {path}: not writable") from None
    except OSError as exc:  # a read-only file system, ...
        raise BadInput(f"--out {path}: cannot write there ({exc.strerror})") from None


def json_default(value: Any) -> Any:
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
