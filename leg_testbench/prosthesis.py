"""Passive prosthesis device physics: a hydraulic knee damper with separate flexion and extension
settings (the Össur Mauch's two valves, seed 004 §3.5) and, optionally, the Mauch S-N-S's stance
control (its "swing and stance" mode, Kegel 1983).

MuJoCo's joint damping is one symmetric coefficient, so the damper is a device: at every physics
step (before the actuation stage) it writes the torque

    τ = -c q̇,   c = c_flexion while the knee flexes (q̇ > 0), c_extension while it extends,

into the ``general``/``motor`` actuator it owns on the knee (gear 1, so ctrl is the torque [N m];
the runner leaves owned actuators to their device, and recordings show the damper's torque as that
actuator's force). Hydraulic resistance rises with speed (Kegel 1983), here linearly; a quadratic
(orifice) law is ``exponent=2`` (τ = -c q̇|q̇|). The extension stop and the extension-assist spring
are MuJoCo-native (joint range and joint stiffness), see the rig's model card.

Stance control (``stance_flexion_damping`` > 0): a two-state valve. In *stance* the flexion
resistance is the high stance setting (the knee yields slowly under load instead of buckling); the
unit switches to *swing* when the extension stop carries a hyperextension moment of at least
``stance_release_moment`` while the shank carries an axial load of at least ``stance_release_load``
(read from the force sensor ``load_sensor``: the toe-loaded, hyperextended knee of terminal stance,
which is how the S-N-S releases its stance resistance for swing; the unloaded stop impact of
terminal swing does not release it), and back to *stance* when, after a swing flexion
of at least ``swing_flexion``, the knee returns to within ``stance_reset_angle`` of the stop
(terminal swing). The stop's moment is the joint-limit constraint force of the previous step.

Explicit in time: keep c dt / I_knee well below 2 (I_knee: shank and foot about the knee axis).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

from . import kernels
from .compiled import efc_rows
from .errors import BadInput

__all__ = ["HydraulicKneeDamper"]


class HydraulicKneeDamper:
    """Device (runner protocol: reset/control/owned_actuators) for a knee with two damping settings.

    ``flexion_damping``/``extension_damping`` [N m s/rad] (exponent 1) or [N m s²/rad²] (exponent 2);
    ``flexion_sign`` = +1 when flexion is positive joint motion. ``stance_flexion_damping`` (same
    units, 0: swing control only) with ``stance_release_moment`` [N m], ``swing_flexion`` and
    ``stance_reset_angle`` [rad] give the S-N-S stance control (module docstring).
    """

    def __init__(self, joint: str, actuator: str, flexion_damping: float, extension_damping: float, *,
                 exponent: int = 1, flexion_sign: float = 1.0, stance_flexion_damping: float = 0.0,
                 stance_release_moment: float = math.inf, swing_flexion: float = 0.2,
                 stance_reset_angle: float = 0.02, load_sensor: str | None = None, load_component: int = 2,
                 load_scale: float = 1.0, stance_release_load: float = 0.0):
        if min(flexion_damping, extension_damping, stance_flexion_damping) < 0:
            raise BadInput("knee damper settings must be >= 0")
        if exponent not in (1, 2):
            raise BadInput(f"knee damper exponent must be 1 (viscous) or 2 (orifice), got {exponent}")
        if stance_release_moment <= 0 or swing_flexion <= stance_reset_angle or stance_reset_angle < 0:
            raise BadInput("stance control needs release moment > 0 and swing_flexion > stance_reset_angle >= 0")
        self.joint, self.actuator = joint, actuator
        self.flexion_damping, self.extension_damping = float(flexion_damping), float(extension_damping)
        self.exponent, self.flexion_sign = exponent, float(flexion_sign)
        self.stance_flexion_damping = float(stance_flexion_damping)
        self.stance_release_moment = float(stance_release_moment)
        self.swing_flexion, self.stance_reset_angle = float(swing_flexion), float(stance_reset_angle)
        self.load_sensor, self.load_component, self.load_scale = load_sensor, int(load_component), float(load_scale)
        self.stance_release_load = float(stance_release_load)
        self._dof = self._act = self._jnt = -1
        self._load_adr = -1
        # the state as one array (the compiled loop's kernels share it): valve in stance (stance control
        # only), swung (in swing mode: the knee has flexed past swing_flexion since release), the
        # hyperextension moment on the extension stop at the last step [N m], the energy taken out
        # since reset [J] (integrated in post_step)
        self._state = np.zeros(4)

    stance = property(lambda self: bool(self._state[0]), lambda self, v: self._state.__setitem__(0, float(v)))
    _swung = property(lambda self: bool(self._state[1]), lambda self, v: self._state.__setitem__(1, float(v)))
    stop_moment = property(lambda self: float(self._state[2]), lambda self, v: self._state.__setitem__(2, v))
    dissipated = property(lambda self: float(self._state[3]), lambda self, v: self._state.__setitem__(3, v))

    @property
    def stance_control(self) -> bool:
        return self.stance_flexion_damping > 0.0

    def _bind(self, model: mujoco.MjModel) -> None:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.joint)
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, self.actuator)
        if j < 0 or a < 0:
            raise BadInput(f"knee damper: the model lacks joint {self.joint!r} or actuator {self.actuator!r}")
        self._jnt, self._dof, self._act = j, int(model.jnt_dofadr[j]), a
        self._qadr = int(model.jnt_qposadr[j])
        self._dt = float(model.opt.timestep)
        lo, hi = model.jnt_range[j]
        if self.stance_control and not model.jnt_limited[j]:
            raise BadInput(f"knee stance control needs the extension stop: joint {self.joint!r} has no range")
        self._stop = float(lo if self.flexion_sign > 0 else hi)
        if self.load_sensor is not None:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, self.load_sensor)
            if sid < 0:
                raise BadInput(f"knee stance control: the model lacks sensor {self.load_sensor!r}")
            self._load_adr = int(model.sensor_adr[sid]) + self.load_component

    def axial_load(self, data: mujoco.MjData) -> float:
        """Shank load from ``load_sensor`` (last step) [N]; +inf without a sensor (moment alone releases)."""
        return self.load_scale * float(data.sensordata[self._load_adr]) if self._load_adr >= 0 else math.inf

    def owned_actuators(self, model: mujoco.MjModel) -> list[int]:
        if self._act < 0:
            self._bind(model)
        return [self._act]

    def flexion(self, data: mujoco.MjData) -> float:
        """Knee flexion from the extension stop [rad, > 0 flexed]."""
        return self.flexion_sign * (float(data.qpos[self._qadr]) - self._stop)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._bind(model)
        self.dissipated = 0.0
        self.stop_moment = 0.0
        # a knee starting near its stop starts in stance mode; a flexed one is in swing
        flexed = self.stance_control and self.flexion(data) > self.stance_reset_angle
        self.stance, self._swung = self.stance_control and not flexed, flexed
        data.ctrl[self._act] = self.torque(float(data.qvel[self._dof]))

    def torque(self, qdot: float) -> float:
        flexing = qdot * self.flexion_sign > 0.0
        if flexing:
            c = self.stance_flexion_damping if self.stance else self.flexion_damping
        else:
            c = self.extension_damping
        return -c * qdot * (abs(qdot) if self.exponent == 2 else 1.0)

    def _limit_moment(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """The extension stop's constraint force [N m] (sum over the joint's limit rows)."""
        n = data.nefc
        if n == 0:
            return 0.0
        if not kernels.enabled():
            rows = (data.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT) & (data.efc_id[:n] == self._jnt)
            return float(np.sum(data.efc_force[:n][rows])) if rows.any() else 0.0
        return _joint_limit_force(data.efc_type, data.efc_id, data.efc_force, n, self._jnt)

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self.stance_control:
            self.stop_moment = self._limit_moment(model, data)
            flexion = self.flexion(data)
            if self.stance:
                if self.stop_moment >= self.stance_release_moment and self.axial_load(data) >= self.stance_release_load:
                    self.stance, self._swung = False, False
            else:
                self._swung = self._swung or flexion >= self.swing_flexion
                if self._swung and flexion <= self.stance_reset_angle:
                    self.stance = True
        data.ctrl[self._act] = self.torque(data.qvel[self._dof])

    def post_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.dissipated -= float(data.ctrl[self._act]) * float(data.qvel[self._dof]) * self._dt

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part (leg_testbench.compiled), or None where mjData's
        constraint rows cannot be read from numba."""
        from .compiled import Call, arena_views

        arena = arena_views(data)
        if arena is None:
            return None
        settings = np.array([self.flexion_sign, self._stop, self.stance_flexion_damping, self.flexion_damping,
                             self.extension_damping, self.stance_release_moment, self.stance_release_load,
                             self.swing_flexion, self.stance_reset_angle, self.load_scale])
        index = np.array([self._jnt, self._dof, self._qadr, self._act, self._load_adr, self.exponent,
                          int(self.stance_control)], dtype=np.int64)
        return (Call(_damper_control, (self._state, settings, index, data.qpos, data.qvel, data.sensordata, data.ctrl,
                                       arena.sizes, arena.pointers, arena.efc_force)),)

    def compiled_post_step(self, model: mujoco.MjModel, data: mujoco.MjData):
        from .compiled import Call

        return (Call(_damper_dissipation, (self._state, data.ctrl, data.qvel, self._act, self._dof, self._dt)),)


@njit(cache=True)
def _damper_control(state, settings, index, qpos, qvel, sensordata, ctrl, sizes, pointers, efc_force):
    """HydraulicKneeDamper.control, the same arithmetic (settings and index: compiled_control)."""
    sign, stop_angle, c_stance, c_flexion, c_extension = settings[0], settings[1], settings[2], settings[3], settings[4]
    joint, dof, qadr, act, load_adr, exponent, stance_control = (index[0], index[1], index[2], index[3], index[4],
                                                                 index[5], index[6])
    if stance_control:
        n, kinds, ids, force = efc_rows(sizes, pointers, efc_force)
        stop = 0.0 if n == 0 else _joint_limit_force(kinds, ids, force, n, joint)
        state[2] = stop
        flexion = sign * (qpos[qadr] - stop_angle)
        if state[0] != 0.0:
            load = settings[9] * sensordata[load_adr] if load_adr >= 0 else math.inf
            if stop >= settings[5] and load >= settings[6]:
                state[0], state[1] = 0.0, 0.0
        else:
            swung = state[1] != 0.0 or flexion >= settings[7]
            state[1] = 1.0 if swung else 0.0
            if swung and flexion <= settings[8]:
                state[0] = 1.0
    qdot = qvel[dof]
    if qdot * sign > 0.0:
        c = c_stance if state[0] != 0.0 else c_flexion
    else:
        c = c_extension
    ctrl[act] = -c * qdot * (abs(qdot) if exponent == 2 else 1.0)


@njit(cache=True)
def _damper_dissipation(state, ctrl, qvel, act, dof, dt):
    state[3] -= ctrl[act] * qvel[dof] * dt


_LIMIT_JOINT = int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)


@njit(cache=True)
def _joint_limit_force(efc_type, efc_id, efc_force, n, joint):
    """Sum of efc_force over the first n rows that are joint ``joint``'s limit (at every physics step:
    numpy's masks over all constraint rows cost more than the step). A joint has one limit row at a
    time, so the sum's order is that of the reference."""
    total = 0.0
    for i in range(n):
        if efc_type[i] == _LIMIT_JOINT and efc_id[i] == joint:
            total += efc_force[i]
    return total
