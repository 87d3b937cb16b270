"""Sensor models: what the real machine measures, sampled at the control rate.

Each spec names a physical quantity in the MuJoCo data (a joint angle, a MuJoCo sensor, an actuator
force) and how the instrument distorts it: quantisation (encoder counts), seeded noise (Gaussian or
uniform), a pure delay in control ticks, and for encoders a velocity estimate by backward difference
of the quantised angle with a first-order low-pass, as a drive's FPGA would compute it.

:class:`SensorSuite` turns the specs into index tables once; a read is one compiled kernel call
over all channels (:func:`_measure_kernel`), with the noise drawn from the suite's generator in
blocks of ticks (the same numbers, in the same order, as a draw per tick). The numpy reference of the
same read (:meth:`SensorSuite._measure_reference`) is kept for the tests and for
:func:`leg_testbench.kernels.reference_implementations`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from . import kernels
from .control import SignalInfo

# sources of a channel in the kernel's tables
_QPOS, _SENSORDATA, _ACTUATOR_FORCE, _DERIVED = 0, 1, 2, 3
_SOURCE_CODE = {"qpos": _QPOS, "sensordata": _SENSORDATA, "actuator_force": _ACTUATOR_FORCE}
_NOISE_BLOCK = 512  # ticks of noise drawn at once


@dataclass(frozen=True)
class Noise:
    """Additive measurement noise: ``gaussian`` (amplitude = std) or ``uniform`` (in ±amplitude)."""

    amplitude: float = 0.0
    kind: str = "gaussian"

    def __post_init__(self):
        if self.kind not in ("gaussian", "uniform"):
            raise ValueError(f"noise kind must be 'gaussian' or 'uniform', got {self.kind!r}")
        if self.amplitude < 0:
            raise ValueError("noise amplitude must be >= 0")


@dataclass(frozen=True)
class Encoder:
    """Incremental/absolute encoder on a joint: angle quantised to 2π/counts_per_rev [rad] (on a
    slide joint: position [m] quantised to the same step, so ``counts_per_rev`` is counts per 2π m).

    With ``velocity`` set, a second output of that name carries the velocity estimate [rad/s or m/s].
    """

    name: str
    joint: str
    counts_per_rev: int
    velocity: str | None = None
    velocity_cutoff_hz: float = 100.0
    delay: float = 0.0  # [s]
    low: float = -math.inf
    high: float = math.inf


@dataclass(frozen=True)
class ForceSensor:
    """One component of a MuJoCo sensor (force, torque, actuatorfrc, touch...) with noise."""

    name: str
    mujoco_sensor: str
    unit: str = "N"
    component: int = 0
    scale: float = 1.0  # sign or unit conversion, applied before noise
    noise: Noise = Noise()
    quantum: float = 0.0
    delay: float = 0.0


@dataclass(frozen=True)
class ActuatorTorqueSensor:
    """Torque sensor on a drive: the force the actuator applies (data.actuator_force) with noise."""

    name: str
    actuator: str
    unit: str = "N m"
    noise: Noise = Noise()
    quantum: float = 0.0
    delay: float = 0.0


class SensorSuite:
    """Reads all of a rig's sensors into one array at every control tick."""

    def __init__(self, model: mujoco.MjModel, specs, period: float, seed: int = 0):
        self.period = float(period)
        self.rng = np.random.default_rng(seed)
        names: list[str] = []
        infos: list[SignalInfo] = []
        sources = {"qpos": ([], []), "sensordata": ([], []), "actuator_force": ([], [])}
        quantum, gauss, unif, delay, scale = [], [], [], [], []
        velocity_pairs: list[tuple[int, int]] = []
        cutoffs: list[float] = []

        def add(name, unit, src, index, q=0.0, noise=Noise(), dly=0.0, k=1.0, low=-math.inf, high=math.inf):
            if name in names:
                raise ValueError(f"duplicate sensor name {name!r}")
            out = len(names)
            names.append(name)
            infos.append(SignalInfo(name, unit, low, high))
            if src is not None:
                sources[src][0].append(index)
                sources[src][1].append(out)
            quantum.append(q)
            gauss.append(noise.amplitude if noise.kind == "gaussian" else 0.0)
            unif.append(noise.amplitude if noise.kind == "uniform" else 0.0)
            delay.append(int(round(dly / self.period)))
            scale.append(k)
            return out

        for spec in specs:
            if isinstance(spec, Encoder):
                jid = _require(model, mujoco.mjtObj.mjOBJ_JOINT, spec.joint, spec.name)
                slide = int(model.jnt_type[jid]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
                pos = add(spec.name, "m" if slide else "rad", "qpos", int(model.jnt_qposadr[jid]),
                          q=2 * math.pi / spec.counts_per_rev, dly=spec.delay, low=spec.low, high=spec.high)
                if spec.velocity:
                    vel = add(spec.velocity, "m/s" if slide else "rad/s", None, -1, dly=spec.delay)
                    velocity_pairs.append((vel, pos))
                    cutoffs.append(spec.velocity_cutoff_hz)
            elif isinstance(spec, ForceSensor):
                sid = _require(model, mujoco.mjtObj.mjOBJ_SENSOR, spec.mujoco_sensor, spec.name)
                if not 0 <= spec.component < model.sensor_dim[sid]:
                    raise ValueError(f"sensor {spec.name!r}: component {spec.component} out of range")
                add(spec.name, spec.unit, "sensordata", int(model.sensor_adr[sid]) + spec.component,
                    q=spec.quantum, noise=spec.noise, dly=spec.delay, k=spec.scale)
            elif isinstance(spec, ActuatorTorqueSensor):
                aid = _require(model, mujoco.mjtObj.mjOBJ_ACTUATOR, spec.actuator, spec.name)
                add(spec.name, spec.unit, "actuator_force", aid, q=spec.quantum, noise=spec.noise, dly=spec.delay)
            else:
                raise TypeError(f"unknown sensor spec {spec!r}")

        self.names = tuple(names)
        self.infos = tuple(infos)
        n = len(names)
        self._gather = [(src, np.array(idx, dtype=np.intp), np.array(out, dtype=np.intp))
                        for src, (idx, out) in sources.items() if idx]
        self._scale = np.array(scale)
        self._any_scale = bool(np.any(self._scale != 1.0))
        q = np.array(quantum)
        self._q_idx = np.flatnonzero(q > 0)
        self._q = q[self._q_idx]
        self._gauss = np.array(gauss)
        self._unif = np.array(unif)
        self._any_gauss = bool(np.any(self._gauss > 0))
        self._any_unif = bool(np.any(self._unif > 0))
        self._vel_out = np.array([v for v, _ in velocity_pairs], dtype=np.intp)
        self._vel_src = np.array([p for _, p in velocity_pairs], dtype=np.intp)
        nv = len(velocity_pairs)
        # the kernel's two tables (few arguments: each costs a call its unboxing)
        #   ints:   n, nv, any_scale, primed, source[n], index[n], velocity out[nv], velocity source[nv]
        #   floats: period, scale[n], quantum[n], gauss[n], uniform[n], alpha[nv], previous[nv], state[nv]
        self._ints = np.zeros(4 + 2 * n + 2 * nv, dtype=np.int64)
        self._floats = np.zeros(1 + 4 * n + 3 * nv)
        self._floats[0] = self.period
        vel = self._floats[1 + 4 * n:].reshape(3, nv)
        vel[0] = [math.exp(-2 * math.pi * fc * self.period) for fc in cutoffs]
        self._vel_alpha, self._prev_angle, self._vel_state = vel[0], vel[1], vel[2]  # views: shared state
        self._delay = np.array(delay, dtype=np.intp)
        self._any_delay = bool(np.any(self._delay > 0))
        self._ring = np.zeros((int(self._delay.max(initial=0)) + 1, n))
        self._head = 0
        self._cols = np.arange(n)
        self._now = np.zeros(n)
        self._primed = False
        ints = self._ints
        ints[0], ints[1], ints[2] = n, nv, int(self._any_scale)
        source, index = ints[4:4 + n], ints[4 + n:4 + 2 * n]
        source[:] = _DERIVED
        for src, idx, out in self._gather:
            source[out], index[out] = _SOURCE_CODE[src], idx
        ints[4 + 2 * n:4 + 2 * n + nv] = self._vel_out
        ints[4 + 2 * n + nv:] = self._vel_src
        self._floats[1:1 + 4 * n] = np.concatenate([self._scale, q, self._gauss, self._unif])
        self._noise_row = np.zeros((2, n))  # this tick's standard normals and uniforms in [-1, 1)
        self._noise_block = np.zeros((0, 2, n))  # drawn ahead (one kind of noise), refilled in place
        self._noise_cursor = np.zeros(2, dtype=np.int64)  # next row, rows drawn (shared with the compiled loop)
        self._use_kernel = kernels.enabled()
        self._views = None  # (data, its qpos, sensordata, actuator_force views), kept between ticks

    def reset(self, data: mujoco.MjData) -> None:
        """Start a new run: encoders read the current pose, filters and delay lines are filled."""
        self._use_kernel = kernels.enabled()
        self._primed = False
        self._vel_state[:] = 0.0
        self._measure(data)
        self._prev_angle[:] = self._now[self._vel_src]
        self._ring[:] = self._now
        self._primed = True

    def _measure(self, data: mujoco.MjData, into: np.ndarray | None = None) -> None:
        """Measure into ``self._now`` (or, with the kernel, straight into ``into``: every channel is
        written once the suite is primed, so the copy can be skipped)."""
        if not self._use_kernel:
            self._measure_reference(data)
            if into is not None:
                into[:] = self._now
            return
        if self._any_gauss or self._any_unif:
            self._draw_noise()
        self._ints[3] = self._primed
        views = self._views
        if views is None or views[0] is not data:  # MjData builds a new array view at every access
            views = self._views = (data, data.qpos, data.sensordata, data.actuator_force)
        _measure_kernel(views[1], views[2], views[3], self._ints, self._floats,
                        self._noise_row, self._now if into is None else into)

    def _draw_noise(self) -> None:
        """This tick's noise row. With one kind of noise, rows come from blocks drawn ahead: the
        generator yields the same numbers in the same order as one draw per tick; with both kinds
        the draws interleave per tick (normals, then uniforms), as the reference does."""
        n = self._now.size
        if self._any_gauss and self._any_unif:
            self._noise_row[0] = self.rng.standard_normal(n)
            self._noise_row[1] = self.rng.uniform(-1.0, 1.0, n)
            return
        cursor = self._noise_cursor
        if cursor[0] >= cursor[1]:
            self._refill_noise()
        self._noise_row = self._noise_block[cursor[0]]
        cursor[0] += 1

    def _refill_noise(self) -> None:
        """The next block of noise rows, drawn into the same array (the compiled loop holds it)."""
        n = self._now.size
        if len(self._noise_block) != _NOISE_BLOCK:
            self._noise_block = np.zeros((_NOISE_BLOCK, 2, n))
        if self._any_gauss:
            self._noise_block[:, 0] = self.rng.standard_normal((_NOISE_BLOCK, n))
        else:
            self._noise_block[:, 1] = self.rng.uniform(-1.0, 1.0, (_NOISE_BLOCK, n))
        self._noise_cursor[:] = (0, _NOISE_BLOCK)

    def compiled(self, data: mujoco.MjData, out: np.ndarray):
        """The read as a compiled-loop part (leg_testbench.compiled): (calls, noise cursor, refill),
        or None where the loop cannot take it (delay lines; both kinds of noise, drawn per tick)."""
        from .compiled import Call

        if not self._use_kernel or self._any_delay or (self._any_gauss and self._any_unif) or not self._primed:
            return None
        self._ints[3] = 1
        if self._any_gauss or self._any_unif:
            if not len(self._noise_block):
                self._refill_noise()
            block, cursor, refill = self._noise_block, self._noise_cursor, self._refill_noise
        else:  # no noise: one row of zeros, never used up
            block, cursor, refill = np.zeros((1, 2, out.size)), np.array([0, 2 ** 62], dtype=np.int64), None
        call = Call(_measure_compiled, (data.qpos, data.sensordata, data.actuator_force, self._ints, self._floats,
                                        block, cursor, out))
        return (call,), cursor, refill

    def _measure_reference(self, data: mujoco.MjData) -> None:
        """The read in numpy, channel groups at a time (what :func:`_measure_kernel` computes)."""
        now = self._now
        for src, idx, out in self._gather:
            now[out] = getattr(data, src)[idx]
        if self._any_scale:
            now *= self._scale
        if self._q_idx.size:
            now[self._q_idx] = np.round(now[self._q_idx] / self._q) * self._q
        if self._vel_out.size and self._primed:
            angle = now[self._vel_src]
            raw = (angle - self._prev_angle) / self.period
            self._prev_angle[:] = angle
            self._vel_state *= self._vel_alpha
            self._vel_state += (1.0 - self._vel_alpha) * raw
            now[self._vel_out] = self._vel_state
        if self._any_gauss:
            now += self._gauss * self.rng.standard_normal(now.size)
        if self._any_unif:
            now += self._unif * self.rng.uniform(-1.0, 1.0, now.size)

    def read(self, data: mujoco.MjData, out: np.ndarray) -> None:
        """One control tick: measure now, write (possibly delayed) readings into ``out``."""
        if not self._any_delay:
            self._measure(data, into=out)
            return
        self._measure(data)
        self._head = (self._head + 1) % self._ring.shape[0]
        self._ring[self._head] = self._now
        out[:] = self._ring[(self._head - self._delay) % self._ring.shape[0], self._cols]


@njit(cache=True)
def _measure_kernel(qpos, sensordata, actuator_force, ints, floats, noise, now):
    """One read of every channel into ``now`` (tables: SensorSuite.__init__), in the reference's order
    of operations: gather, scale, quantise (round half to even, as np.round), velocity estimate (once
    primed), Gaussian then uniform noise."""
    n, nv, any_scale, primed = ints[0], ints[1], ints[2], ints[3]
    period = floats[0]
    scale, quantum, gauss, unif = 1, 1 + n, 1 + 2 * n, 1 + 3 * n  # offsets into floats
    alpha, previous, state = 1 + 4 * n, 1 + 4 * n + nv, 1 + 4 * n + 2 * nv
    for c in range(n):
        src, i = ints[4 + c], ints[4 + n + c]
        if src == 0:
            now[c] = qpos[i]
        elif src == 1:
            now[c] = sensordata[i]
        elif src == 2:
            now[c] = actuator_force[i]
        if any_scale:
            now[c] *= floats[scale + c]
        q = floats[quantum + c]
        if q > 0.0:
            now[c] = np.rint(now[c] / q) * q
    if primed:
        for k in range(nv):
            angle = now[ints[4 + 2 * n + nv + k]]
            raw = (angle - floats[previous + k]) / period
            floats[previous + k] = angle
            a = floats[alpha + k]
            floats[state + k] = floats[state + k] * a + (1.0 - a) * raw
            now[ints[4 + 2 * n + k]] = floats[state + k]
    for c in range(n):
        g = floats[gauss + c]
        if g > 0.0:
            now[c] += g * noise[0, c]
    for c in range(n):
        u = floats[unif + c]
        if u > 0.0:
            now[c] += u * noise[1, c]


@njit(cache=True)
def _measure_compiled(qpos, sensordata, actuator_force, ints, floats, block, cursor, now):
    """:func:`_measure_kernel` with this tick's row of the noise block (the compiled loop's sensors)."""
    i = min(cursor[0], block.shape[0] - 1)
    _measure_kernel(qpos, sensordata, actuator_force, ints, floats, block[i], now)
    cursor[0] += 1


def _require(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, owner: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise ValueError(f"sensor {owner!r}: the model has no {kind.name[6:].lower()} named {name!r}")
    return idx
