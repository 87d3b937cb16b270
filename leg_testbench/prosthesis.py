"""Passive prosthesis device physics: a hydraulic knee damper with separate flexion and extension
settings (the Össur Mauch's two valves, seed 004 §3.5).

MuJoCo's joint damping is one symmetric coefficient, so the damper is a device: at every physics
step (before the actuation stage) it writes the torque

    τ = -c(q̇) q̇,   c = c_flexion while the knee flexes (q̇ > 0), c_extension while it extends,

into the ``general``/``motor`` actuator it owns on the knee (gear 1, so ctrl is the torque [N m];
the runner leaves owned actuators to their device, and recordings show the damper's torque as that
actuator's force). Hydraulic resistance rises with speed (Kegel 1983), here linearly; a quadratic
(orifice) law is ``exponent=2`` (τ = -c q̇|q̇|). The extension stop and the extension-assist spring
are MuJoCo-native (joint range and joint stiffness), see the rig's model card.

Explicit in time: keep c dt / I_knee well below 2 (I_knee: shank and foot about the knee axis).
"""

from __future__ import annotations

import mujoco

from .errors import BadInput

__all__ = ["HydraulicKneeDamper"]


class HydraulicKneeDamper:
    """Device (runner protocol: reset/control/owned_actuators) for a knee with two damping settings.

    ``flexion_damping``/``extension_damping`` [N m s/rad] (exponent 1) or [N m s²/rad²] (exponent 2);
    ``flexion_sign`` = +1 when flexion is positive joint motion.
    """

    def __init__(self, joint: str, actuator: str, flexion_damping: float, extension_damping: float, *,
                 exponent: int = 1, flexion_sign: float = 1.0):
        if flexion_damping < 0 or extension_damping < 0:
            raise BadInput("knee damper settings must be >= 0")
        if exponent not in (1, 2):
            raise BadInput(f"knee damper exponent must be 1 (viscous) or 2 (orifice), got {exponent}")
        self.joint, self.actuator = joint, actuator
        self.flexion_damping, self.extension_damping = float(flexion_damping), float(extension_damping)
        self.exponent, self.flexion_sign = exponent, float(flexion_sign)
        self._dof = self._act = -1
        self.dissipated = 0.0  # energy taken out since reset [J] (integrated in post_step)

    def _bind(self, model: mujoco.MjModel) -> None:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.joint)
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, self.actuator)
        if j < 0 or a < 0:
            raise BadInput(f"knee damper: the model lacks joint {self.joint!r} or actuator {self.actuator!r}")
        self._dof, self._act = int(model.jnt_dofadr[j]), a
        self._dt = float(model.opt.timestep)

    def owned_actuators(self, model: mujoco.MjModel) -> list[int]:
        if self._act < 0:
            self._bind(model)
        return [self._act]

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._bind(model)
        self.dissipated = 0.0
        data.ctrl[self._act] = self.torque(float(data.qvel[self._dof]))

    def torque(self, qdot: float) -> float:
        flexing = qdot * self.flexion_sign > 0.0
        c = self.flexion_damping if flexing else self.extension_damping
        return -c * qdot * (abs(qdot) if self.exponent == 2 else 1.0)

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        data.ctrl[self._act] = self.torque(data.qvel[self._dof])

    def post_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.dissipated -= float(data.ctrl[self._act]) * float(data.qvel[self._dof]) * self._dt
