"""The runner: one controller in the physics loop, at its own period, with zero-order hold.

Each physics step is split at the point where MuJoCo would call ``mjcb_control``: ``mj_step1``
(positions, velocities, their sensors), then the plant's devices (treadmill belts, SEA loops, ...)
and, at each controller period, the sensor models, the controller and its held commands, then
``mj_step2`` (actuation, constraints, integration). This is the same computation as ``mj_step`` with a
control callback, bit for bit (tested), without the cost of a Python callback at every step and
without a global callback that a controller's own ``mj_forward`` on another MjData would re-enter.
No ``mjcb_control`` is installed during a run (a previous one is restored afterwards). Drive limits
are applied at every step. The main loop checks for divergence and safety limits and feeds the
recorder. Everything per step works on preallocated arrays; between control ticks a step costs its
devices and two comparisons.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol, runtime_checkable
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numba import njit

from . import compiled, kernels
from .actuators import DriveLimits
from .control import Controller, RigIO, SignalFrame, SignalInfo, values_at
from .errors import ControllerFault, Interrupted, SimulationFailed
from .rig import Rig
from .sensing import SensorSuite
from .slots import command_problem

_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_CHUNK_WALL_S = 0.05  # wall time [s] of the compiled loop's longest chunk (how soon a signal is handled)
# MuJoCo resets the state (or zeroes a bad control) and counts a warning; any of these ends the run.
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC,
              mujoco.mjtWarning.mjWARN_BADCTRL)
_BAD_STATE_IDX = np.array([int(w) for w in _BAD_STATE], dtype=np.intp)
_BAD_QPOS, _BAD_QVEL, _BAD_QACC, _BAD_CTRL = (int(w) for w in _BAD_STATE)


@dataclass
class Trace:
    """Control-rate samples of a run: time plus named columns."""

    names: tuple[str, ...]
    t: np.ndarray
    values: np.ndarray  # (n, len(names))

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no trace column {name!r}; columns: {list(self.names)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.names


@dataclass
class RunResult:
    status: str  # "ok" or the failure ("diverged", "safety_stop", ...)
    message: str
    sim_time: float
    wall_time: float
    steps: int
    trace: Trace
    drive_saturation: dict[str, float] = field(default_factory=dict)  # fraction of steps saturated
    cpu_time: float = 0.0  # CPU time of the process in the stepping loop alone [s] (bench figures)
    signum: int | None = None  # the signal that stopped the run (status "interrupted"), else None
    loop: str = "python"  # "compiled" when the run went on in the compiled loop (leg_testbench.compiled)

    @property
    def realtime_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


SafetyCheck = Callable[[mujoco.MjData], str | None]  # returns a reason to stop, or None


@runtime_checkable
class Device(Protocol):
    """Plant physics that MuJoCo alone does not have (DESIGN.md "The loop"): a treadmill's belts, a
    series-elastic actuator's torque loop, a hydraulic damper, a simulated human's muscles.

    ``control`` runs inside the control callback at every physics step, before the controller;
    optional members: ``post_step(model, data)`` right after each step (with ``post_step_before_tick
    = True`` only after a step that the next control tick follows: for a device that measures the stepped
    state for the tick to read, and need not pay that at every step), and
    ``owned_actuators(model) -> indices`` for actuators the device drives itself (the runner neither
    offers them to a controller nor overwrites them).
    """

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...


class Probe(Protocol):
    """An experiment-side measurement, read at every control tick into the trace and recordings
    (``probes/<name>``), but not shown to the controller: ground truth, a simulated human, GRF.

    A probe with ``after_step = True`` is read right after the physics step that starts at the
    tick instead of inside the control callback. Then everything MuJoCo derives (body poses,
    force/torque sensors, contact forces, qacc) comes from one and the same forward pass; inside
    the callback acceleration-stage values still belong to the previous step.
    """

    names: tuple[str, ...]

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None: ...


class Input(Protocol):
    """A protocol input (DESIGN.md "Controller slots"): what the protocol gives a controller to do its
    job (the squat reference and its derivatives, a gait phase, a belt speed set-point), read at every
    control tick into ``y`` after the sensors, under its own names (``reference/knee``, ...), and traced
    and recorded under the same names. ``infos`` gives each name's unit and range, as for a sensor."""

    infos: tuple[SignalInfo, ...]

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None: ...


def commanded_actuators(model: mujoco.MjModel, names: Sequence[str], devices: Sequence) -> tuple[str, ...]:
    """The actuators a controller commands: all but those a device drives itself (treadmill belts,
    series-elastic motors, ...), which the runner must neither offer nor overwrite."""
    owned = {model.actuator(int(i)).name for d in devices if hasattr(d, "owned_actuators")
             for i in d.owned_actuators(model)}
    return tuple(n for n in names if n not in owned)


def rig_io(rig: Rig, sensors: SensorSuite, inputs: Sequence[SignalInfo], devices: Sequence) -> RigIO:
    """Everything a run offers its controllers: the rig's sensors, the protocol's inputs and the
    actuators that no device drives itself."""
    model = rig.model
    commanded = commanded_actuators(model, rig.actuator_names(), devices)
    units = rig.definition.actuator_units
    return RigIO(rig=rig.name, sensors=sensors.infos + tuple(inputs),
                 actuators=tuple(actuator_info(model, rig.actuator_id(n), units.get(n)) for n in commanded),
                 constants=rig.constants)


class JointRangeCheck:
    """Stop when a limited hinge/slide joint is beyond its range by more than ``margin`` [rad or m]:
    the soft limit gave way, as a limit switch would report on hardware."""

    def __init__(self, model: mujoco.MjModel, joints: Sequence[int], margin: float):
        self.margin = margin
        self._adr = np.array([model.jnt_qposadr[j] for j in joints], dtype=np.intp)
        self._low = model.jnt_range[joints, 0] - margin
        self._high = model.jnt_range[joints, 1] + margin
        self._names = [model.joint(j).name for j in joints]

    def __call__(self, data: mujoco.MjData) -> str | None:
        q = data.qpos[self._adr]
        outside = (q < self._low) | (q > self._high)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            return (f"joint {self._names[i]!r} at {q[i]:.3f} beyond its range "
                    f"[{self._low[i] + self.margin:.3f}, {self._high[i] - self.margin:.3f}]")
        return None

    def compiled(self, model: mujoco.MjModel, data: mujoco.MjData):
        """The test as a compiled-loop part (True: outside; Python then writes the message)."""
        return (compiled.Call(_outside_range, (data.qpos, self._adr.astype(np.int64), self._low, self._high)),)


@njit(cache=True)
def _outside_range(qpos, adr, low, high):
    for i in range(adr.shape[0]):
        q = qpos[adr[i]]
        if q < low[i] or q > high[i]:
            return True
    return False


def joint_range_check(model: mujoco.MjModel, margin: float) -> SafetyCheck | None:
    """A :class:`JointRangeCheck` over every limited scalar joint, or None without one."""
    joints = [j for j in range(model.njnt) if model.jnt_limited[j] and int(model.jnt_type[j]) in _SCALAR_JOINTS]
    return JointRangeCheck(model, joints, margin) if joints else None


class CombinedCheck:
    """Several safety checks; the first reason given wins."""

    def __init__(self, checks):
        self.checks = tuple(checks)

    def __call__(self, data: mujoco.MjData) -> str | None:
        for c in self.checks:
            reason = c(data)
            if reason:
                return reason
        return None

    def compiled(self, model: mujoco.MjModel, data: mujoco.MjData):
        calls = []
        for c in self.checks:
            fn = getattr(c, "compiled", None)
            part = fn(model, data) if fn is not None else None
            if part is None:
                return None
            calls += part
        return tuple(calls)


def combine_checks(*checks: SafetyCheck | None) -> SafetyCheck | None:
    active = [c for c in checks if c is not None]
    if len(active) <= 1:
        return active[0] if active else None
    return CombinedCheck(active)


class Runner:
    """Runs one controller on one rig. Build once, ``run()`` once."""

    def __init__(self, rig: Rig, controller: Controller, *, sensors: SensorSuite,
                 devices: Sequence[Device] = (), recorder=None, safety: SafetyCheck | None = None,
                 progress: Callable[[float], None] | None = None, probes: Sequence[Probe] = (),
                 inputs: Sequence[Input] = ()):
        self.rig, self.controller, self.sensors = rig, controller, sensors
        self.probes = tuple(probes)
        self.inputs = tuple(inputs)
        input_infos = tuple(info for source in self.inputs for info in source.infos)
        self.devices = tuple(devices)
        for device in self.devices:
            if not isinstance(device, Device):
                raise TypeError(f"{type(device).__name__} is not a Device (reset(model, data), control(model, data))")
        self.recorder = recorder
        self.safety = safety
        self.progress = progress
        model = rig.model
        self.io = rig_io(rig, sensors, input_infos, self.devices)
        self.command_names = tuple(a.name for a in self.io.actuators)
        self._get_commands = values_at(self.command_names)
        self.frame = SignalFrame(sensors.names + tuple(i.name for i in input_infos))
        self._n_sensors = len(sensors.names)  # the inputs follow the sensors in the frame
        self._sensor_values = self.frame.values[:self._n_sensors]
        self._input_slices, start = [], len(sensors.names)
        for source in self.inputs:
            self._input_slices.append((source, slice(start, start + len(source.infos))))
            start += len(source.infos)
        self.drives = DriveLimits.for_actuators(model, self.command_names, rig.drives)
        self.hold = np.zeros(len(self.command_names))
        self._period = float(controller.period)
        if not self._period > 0:
            raise ValueError("controller period must be > 0")
        self._next_tick = 0.0
        scalar_joints = [j for j in range(model.njnt) if int(model.jnt_type[j]) in _SCALAR_JOINTS]
        self._joint_qpos = np.array([model.jnt_qposadr[j] for j in scalar_joints], dtype=np.intp)
        self._joint_names = tuple(model.joint(j).name for j in scalar_joints)
        adr = self._joint_qpos
        contiguous = adr.size > 0 and np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size))
        self._joint_qpos_range = slice(int(adr[0]), int(adr[0]) + adr.size) if contiguous else None

    # -- a control tick, between mj_step1 and mj_step2 ------------------------------------------
    def _callback(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """The loop body as an ``mjcb_control`` callback: the reference the split step is tested
        against (used under :func:`leg_testbench.kernels.reference_implementations`)."""
        if data is not self.rig.data:
            return  # a controller's own MjData (its mj_forward calls the global callback too)
        for device in self.devices:
            device.control(model, data)
        if data.time >= self._next_tick - 1e-9:
            self._tick(data)
            self.drives.apply_unlimited(data, self.hold)
        self.drives.apply_limited(data, self.hold)

    def _tick(self, data: mujoco.MjData) -> None:
        t = data.time
        values = self.frame.values
        self.sensors.read(data, self._sensor_values)
        for source, where in self._input_slices:
            source.read(t, data, values[where])
        try:
            command = self.controller.step(t, self.frame)
        except SimulationFailed:
            raise
        except Exception as exc:  # noqa: BLE001 - a controller's fault ends the run, not the program
            raise ControllerFault(f"controller step at t={t:.4f} s: {type(exc).__name__}: {exc}") from exc
        hold = self.hold
        try:  # one tuple, one array write: per-element numpy writes cost ~0.2 us each
            commanded = self._get_commands(command)
            hold[:] = commanded
            total = sum(commanded)
        except (KeyError, TypeError, ValueError):
            raise ControllerFault(command_problem(command, self.command_names, "controller")) from None
        if len(command) != len(self.command_names):
            raise ControllerFault(command_problem(command, self.command_names, "controller"))
        if not math.isfinite(total) and not np.isfinite(hold).all():  # one float test per tick
            i = int(np.flatnonzero(~np.isfinite(hold))[0])
            raise ControllerFault(f"controller commanded {self.command_names[i]} = {hold[i]} at t={t:.4f} s")
        self._next_tick += self._period
        row = self._rows[self._n]
        row[0] = t
        row[1:self._off_cmd] = values
        row[self._off_cmd:self._off_sig] = hold
        try:
            if self._signal_values is not None:  # the controller's own array, in its signals' key order
                row[self._off_sig:self._off_true] = self._signal_values()
            elif self._signal_keys:
                row[self._off_sig:self._off_true] = self._get_signals(self.controller.signals())
            else:
                self.controller.signals()
        except Exception as exc:  # noqa: BLE001 - signals() must keep the keys it had at reset
            raise ControllerFault(f"controller signals() at t={t:.4f} s: {type(exc).__name__}: {exc}") from exc
        if self._joint_qpos_range is not None:  # a slice copy costs a third of a gather
            row[self._off_true:self._off_probe] = self._qpos[self._joint_qpos_range]
        else:
            self._qpos.take(self._joint_qpos, out=row[self._off_true:self._off_probe])
        for probe, (start, stop) in self._probe_slices:
            probe.read(t, data, row[start:stop])
        self._tick_time = t
        self._last, self._last_index = row, self._n
        if self._n + 1 < len(self._rows):
            self._n += 1

    # -- the loop --------------------------------------------------------------------------------
    def run(self, duration: float, initial_qpos: Mapping[str, float] | None = None,
            wall_timeout: float | None = None) -> RunResult:
        """Simulate ``duration`` seconds; ``wall_timeout`` [s] stops the run with status "timeout"."""
        model, data = self.rig.model, self.rig.data
        self.rig.reset(initial_qpos)
        for device in self.devices:
            device.reset(model, data)
        self.sensors.reset(data)
        for source in self.inputs:
            if hasattr(source, "reset"):
                source.reset(model, data)
        self._fast_used = False
        self._chunk_steps = 1000  # the longest chunk of the compiled loop, adapted to ~_CHUNK_WALL_S
        reset_fault = None  # raised inside the loop below, so that the recordings open and close
        self._signal_values = None
        try:
            self.controller.reset(self.io)
            signal_keys = tuple(self.controller.signals().keys())
            self._signal_values = _signal_values(self.controller, signal_keys)
        except Exception as exc:  # noqa: BLE001
            signal_keys = ()
            reset_fault = exc if isinstance(exc, SimulationFailed) else ControllerFault(
                f"controller reset: {type(exc).__name__}: {exc}")
        self._signal_keys = signal_keys
        self._get_signals = values_at(signal_keys)
        names = (("time",) + tuple(f"sensors/{n}" for n in self.sensors.names)
                 + tuple(info.name for source in self.inputs for info in source.infos)
                 + tuple(f"commands/{n}" for n in self.command_names)
                 + tuple(f"controller/{k}" for k in signal_keys)
                 + tuple(f"true/{j}" for j in self._joint_names)
                 + tuple(f"probes/{n}" for probe in self.probes for n in probe.names))
        self._off_cmd = 1 + len(self.frame.names)
        self._off_sig = self._off_cmd + len(self.command_names)
        self._off_true = self._off_sig + len(signal_keys)
        self._off_probe = self._off_true + len(self._joint_names)
        self._probe_slices, self._late_probes, start = [], [], self._off_probe
        for probe in self.probes:
            slot = (probe, (start, start + len(probe.names)))
            (self._late_probes if getattr(probe, "after_step", False) else self._probe_slices).append(slot)
            start += len(probe.names)
        self._tick_time = None
        n_ticks = int(math.floor(duration / self._period + 1e-9)) + 2
        self._rows = np.zeros((n_ticks, len(names)))
        self._n = 0
        self._next_tick = data.time
        self._last, self._last_index = self._rows[0], 0
        steps_total = int(round(duration / model.opt.timestep))
        post, before_tick = self._stepped_devices()
        late = self._late_probes
        recorder = self.recorder
        if recorder is not None:
            recorder.open(model, names[1:])
        status, message, steps, signum = "ok", "", 0, None
        self._warnings = data.warning.number  # a live view into MjData
        warnings0 = int(self._warnings[_BAD_STATE_IDX].sum())
        previous = mujoco.get_mjcb_control()
        wall0, cpu0 = time.perf_counter(), time.process_time()
        deadline = wall0 + wall_timeout if wall_timeout is not None else None
        self._deadline, self._warnings0, self._wall_timeout = deadline, warnings0, wall_timeout
        # Divergence and safety are checked every ~5 ms of simulated time (at least every step).
        check_every = max(1, int(round(0.005 / model.opt.timestep)))
        progress_every = max(1, steps_total // 100)
        self._qpos = data.qpos  # a view into MjData, valid for the life of data
        devices, tick, drives, hold = self.devices, self._tick, self.drives, self.hold
        limited = drives.apply_limited if len(drives.limited) else None
        fast = None
        try:
            if reset_fault is not None:
                raise reset_fault
            split = kernels.enabled()
            # split: mj_step1 would call an installed callback on this data; reference: ours
            mujoco.set_mjcb_control(None if split else self._callback)
            step1, step2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
            # the compiled loop (leg_testbench.compiled) takes over after the first tick, where a
            # controller has done its start-up work in Python; None: every part's Python form
            fast, retry = None, kernels.compiled_loop()
            attempt = 0  # the step at which to ask the parts for their compiled forms (again)
            steps = 0
            while steps < steps_total:
                if retry and steps >= attempt and self._n >= 1:
                    fast, retry = compiled.build(self, model, data, post, before_tick)
                    self._fast_used = self._fast_used or fast is not None
                    attempt = steps - steps % check_every + check_every  # a LATER: at the next check
                if fast is not None:
                    steps, fault = self._advance(fast, data, steps, steps_total, check_every, progress_every)
                    if fault is not None:
                        raise fault
                    if data.time >= fast.valid_until - 1e-12:  # a part's form ends here: Python, then ask again
                        fast.sync()
                        fast, retry, attempt = None, True, steps
                    continue
                steps += 1
                if split:
                    step1(model, data)
                    # what the control callback does: devices, then the controller at its ticks
                    for device in devices:
                        device.control(model, data)
                    if data.time >= self._next_tick - 1e-9:
                        tick(data)
                        drives.apply_unlimited(data, hold)
                    if limited is not None:
                        limited(data, hold)
                    step2(model, data)
                else:
                    step(model, data)
                for device in post:
                    device.post_step(model, data)
                if before_tick and data.time >= self._next_tick - 1e-9:  # the next step starts a tick
                    for device in before_tick:
                        device.post_step(model, data)
                if self._tick_time is not None:
                    for probe, (start, stop) in late:
                        probe.read(self._tick_time, data, self._last[start:stop])
                    self._tick_time = None
                self._after_step(data, steps, check_every, steps % progress_every == 0)
        except SimulationFailed as failure:
            status, message = failure.status, str(failure)
        except (KeyboardInterrupt, Interrupted) as stop:
            import signal as _signal

            signum = int(stop.signum) if isinstance(stop, Interrupted) else int(_signal.SIGINT)
            status, message = "interrupted", f"interrupted by {_signal.Signals(signum).name} at t={data.time:.4f} s"
        finally:
            if fast is not None:
                fast.sync()
            mujoco.set_mjcb_control(previous)
            if recorder is not None:
                recorder.close()  # its last batch and footer are part of the run's cost
            wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        rows = self._rows[: self._n]
        # views of the one row buffer, not copies: a copy doubled a long run's peak memory (a GH walker
        # tick every 0.05 ms is 20,000 rows a simulated second); the next run allocates its own buffer
        trace = Trace(names[1:], rows[:, 0], rows[:, 1:])
        saturation = {name: float(self.drives.saturated_steps[i]) / max(steps, 1)
                      for i, name in enumerate(self.command_names)}
        return RunResult(status, message, float(data.time), wall, steps, trace, saturation, cpu, signum,
                         "compiled" if self._fast_used else "python")

    def compiled_parts(self) -> dict | None:
        """After a run: the compiled loop's calls by group (``sensors``, ``controller``, ...) at the
        run's end state, or None where that state has no compiled loop (bench times the parts)."""
        fast, _ = compiled.build(self, self.rig.model, self.rig.data, *self._stepped_devices())
        return fast.groups if fast is not None else None

    def _stepped_devices(self) -> tuple[list, list]:
        """(devices stepped after every physics step, those stepped only before a tick)."""
        stepped = [d for d in self.devices if hasattr(d, "post_step")]
        before_tick = [d for d in stepped if getattr(d, "post_step_before_tick", False)]
        return [d for d in stepped if d not in before_tick], before_tick

    def _after_step(self, data: mujoco.MjData, steps: int, check_every: int, progress_due: bool) -> None:
        """What follows a physics step: the recorder's sample, the checks, the progress bar."""
        recorder = self.recorder
        if recorder is not None and recorder.due(data.time):
            recorder.sample(data.time, data, self._last[1:])
        if steps % check_every == 0:
            reason = self._check(data, self._warnings0)
            if reason is not None:
                raise reason
            if self._deadline is not None and time.perf_counter() > self._deadline:
                raise SimulationFailed("timeout", f"wall-clock limit of {self._wall_timeout} s reached "
                                                  f"at t={data.time:.4f} s")
        if progress_due and self.progress is not None:
            self.progress(data.time)

    def _advance(self, fast: compiled.CompiledRun, data: mujoco.MjData, steps: int, steps_total: int,
                 check_every: int, progress_every: int) -> tuple[int, Exception | None]:
        """Run the compiled loop up to the next point where Python has work: (steps done, counting a
        step a bad command ended, as the Python loop does; that fault).
        The loop checks divergence and a compiled safety check itself (every ``check_every`` steps, as
        Python does); a chunk ends at a recorder sample (at its full buffer where the loop samples), a
        progress step, a Python check (a safety check without a compiled form, the wall clock), a random
        stream used up, a bad command, a failed check; what follows its last step is :meth:`_after_step`."""
        # a chunk lasts ~_CHUNK_WALL_S of wall time at most: Python handles a signal (Ctrl-C, SIGTERM)
        # only between chunks, and a whole unrecorded run was one chunk
        n = min(steps_total - steps, self._chunk_steps)
        if fast.python_checks or self._deadline is not None:  # a Python safety check, the wall clock
            n = min(n, check_every - steps % check_every)
        if self.progress is not None:
            n = min(n, progress_every - steps % progress_every)
        sampled_in_python = self.recorder is not None and not fast.records
        stop_time = min(self.recorder.due_time() if sampled_in_python else math.inf, fast.valid_until - 1e-12)
        fast.next_tick[0] = self._next_tick
        fast.cursor[0], fast.cursor[1] = self._n, self._last_index
        wall0 = time.perf_counter()
        k, why = fast.advance(steps, n, stop_time, check_every)
        wall = time.perf_counter() - wall0
        if k >= 100 and wall > 0:
            self._chunk_steps = max(check_every, int(min(k * _CHUNK_WALL_S / wall, 1e12)))
        self._next_tick = float(fast.next_tick[0])
        self._n, self._last_index = int(fast.cursor[0]), int(fast.cursor[1])
        self._last = self._rows[self._last_index]
        if why == compiled.BAD_COMMAND:
            hold = self.hold
            i = int(np.flatnonzero(~np.isfinite(hold))[0])
            return steps + k + 1, ControllerFault(
                f"controller commanded {self.command_names[i]} = {hold[i]} at t={data.time:.4f} s")
        if why == compiled.NEED_NOISE:
            fast.refill()
        if fast.records:  # the loop took the samples: it hands back with a full buffer to flush
            self.recorder.flush_if_full()
        if k:  # what follows the chunk's last step (a check the loop found failed raises here, as Python's)
            try:
                self._after_step(data, steps + k, check_every,
                                 (steps + k) // progress_every > steps // progress_every)
            except SimulationFailed as failure:
                return steps + k, failure
        return steps + k, None

    def _check(self, data: mujoco.MjData, warnings0: int) -> SimulationFailed | None:
        # MuJoCo's own checks catch NaN/Inf/huge qpos, qvel, qacc and ctrl and count a warning.
        w = self._warnings  # four scalar reads: cheaper than a fancy index and a reduction
        if int(w[_BAD_QPOS]) + int(w[_BAD_QVEL]) + int(w[_BAD_QACC]) + int(w[_BAD_CTRL]) > warnings0:
            which = [w.name for w in _BAD_STATE if self._warnings[int(w)] > 0]
            return SimulationFailed("diverged", f"simulation diverged at t={data.time:.4f} s ({', '.join(which)})")
        if self.safety is not None:
            reason = self.safety(data)
            if reason:
                return SimulationFailed("safety_stop", f"safety stop at t={data.time:.4f} s: {reason}")
        return None


def _signal_values(controller, keys: Sequence[str]):
    """The controller's optional ``signal_values()`` (an array of its signals in the order of
    ``signals()``'s keys, for a controller that keeps them in one: one array copy a tick instead of a
    dict built and read back), or None. Checked once against ``signals()`` after reset."""
    fast = getattr(controller, "signal_values", None)
    if fast is None or not keys:
        return None
    values, signals = np.asarray(fast(), dtype=float), controller.signals()
    expected = np.array([signals[k] for k in keys], dtype=float)
    if values.shape != expected.shape or not np.array_equal(values, expected, equal_nan=True):
        raise ControllerFault(f"controller signal_values() gives {values.shape[0] if values.ndim else 'no'} values "
                              f"that differ from signals() ({len(keys)} keys: {', '.join(keys[:4])}, ...)")
    return fast


def actuator_info(model: mujoco.MjModel, i: int, unit: str | None = None) -> SignalInfo:
    low, high = (model.actuator_ctrlrange[i] if model.actuator_ctrllimited[i] else (-math.inf, math.inf))
    unit_given, unit = unit, "N m"
    if int(model.actuator_trntype[i]) == int(mujoco.mjtTrn.mjTRN_JOINT):
        joint = int(model.actuator_trnid[i, 0])
        slide = int(model.jnt_type[joint]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
        unit = "N" if slide else "N m"
        # a position or velocity servo (MuJoCo's <position>/<velocity>: affine bias -kp q or -kv q')
        # takes a set-point, not a force
        if int(model.actuator_biastype[i]) == int(mujoco.mjtBias.mjBIAS_AFFINE):
            if model.actuator_biasprm[i, 1] != 0:
                unit = "m" if slide else "rad"
            elif model.actuator_biasprm[i, 2] != 0:
                unit = "m/s" if slide else "rad/s"
    return SignalInfo(model.actuator(i).name, unit_given or unit, float(low), float(high))
