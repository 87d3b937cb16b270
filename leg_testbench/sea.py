"""Series elastic actuators (SEA): a motor side coupled to the link through a spring, and the drive's
own PI torque loop, as device physics.

Model (built in MJCF; names for joint ``J``)
-------------------------------------------
* link joint ``J``: the hinge of the driven link;
* rotor joint ``J_rotor``: a hinge on the same axis, on a (nearly massless) body of the link's parent;
  its ``armature`` is the motor side's inertia reflected to the link side (rotor + gear input × N²),
  its ``damping`` the motor side's viscous friction (link side units);
* fixed tendon ``J_spring`` = q_rotor − q_link with ``stiffness`` k and ``damping`` c: the spring. The
  torque it transmits to the link is τ_s = k (q_rotor − q_link) + c (q̇_rotor − q̇_link); a torque sensor
  on the spring (deflection × k) reads k (q_rotor − q_link);
* actuator ``J_torque_ref`` (zero gain, it applies nothing): its ctrl is the controller's torque reference;
* actuator ``J_motor`` on the rotor: the motor torque [N·m, link side], written by this device.

Loop (:class:`SeriesElasticActuators`, at every ``period``, default every physics step)
-------------------------------------------------------------------------------------
    τ̂ = k (q_rotor − q_link) + noise           (the torque sensor; uniform noise ± ``noise``)
    e = τ_ref − τ̂
    u = kp e + ki ∫e dt − kd (q̇_rotor − q̇_link)  (PI on the torque error; kd: deflection-rate damping
                                                 from the motor and link encoders, 0 = pure PI)
    τ_motor = clip(u, ±torque_limit), the integral frozen while saturated (anti-windup).

The reference is the ctrl of ``J_torque_ref`` as the runner last wrote it (the runner lets devices act
before it writes a new command, so a new reference reaches the loop one physics step later).

With the link held still (blocked output) the loop is linear, and :func:`blocked_output_step` gives
its step response from the figures alone:

    J θ̈ + (b + c + kd) θ̇ + k θ = kp (r − kθ) + ki ∫(r − kθ),   τ̂ = kθ
    τ̂/r = k (kp s + ki) / (J s³ + (b + c + kd) s² + k (1 + kp) s + k ki)

(J reflected rotor inertia, b rotor damping). It is stable when (b + c + kd)(1 + kp) > J ki.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from . import kernels

_NOISE_BLOCK = 1024  # loop ticks of sensor noise drawn at once
_NO_NOISE = np.zeros(0)


@dataclass(frozen=True)
class SEAFigures:
    """One SEA's figures, link-side units (the same for all joints of a rig unless given per joint)."""

    stiffness: float  # k [N m/rad]
    rotor_inertia: float  # J [kg m^2], reflected to the link side
    rotor_damping: float = 0.0  # b [N m s/rad]
    spring_damping: float = 0.0  # c [N m s/rad]
    kp: float = 1.0  # [-]
    ki: float = 0.0  # [1/s]
    kd: float = 0.0  # deflection-rate damping [N m s/rad]
    torque_limit: float = math.inf  # [N m]

    def characteristic(self) -> np.ndarray:
        """Coefficients (s³ … s⁰) of the blocked-output closed loop's denominator."""
        k = self.stiffness
        return np.array([self.rotor_inertia, self.rotor_damping + self.spring_damping + self.kd,
                         k * (1.0 + self.kp), k * self.ki])

    def is_stable(self) -> bool:
        return bool(np.all(np.roots(self.characteristic()).real < 0))


def blocked_output_step(fig: SEAFigures, t: np.ndarray, step: float = 1.0) -> np.ndarray:
    """Sensor torque k θ [N m] of the linear blocked-output loop for a step ``step`` of the reference at
    t = 0, at the times ``t`` [s] (continuous time, no saturation, no noise)."""
    from scipy.linalg import expm

    J, k = fig.rotor_inertia, fig.stiffness
    d = fig.rotor_damping + fig.spring_damping + fig.kd
    # state x = (θ, θ̇, ∫e); e = r − kθ
    A = np.array([[0.0, 1.0, 0.0],
                  [-(k + fig.kp * k) / J, -d / J, fig.ki / J],
                  [-k, 0.0, 0.0]])
    B = np.array([0.0, fig.kp / J, 1.0]) * step
    # x(t) = A⁻¹ (e^{At} − I) B, via the augmented exponential (A may be singular in general)
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = A, B
    out = np.empty(len(t))
    for i, ti in enumerate(np.asarray(t, dtype=float)):
        out[i] = k * expm(M * ti)[0, 3]
    return out


def rise_time(t: np.ndarray, y: np.ndarray, final: float, low: float = 0.1, high: float = 0.9) -> float:
    """10–90 % rise time [s] of y(t) towards ``final`` (first crossings; linear interpolation)."""
    def cross(level):
        target = level * final
        above = (y >= target) if final > 0 else (y <= target)
        i = int(np.argmax(above))
        if not above[i]:
            return math.nan
        if i == 0:
            return float(t[0])
        t0, t1, y0, y1 = t[i - 1], t[i], y[i - 1], y[i]
        return float(t0 + (target - y0) * (t1 - t0) / (y1 - y0))

    return cross(high) - cross(low)


def configure(spec: mujoco.MjSpec, joints: Sequence[str], fig: SEAFigures) -> None:
    """Write the figures into a spec's SEA elements (tendon stiffness/damping, rotor armature/damping,
    motor ctrlrange) before compiling."""
    for j in joints:
        ten = spec.tendon(f"{j}_spring")
        rot = spec.joint(f"{j}_rotor")
        mot = spec.actuator(f"{j}_motor")
        if ten is None or rot is None or mot is None:
            raise KeyError(f"SEA joint {j!r}: the model lacks {j}_spring, {j}_rotor or {j}_motor")
        ten.stiffness[0] = fig.stiffness  # MjSpec: (linear, and two nonlinear coefficients)
        ten.damping[0] = fig.spring_damping
        rot.armature = fig.rotor_inertia
        rot.damping[0] = fig.rotor_damping
        if math.isfinite(fig.torque_limit):
            mot.ctrlrange = [-fig.torque_limit, fig.torque_limit]


class SeriesElasticActuators:
    """The PI torque loops of a rig's SEA joints (module docstring): a device of the runner.

    ``noise``: amplitude [N m] of the uniform noise on the loop's own torque reading (the real loop
    sees the same noisy sensor as the controller; here each has its own draws of the same law).
    ``seed`` seeds that noise at every :meth:`reset`; an experiment may set it from the run's seed.
    ``align_rotors``: at reset, put each rotor at its link angle (spring relaxed).
    """

    def __init__(self, joints: Sequence[str], fig: SEAFigures, *, noise: float = 0.0, seed: int = 0,
                 period: float | None = None, align_rotors: bool = True):
        self.joints = tuple(joints)
        self.fig = fig
        self.noise = float(noise)
        self.seed = int(seed)
        self.period = period
        self.align_rotors = align_rotors
        n = len(self.joints)
        # the loop's state, one array for the kernel; rows: integral, the noisy torque reading [N m], the
        # commanded motor torque [N m, link side], the last torque reference [N m]
        self._loop_state = np.zeros((4, n))
        self.integral, self.measured, self.motor_torque, self.reference = self._loop_state
        self.saturated_steps = np.zeros(n, dtype=np.int64)

    @staticmethod
    def _ids(model: mujoco.MjModel, joints) -> tuple:
        obj = mujoco.mjtObj
        get = lambda kind, name: mujoco.mj_name2id(model, kind, name)
        out = []
        for j in joints:
            ids = (get(obj.mjOBJ_JOINT, j), get(obj.mjOBJ_JOINT, f"{j}_rotor"), get(obj.mjOBJ_TENDON, f"{j}_spring"),
                   get(obj.mjOBJ_ACTUATOR, f"{j}_torque_ref"), get(obj.mjOBJ_ACTUATOR, f"{j}_motor"))
            if min(ids) < 0:
                raise ValueError(f"SEA joint {j!r}: the model lacks {j}, {j}_rotor, {j}_spring, {j}_torque_ref or {j}_motor")
            out.append(ids)
        return tuple(out)

    def owned_actuators(self, model: mujoco.MjModel) -> tuple[int, ...]:
        """The motors: the loop writes them; the controller commands the ``J_torque_ref`` references."""
        return tuple(ids[4] for ids in self._ids(model, self.joints))

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        ids = self._ids(model, self.joints)
        self._lq = [int(model.jnt_qposadr[i[0]]) for i in ids]
        self._rq = [int(model.jnt_qposadr[i[1]]) for i in ids]
        self._lv = [int(model.jnt_dofadr[i[0]]) for i in ids]
        self._rv = [int(model.jnt_dofadr[i[1]]) for i in ids]
        self._ref = [i[3] for i in ids]
        self._mot = [i[4] for i in ids]
        self._k = [float(np.ravel(model.tendon_stiffness[i[2]])[0]) for i in ids]  # the compiled model's springs
        if self.align_rotors:
            for lq, rq in zip(self._lq, self._rq):
                data.qpos[rq] = data.qpos[lq]
            for lv, rv in zip(self._lv, self._rv):
                data.qvel[rv] = data.qvel[lv]
            mujoco.mj_forward(model, data)
        self.rng = np.random.default_rng(self.seed)
        self._loop_state[:] = 0.0
        self.saturated_steps[:] = 0
        self._dt = float(self.period if self.period else model.opt.timestep)
        self._next = np.array([float(data.time)])  # the next loop tick [s] (an array: the compiled loop shares it)
        for m in self._mot:
            data.ctrl[m] = 0.0
        # the kernel's tables: indices (link q, rotor q, link dof, rotor dof, reference, motor) and
        # figures (kp, ki, kd, torque limit, dt)
        self._use_kernel = kernels.enabled()
        self._index = np.array([self._lq, self._rq, self._lv, self._rv, self._ref, self._mot], dtype=np.int64)
        fig = self.fig
        self._gains = np.array([fig.kp, fig.ki, fig.kd, fig.torque_limit, self._dt])
        self._stiffness = np.array(self._k)
        self._noise_block = np.zeros((_NOISE_BLOCK if self.noise > 0 else 0, len(self._k)))  # refilled in place
        self._noise_cursor = np.zeros(2, dtype=np.int64)  # next row, rows drawn (shared with the compiled loop)
        self._views = (data.qpos, data.qvel, data.ctrl)  # views into this MjData, valid while it lives
        # _sea_tick's arguments after the time, for both loops (no noise: a block of one row, never read)
        block = self._noise_block if self.noise > 0 else np.zeros((1, len(self._k)))
        self._tick_args = (self._next, self._dt, *self._views, self._index, self._stiffness, self._gains, block,
                           self._noise_cursor, self.noise > 0, _NO_NOISE, self._loop_state, self.saturated_steps)

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if not self._use_kernel:
            nxt = self._next
            if data.time < nxt[0] - 1e-12:
                return  # zero-order hold between loop ticks (ctrl keeps the last motor torque)
            nxt[0] += self._dt
            self._control_reference(data)
            return
        cursor = self._noise_cursor
        if self.noise > 0 and cursor[0] >= cursor[1]:  # the next block, drawn before the tick that needs it
            self._refill_noise()
        _sea_tick(data.time, *self._tick_args)

    def _refill_noise(self) -> None:
        """The next block of torque-sensor noise, one row per loop tick (the same draws as one per tick)."""
        self._noise_block[:] = self.rng.uniform(-self.noise, self.noise, self._noise_block.shape)
        self._noise_cursor[:] = (0, len(self._noise_block))

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part (leg_testbench.compiled)."""
        if not self._use_kernel:
            return None
        from .compiled import Call, Form

        call = Call(_sea_tick, self._tick_args, with_time=True)
        return Form((call,), ((self._noise_cursor, self._refill_noise),) if self.noise > 0 else ())

    def _control_reference(self, data: mujoco.MjData) -> None:
        """One loop tick in plain Python (what :func:`_sea_loops` computes)."""
        fig, dt = self.fig, self._dt
        kp, ki, kd, lim = fig.kp, fig.ki, fig.kd, fig.torque_limit
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        noise = self.rng.uniform(-self.noise, self.noise, len(self._k)).tolist() if self.noise > 0 else None
        integral, measured, motor, reference = self.integral, self.measured, self.motor_torque, self.reference
        for i in range(len(self._k)):
            tau = self._k[i] * (qpos[self._rq[i]] - qpos[self._lq[i]])
            if noise is not None:
                tau += noise[i]
            r = ctrl[self._ref[i]]
            e = r - tau
            s = integral[i] + e * dt
            u = kp * e + ki * s - kd * (qvel[self._rv[i]] - qvel[self._lv[i]])
            if u > lim:
                u = lim
                self.saturated_steps[i] += 1
            elif u < -lim:
                u = -lim
                self.saturated_steps[i] += 1
            else:
                integral[i] = s  # anti-windup: integrate only while unsaturated
            ctrl[self._mot[i]] = u
            measured[i], motor[i], reference[i] = tau, u, r

    def spring_torque(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """True spring torque k (q_rotor − q_link) per joint [N m] (noise-free)."""
        return np.array([k * (data.qpos[r] - data.qpos[l]) for k, r, l in zip(self._k, self._rq, self._lq)])


@njit(cache=True)
def _sea_tick(t, next_tick, dt, qpos, qvel, ctrl, index, stiffness, gains, block, cursor, noisy, no_noise, state,
              saturated):
    """SeriesElasticActuators.control: at the loop's own ticks, this tick's noise row and :func:`_sea_loops`."""
    if t < next_tick[0] - 1e-12:
        return
    next_tick[0] += dt
    if noisy:
        noise = block[cursor[0]]
        cursor[0] += 1
    else:
        noise = no_noise
    _sea_loops(qpos, qvel, ctrl, index, stiffness, gains, noise, state, saturated)


@njit(cache=True)
def _sea_loops(qpos, qvel, ctrl, index, stiffness, gains, noise, state, saturated):
    """One tick of every SEA's PI torque loop (the reference's arithmetic, in the same order)."""
    kp, ki, kd, lim, dt = gains[0], gains[1], gains[2], gains[3], gains[4]
    for i in range(stiffness.shape[0]):
        tau = stiffness[i] * (qpos[index[1, i]] - qpos[index[0, i]])
        if noise.shape[0] > 0:
            tau += noise[i]
        r = ctrl[index[4, i]]
        e = r - tau
        s = state[0, i] + e * dt
        u = kp * e + ki * s - kd * (qvel[index[3, i]] - qvel[index[2, i]])
        if u > lim:
            u = lim
            saturated[i] += 1
        elif u < -lim:
            u = -lim
            saturated[i] += 1
        else:
            state[0, i] = s  # anti-windup: integrate only while unsaturated
        ctrl[index[5, i]] = u
        state[1, i] = tau
        state[2, i] = u
        state[3, i] = r
