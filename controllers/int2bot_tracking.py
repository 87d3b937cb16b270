"""Int²Bot tracking controller (seed 003 §IV): computed torque (eq. 2) plus the fuzzy friction compensation
(Fig. 4), in the seed's joint convention, reading encoders and the protocol's reference.

It reads the rig's natural readings (``ankle_angle``, ``knee_angle``, ``ankle_velocity``,
``knee_velocity``: ankle dorsiflexion and knee flexion > 0, 0 upright, rad and rad/s) and the
protocol's inputs in the same convention: ``reference/ankle``, ``reference/knee`` [rad], their
``*_velocity`` [rad/s] and ``*_acceleration`` [rad/s²], and ``protocol/friction_compensation_on``
(0 or 1: the compensation is added while it is 1). It converts to the seed's (ψ, φ) = (π - ankle,
knee), calls the two pure laws (``computed_torque``, ``friction_compensation``) on its own dynamics
model (``int2bot_model``, built from the rig constants it is given, so it can be mismatched with
``controller_model=as_printed``) and writes ``ankle_torque`` and ``knee_torque`` [N m] back in the
natural convention (τ_ankle = -τ_ψ, τ_knee = τ_φ). Pure: no I/O, no MuJoCo data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from leg_testbench import kernels
from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.controllers import int2bot_kernel as kernel
from leg_testbench.controllers.computed_torque import ComputedTorque
from leg_testbench.controllers.friction_compensation import FuzzyFrictionCompensation
from leg_testbench.controllers.int2bot_model import Int2BotDynamics
from leg_testbench.errors import BadInput
from leg_testbench.rig import Param

# What the controller reads, in this order: the rig's sensors, then the protocol's inputs.
SENSORS = ("ankle_angle", "knee_angle", "ankle_velocity", "knee_velocity")
INPUTS = ("reference/ankle", "reference/knee", "reference/ankle_velocity", "reference/knee_velocity",
          "reference/ankle_acceleration", "reference/knee_acceleration", "protocol/friction_compensation_on")
READS = SENSORS + INPUTS
WRITES = ("ankle_torque", "knee_torque")

# The controller's own parameters (gains, model, compensation settings); when the compensation is
# on is the protocol's (protocol/friction_compensation_on).
PARAMS = (
    Param("kp", 169.0, "1/s^2", "computed-torque proportional gain, both joints (Table III)", 0.0, 1e5),
    Param("kv", 26.0, "1/s", "computed-torque derivative gain, both joints (Table III)", 0.0, 1e4),
    Param("controller_model", "reconstructed", "", "controller's dynamics: Lagrangian reconstruction or the seed text as printed",
          choices=("reconstructed", "as_printed")),
    Param("fc_coulomb_ratio", 0.8, "", "compensated / identified Coulomb friction (< 1: no over-compensation)", 0.0, 3.0),
    Param("fc_viscous_ratio", 0.8, "", "compensated / identified viscous friction", 0.0, 3.0),
    Param("fc_ramp_ankle", 0.5, "N m", "width of the tau_m ramp, ankle (estimate)", 1e-6, 1e3),
    Param("fc_ramp_knee", 0.02, "N m", "width of the tau_m ramp, knee (estimate)", 1e-6, 1e3),
    Param("fc_speed_low", 0.02, "rad/s", "below: low-speed (Coulomb from tau_m) branch only (estimate)", 0.0, 100.0),
    Param("fc_speed_high", 0.1, "rad/s", "above: high-speed (full characteristic) branch only (estimate)", 1e-6, 100.0),
)


class Int2BotTrackingController:
    """Computed torque + friction compensation on both joints.

    ``p`` holds the PARAMS above; ``constants`` the figures of the seed's analytic model and the
    identified friction (the rig's ``constants``: I_a, I_rt, I_t, m_s, m_t, l_s, l_sp, l_tp, g,
    ankle/knee_coulomb, ankle/knee_viscous). Signals (natural convention): the reference it used,
    the error (measured - reference), the compensation torque and whether it was on.
    """

    def __init__(self, p: Mapping, constants: Mapping[str, float], period: float = 0.001):
        self.period = period
        self.dynamics = Int2BotDynamics.from_constants(constants, variant=p["controller_model"])
        self.law = ComputedTorque(self.dynamics, kp=[p["kp"]] * 2, kv=[p["kv"]] * 2)
        if p["fc_speed_high"] <= p["fc_speed_low"]:
            raise BadInput("--set fc_speed_high must be above fc_speed_low")
        self.compensation = FuzzyFrictionCompensation(
            coulomb=p["fc_coulomb_ratio"] * np.array([constants["ankle_coulomb"], constants["knee_coulomb"]]),
            viscous=p["fc_viscous_ratio"] * np.array([constants["ankle_viscous"], constants["knee_viscous"]]),
            ramp_torque=[p["fc_ramp_ankle"], p["fc_ramp_knee"]],
            speed_low=[p["fc_speed_low"]] * 2, speed_high=[p["fc_speed_high"]] * 2,
        )
        self._q, self._qd = np.zeros(2), np.zeros(2)
        self._q_ref, self._qd_ref, self._qdd_ref = np.zeros(2), np.zeros(2), np.zeros(2)
        self._command = {name: 0.0 for name in WRITES}
        self._signals = {"ankle_reference": 0.0, "knee_reference": 0.0, "ankle_error": 0.0, "knee_error": 0.0,
                         "ankle_friction_comp": 0.0, "knee_friction_comp": 0.0, "friction_comp_on": 0.0}
        self._idx: tuple[int, ...] = ()
        # the compiled tick (int2bot_kernel) unless the reference laws are asked for
        self._constants = kernel.pack_constants(self.dynamics, self.law.kp, self.law.kv, self.compensation)
        self._index = np.zeros(len(READS), dtype=np.int64)
        self._out = np.zeros(kernel.N_OUT)
        self._command_array = np.zeros(len(WRITES))
        self._signal_keys = tuple(self._signals)
        self._signal_array = np.zeros(len(self._signals))  # the signals in key order, as the kernel writes them
        self._use_kernel = True

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        missing = [n for n in READS if n not in names]
        if missing:
            raise KeyError(f"Int2BotTrackingController needs {missing[0]!r} in y; it has {names}")
        self._idx = tuple(names.index(n) for n in READS)
        self._index[:] = self._idx
        self._use_kernel = kernels.enabled()
        for key in self._signals:
            self._signals[key] = 0.0
        self._signal_array[:] = 0.0

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        if self._use_kernel:
            return self._step_kernel(y.values)
        v = y.values
        ia, ik, iva, ivk, ira, irk, irva, irvk, iraa, irak, ifc = self._idx
        q, qd, q_ref, qd_ref, qdd_ref = self._q, self._qd, self._q_ref, self._qd_ref, self._qdd_ref
        # natural -> seed convention: ψ = π - ankle, φ = knee; ψ̇ = -ankle velocity, φ̇ = knee velocity
        q[0], q[1] = math.pi - v[ia], v[ik]
        qd[0], qd[1] = -v[iva], v[ivk]
        ankle_ref = v[ira]
        q_ref[0], q_ref[1] = math.pi - ankle_ref, v[irk]
        qd_ref[0], qd_ref[1] = -v[irva], v[irvk]
        qdd_ref[0], qdd_ref[1] = -v[iraa], v[irak]
        tau = self.law.torque(q, qd, q_ref, qd_ref, qdd_ref)
        fc_on = v[ifc] > 0.5
        if fc_on:
            fc = self.compensation.torque(qd, self.law.tau_m)
            tau = tau + fc
        else:
            fc = (0.0, 0.0)
        command, s = self._command, self._signals
        command["ankle_torque"] = float(-tau[0])  # seed -> natural convention
        command["knee_torque"] = float(tau[1])
        s["ankle_reference"], s["knee_reference"] = float(ankle_ref), float(q_ref[1])
        s["ankle_error"] = float(q_ref[0] - q[0])  # measured - reference, natural convention
        s["knee_error"] = float(q[1] - q_ref[1])
        s["ankle_friction_comp"] = float(-fc[0])
        s["knee_friction_comp"] = float(fc[1])
        s["friction_comp_on"] = 1.0 if fc_on else 0.0
        return command

    def _step_kernel(self, v: np.ndarray) -> Mapping[str, float]:
        kernel.compiled_tick(v, self._index, self._constants, self._out, self._command_array, self._signal_array)
        command = self._command
        command["ankle_torque"], command["knee_torque"] = self._command_array.tolist()
        return command

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part (leg_testbench.compiled), or None on the reference laws."""
        if not self._use_kernel:
            return None
        from leg_testbench.compiled import Call, CompiledController

        call = Call(kernel.compiled_tick, (frame, self._index, self._constants, self._out, self._command_array,
                                           self._signal_array))
        return CompiledController((call,), WRITES, self._command_array, self._signal_array)

    def signal_values(self) -> np.ndarray:
        """:meth:`signals`' values in key order (the runner's fast path)."""
        if not self._use_kernel:
            self._signal_array[:] = list(self._signals.values())
        return self._signal_array

    def signals(self) -> Mapping[str, float]:
        if self._use_kernel:  # the kernel writes the array
            self._signals.update(zip(self._signal_keys, self._signal_array.tolist()))
        return self._signals
