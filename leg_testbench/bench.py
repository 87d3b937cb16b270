"""``leg-testbench bench``: overhead ratios measured in one process, on the same model.

- ``bare_us_per_step``: a bare Python ``mj_step`` loop on the rig's model (the limit), replaying the
  bench experiment's own trajectory: before each step it restores the state that step started from in
  the run (positions, velocities, solver warm start, after the devices' writes such as a treadmill's
  belt wrap) and the controls and applied forces the run used, so the physics is timed in the same
  contact states (an open-loop replay drifts off the run: the running foot's sole left the belt and
  the bare loop timed 1.3 contacts a step instead of 7.2). The cost of those writes is measured alone
  and subtracted;
- ``controller_us_per_step``: the runner with sensors and the rig's bench experiment's controller;
- ``controller_vs_bare`` = bare / controller (1.0 would be free control);
- ``recording_us_per_step`` and ``recording_vs_none`` = runner without / with both recorders at 100 Hz;
- ``realtime_factor``: simulated / wall time of the bench experiment with recording, as a user runs it;
- where the time goes per control tick: ``sensors_us_per_tick``, ``controller_us_per_tick`` (with
  ``compiled_loop`` 1, the compiled loop's own sensor and controller kernels, repeated in one compiled
  loop at a run's end state; else the Python read and ``step``);
- ``evaluations_per_hour_per_core``: one evaluation of the rig's campaign experiment (the one with a
  cost metric, at its default duration, as ``optimize`` runs it) after a warm-up, as evaluations an
  hour on one core; absent when the rig has no campaign experiment.
Every timing runs once to warm up (imports, numba kernels, caches) and then ``repeats`` times; a
figure is the best of the repeats, the usual way to reject scheduler noise, and ``*_spread`` is
(worst − best) / best of those repeats, so a noisy machine shows itself.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from numba import njit, types

from . import compiled
from .experiment import prepare
from .record import Recorder


# what a step starts from: physics state and the solver's warm start
_START = mujoco.mjtState.mjSTATE_FULLPHYSICS | mujoco.mjtState.mjSTATE_WARMSTART
# CPU time of this process (all its threads: a recorder's writer counts), so that other processes
# on the machine do not distort a ratio; under no load it equals the wall time of a one-thread loop.
_clock = time.process_time
_MAX_REPLAY_STEPS = 20_000  # enough for a per-step figure; bounds the capture's memory


class _Capture:
    """A device that records, for every step of the run, the state it started from and the inputs it
    used. Listed last, so its ``post_step`` sees the other devices' writes (a belt wrap)."""

    def __init__(self, model: mujoco.MjModel, capacity: int):
        self.start = np.zeros((capacity + 1, mujoco.mj_stateSize(model, _START)))
        self.ctrl = np.zeros((capacity, model.nu))
        self.qfrc = np.zeros((capacity, model.nv))
        self.xfrc = np.zeros((capacity, model.nbody, 6))
        self.n = 0

    def reset(self, model, data) -> None:  # runs after the rig's and experiment's devices
        mujoco.mj_getState(model, data, self.start[0], _START)
        self.n = 0

    def control(self, model, data) -> None:
        pass

    def post_step(self, model, data) -> None:
        if self.n < len(self.ctrl):
            self.ctrl[self.n] = data.ctrl
            self.qfrc[self.n] = data.qfrc_applied
            self.xfrc[self.n] = data.xfrc_applied
            self.n += 1
            mujoco.mj_getState(model, data, self.start[self.n], _START)


def _interleaved_best(fns, repeats: int) -> list[tuple[float, float]]:
    """(best, spread) of each of ``fns``, timed in turn within each repeat (after one warm-up call of
    each): a machine whose speed drifts over minutes then slows every figure of a repeat alike, where
    timing one figure's repeats after the other's would put the drift into their ratio (recording
    once timed 1.4x faster than no recording that way)."""
    for fn in fns:
        fn()
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, own in zip(fns, times):
            own.append(fn())
    return [(min(own), (max(own) - min(own)) / min(own) if min(own) > 0 else 0.0) for own in times]


def _best(fn, repeats: int) -> tuple[float, float]:
    """(best, spread) of ``repeats`` timings after one warm-up call; spread = (worst − best) / best."""
    return _interleaved_best([fn], repeats)[0]


_mj_setState = types.ExternalFunction("mj_setState", types.void(types.uintp, types.uintp, types.uintp, types.intc))
_mj_step = types.ExternalFunction("mj_step", types.void(types.uintp, types.uintp))


@njit(cache=True)
def _replay(mp, dp, n, states, stride, sig, C, Q, X, ctrl, qfrc, xfrc, step_too):
    """The bare loop: each step's start state and inputs written, then mj_step (or not)."""
    for i in range(n):
        _mj_setState(mp, dp, states + i * stride, sig)
        ctrl[:] = C[i]
        qfrc[:] = Q[i]
        xfrc[:] = X[i]
        if step_too:
            _mj_step(mp, dp)


def bench_rig(rig_name: str, duration: float | None = None, repeats: int = 3,
              evaluations: bool = True) -> dict[str, float]:
    from .registry import get_experiment
    from .registry import get_rig

    definition = get_rig(rig_name)
    experiment = get_experiment(definition.bench_experiment)
    overrides = dict(definition.bench_overrides)
    prepared = prepare(experiment, overrides, seed=0)
    duration = experiment.duration if duration is None else duration
    model = prepared.rig.model
    steps = int(round(duration / model.opt.timestep))

    capture = _Capture(model, min(steps, _MAX_REPLAY_STEPS))
    runner = prepared.runner()
    runner.devices = runner.devices + (capture,)
    runner.run(duration, prepared.setup.initial_qpos)
    replay_steps = capture.n

    def replay(step_too: bool) -> float:
        """CPU time per step of the captured inputs replayed with ``mj_step`` (or, without, the same
        state and input writes alone, which are subtracted: they are the replay's, not the physics'),
        in one compiled loop (the runner's own loop is compiled: a Python loop around ``mj_step`` would
        add its own microseconds to the limit)."""
        data = mujoco.MjData(model)
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(None)
        S = capture.start
        try:
            if compiled.AVAILABLE:
                t0 = _clock()
                _replay(np.uintp(model._address), np.uintp(data._address), replay_steps, np.uintp(S.ctypes.data),
                        S.strides[0], int(_START), capture.ctrl, capture.qfrc, capture.xfrc.reshape(len(capture.xfrc), -1),
                        data.ctrl, data.qfrc_applied, data.xfrc_applied.reshape(-1), step_too)
                return (_clock() - t0) / max(replay_steps, 1)
            ctrl, qfrc, xfrc = data.ctrl, data.qfrc_applied, data.xfrc_applied
            C, Q, X = capture.ctrl, capture.qfrc, capture.xfrc
            set_state, step = mujoco.mj_setState, mujoco.mj_step
            t0 = _clock()
            for i in range(replay_steps):
                set_state(model, data, S[i], _START)
                ctrl[:] = C[i]
                qfrc[:] = Q[i]
                xfrc[:] = X[i]
                if step_too:
                    step(model, data)
            return (_clock() - t0) / max(replay_steps, 1)
        finally:
            mujoco.set_mjcb_control(previous)

    def with_controller(record: bool) -> float:
        """CPU time of the stepping loop per physics step actually taken (a rig may stop early: a
        fall, a safety stop); building the runner and the resets before the first step not counted."""
        p = prepare(experiment, overrides, seed=0, duration=duration)
        with tempfile.TemporaryDirectory() as tmp:
            recorder = Recorder(Path(tmp), rerun=True, mcap=True) if record else None
            result = p.runner(recorder).run(duration, p.setup.initial_qpos)
            status.append(result.status)
            loops.append(result.loop)
            return result.cpu_time / max(result.steps, 1)

    status: list[str] = []
    loops: list[str] = []
    # The best of each loop, then their difference: the best of the differences would pick the
    # repeat whose writes-only loop happened to run slow, down to a negative physics time.
    (replay_s, bare_spread), (writes_s, _), (control_s, control_spread), (record_s, record_spread) = \
        _interleaved_best([lambda: replay(True), lambda: replay(False), lambda: with_controller(False),
                           lambda: with_controller(True)], repeats)
    bare_s = replay_s - writes_s
    compiled_loop = bool(loops) and all(loop == "compiled" for loop in loops)
    if not bare_s > 0:
        raise RuntimeError(f"bench: the physics timed {bare_s * 1e6:.2f} µs a step ({replay_s * 1e6:.2f} µs "
                           f"with the replay's writes, {writes_s * 1e6:.2f} µs without); the machine is too "
                           f"busy to time {rig_name}")

    # Where the time goes, per control tick. With the compiled loop: its sensor and controller kernels,
    # called as the loop calls them, at the end state of a run (where every part has its compiled form).
    runner = prepared.runner()
    ticks = int(round(duration / prepared.controller.period))
    groups = None
    if compiled_loop:
        p = prepare(experiment, overrides, seed=0, duration=duration)
        runner = p.runner()
        runner.run(duration, p.setup.initial_qpos)
        groups = runner.compiled_parts()
    if groups is not None:
        sense, decide = compiled.repeat(groups["sensors"]), compiled.repeat(groups["controller"])
        sense(1)
        decide(1)

        def sensing() -> float:
            t0 = _clock()
            sense(ticks)
            return _clock() - t0

        def control() -> float:
            t0 = _clock()
            decide(ticks, runner.rig.data.time)
            return _clock() - t0
    else:
        runner.rig.reset(prepared.setup.initial_qpos)
        runner.controller.reset(runner.io)
        runner.sensors.reset(runner.rig.data)
        frame = runner.frame
        sensor_values = frame.values[:len(runner.sensors.names)]  # the protocol inputs follow the sensors

        def sensing() -> float:
            t0 = _clock()
            for _ in range(ticks):
                runner.sensors.read(runner.rig.data, sensor_values)
            return _clock() - t0

        def control() -> float:
            step = runner.controller.step
            t0 = _clock()
            for k in range(ticks):
                step(k * 1e-3, frame)
            return _clock() - t0

    sensors_s, _ = _best(sensing, repeats)
    controller_s, _ = _best(control, repeats)
    us = 1e6
    figures = {
        "bare_us_per_step": bare_s * us,
        "controller_us_per_step": control_s * us,
        "controller_vs_bare": bare_s / control_s,
        "recording_us_per_step": record_s * us,
        "recording_vs_none": control_s / record_s,
        "bare_spread": bare_spread,
        "controller_spread": control_spread,
        "recording_spread": record_spread,
        "realtime_factor": model.opt.timestep / record_s,
        "run_completed": float(all(s == "ok" for s in status)),  # 0: the bench run stopped early
        "bare_replay_steps": float(replay_steps),
        "sensors_us_per_tick": sensors_s / ticks * us,
        "controller_us_per_tick": controller_s / ticks * us,
        "physics_steps_per_tick": float(np.round(prepared.controller.period / model.opt.timestep)),
        "compiled_loop": float(compiled_loop),  # 1: the run went on in the compiled loop (tick parts: its kernels)
    }
    if evaluations:
        rate = evaluations_per_hour(rig_name)
        if rate is not None:
            figures["evaluations_per_hour_per_core"] = rate
    return figures


def campaign_experiment(rig_name: str):
    """The rig's campaign experiment: its bench experiment if that has a cost metric and tunable
    parameters, else the first of the rig's experiments that has; None if none has."""
    from .registry import experiment_names, get_experiment, get_rig

    candidates = [get_experiment(get_rig(rig_name).bench_experiment)]
    candidates += [e for e in map(get_experiment, experiment_names()) if e.rig == rig_name]
    return next((e for e in candidates if e.cost_metric and e.tunable), None)


def evaluations_per_hour(rig_name: str) -> float | None:
    """Evaluations an hour on one core of the rig's campaign experiment at its default duration and
    nominal parameters, timed after a short warm-up evaluation (rig compiled, kernels loaded)."""
    from .optimize.backends import EvaluationSpec, evaluate

    experiment = campaign_experiment(rig_name)
    if experiment is None:
        return None
    nominal: dict[str, float] = {}  # no candidate values: the declared defaults
    evaluate(EvaluationSpec(experiment.name, {}, experiment.cost_metric, 0, 0.05), 0, nominal)
    t0 = _clock()
    evaluate(EvaluationSpec(experiment.name, {}, experiment.cost_metric, 0, None), 0, nominal)
    return 3600.0 / (_clock() - t0)


def bench_optimizer(experiment: str = "int2bot-squat", duration: float = 2.0, evaluations: int = 16,
                    workers: int = 2) -> dict[str, float]:
    """Evaluations per second of a short rig evaluation: 1 worker, ``workers`` local processes, and
    (when Ray is installed) ``workers`` Ray tasks on a local Ray; each pool is warmed up first."""
    from .registry import get_experiment

    from .optimize.backends import EvaluationSpec, make_backend

    exp = get_experiment(experiment)
    spec = EvaluationSpec(exp.name, {}, exp.cost_metric, 0, duration)
    rng = np.random.default_rng(0)
    names = list(exp.tunable)
    low = np.array([exp.tunable[n][0] for n in names])
    high = np.array([exp.tunable[n][1] for n in names])

    def tasks(n: int):
        return [(i, dict(zip(names, low + rng.random(len(names)) * (high - low)))) for i in range(n)]

    def rate(kind: str, n_workers: int) -> float:
        backend = make_backend(kind, spec, n_workers)
        try:
            list(backend.run(tasks(n_workers)))  # warm-up: start workers, import, compile the rig
            t0 = time.perf_counter()
            list(backend.run(tasks(evaluations)))
            return evaluations / (time.perf_counter() - t0)
        finally:
            backend.close()

    one = rate("local", 1)
    many = rate("local", workers)
    out = {"evals_per_s_1_worker": one, f"evals_per_s_{workers}_workers": many,
           "parallel_efficiency": many / (workers * one), "evaluation_sim_s": duration}
    try:
        import ray  # noqa: F401
    except ImportError:
        return out
    ray_rate = rate("ray", workers)
    out[f"ray_evals_per_s_{workers}_workers"] = ray_rate
    out["ray_vs_local"] = ray_rate / many
    return out
