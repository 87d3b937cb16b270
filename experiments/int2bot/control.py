"""The Int²Bot's motion controller as run on the robot: computed torque (eq. 2) plus the fuzzy
friction compensation (Fig. 4) switched on at a given time, in the seed's joint convention.

This is the composition layer: it converts the rig's natural joint readings to the seed's (ψ, φ),
calls the two pure laws from ``controllers/`` and converts the torques back. The reference is any
function of time giving (q_d, q̇_d, q̈_d) in the seed's convention [rad, rad/s, rad/s²].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from leg_testbench.controllers.computed_torque import ComputedTorque
from leg_testbench.controllers.friction_compensation import FuzzyFrictionCompensation
from leg_testbench.controllers.int2bot_model import Int2BotDynamics
from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.rig import Param

from .rig import SEED_SIGN

Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]

CONTROL_PARAMS = (
    Param("kp", 169.0, "1/s^2", "computed-torque proportional gain, both joints (Table III)", 0.0, 1e5),
    Param("kv", 26.0, "1/s", "computed-torque derivative gain, both joints (Table III)", 0.0, 1e4),
    Param("controller_model", "reconstructed", "", "controller's dynamics: Lagrangian reconstruction or the seed text as printed",
          choices=("reconstructed", "as_printed")),
    Param("friction_compensation", True, "", "switch friction compensation on at fc_switch_time"),
    Param("fc_switch_time", 2.25, "s", "time friction compensation is switched on (seed Fig. 5)", 0.0, 1e6),
    Param("fc_coulomb_ratio", 0.8, "", "compensated / identified Coulomb friction (< 1: no over-compensation)", 0.0, 3.0),
    Param("fc_viscous_ratio", 0.8, "", "compensated / identified viscous friction", 0.0, 3.0),
    Param("fc_ramp_ankle", 0.5, "N m", "width of the tau_m ramp, ankle (estimate)", 1e-6, 1e3),
    Param("fc_ramp_knee", 0.02, "N m", "width of the tau_m ramp, knee (estimate)", 1e-6, 1e3),
    Param("fc_speed_low", 0.02, "rad/s", "below: low-speed (Coulomb from tau_m) branch only (estimate)", 0.0, 100.0),
    Param("fc_speed_high", 0.1, "rad/s", "above: high-speed (full characteristic) branch only (estimate)", 1e-6, 100.0),
)


class Int2BotTrackingController:
    """Computed torque + friction compensation, reading encoders and commanding link torques."""

    def __init__(self, reference: Reference, p: Mapping, constants: Mapping[str, float], period: float = 0.001):
        self.period = period
        self.reference = reference
        self.dynamics = Int2BotDynamics.from_constants(constants, variant=p["controller_model"])
        self.law = ComputedTorque(self.dynamics, kp=[p["kp"]] * 2, kv=[p["kv"]] * 2)
        if p["fc_speed_high"] <= p["fc_speed_low"]:
            from leg_testbench.errors import BadInput

            raise BadInput("--set fc_speed_high must be above fc_speed_low")
        self.compensation = FuzzyFrictionCompensation(
            coulomb=p["fc_coulomb_ratio"] * np.array([constants["ankle_coulomb"], constants["knee_coulomb"]]),
            viscous=p["fc_viscous_ratio"] * np.array([constants["ankle_viscous"], constants["knee_viscous"]]),
            ramp_torque=[p["fc_ramp_ankle"], p["fc_ramp_knee"]],
            speed_low=[p["fc_speed_low"]] * 2, speed_high=[p["fc_speed_high"]] * 2,
        )
        self.switch_time = p["fc_switch_time"] if p["friction_compensation"] else math.inf
        self._q = np.zeros(2)
        self._qd = np.zeros(2)
        self._command = {"ankle_torque": 0.0, "knee_torque": 0.0}
        self._signals = {"ankle_reference": 0.0, "knee_reference": 0.0, "ankle_error": 0.0, "knee_error": 0.0,
                         "ankle_friction_comp": 0.0, "knee_friction_comp": 0.0, "friction_comp_on": 0.0}
        self._idx = None

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        self._idx = [names.index(n) for n in ("ankle_angle", "knee_angle", "ankle_velocity", "knee_velocity")]
        for key in self._signals:
            self._signals[key] = 0.0

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        v = y.values
        ia, ik, iva, ivk = self._idx
        q, qd = self._q, self._qd
        q[0], q[1] = math.pi - v[ia], v[ik]  # natural -> seed convention (experiments.int2bot.rig.to_seed)
        qd[0], qd[1] = -v[iva], v[ivk]
        q_ref, qd_ref, qdd_ref = self.reference(t)
        tau = self.law.torque(q, qd, q_ref, qd_ref, qdd_ref)
        fc_on = t >= self.switch_time
        if fc_on:
            fc = self.compensation.torque(qd, self.law.tau_m)
            tau = tau + fc
        else:
            fc = (0.0, 0.0)
        command, s = self._command, self._signals
        command["ankle_torque"] = float(SEED_SIGN[0] * tau[0])  # seed -> natural convention
        command["knee_torque"] = float(SEED_SIGN[1] * tau[1])
        s["ankle_reference"], s["knee_reference"] = math.pi - q_ref[0], float(q_ref[1])
        s["ankle_error"] = float(q_ref[0] - q[0])  # measured - reference, natural convention
        s["knee_error"] = float(q[1] - q_ref[1])
        s["ankle_friction_comp"] = float(SEED_SIGN[0] * fc[0])
        s["knee_friction_comp"] = float(SEED_SIGN[1] * fc[1])
        s["friction_comp_on"] = 1.0 if fc_on else 0.0
        return command

    def signals(self) -> Mapping[str, float]:
        return self._signals
