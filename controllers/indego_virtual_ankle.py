"""The ankle virtual muscles (SOL, TA, GAS; no reflexes) in the Indego's knee motor (seed 002 §5.1): the knee
behaves as an ankle on a dynamometer.

Pure law (no MuJoCo, no I/O). The virtual ankle angle is the exo knee encoder's flexion ``knee_angle``
minus :data:`KNEE_NEUTRAL` (45°), dorsiflexion ↔ flexion; the VMR muscles (SOL, TA, GAS with the seed's constant lever arms,
referenced as in Geyer–Herr: optimum length at GH's φ_ref, ``controllers.vmr.seed_arm_referenced_muscles``) get q = (hip 0°, knee 45°, that ankle angle), as the seed's simulations, and
their ankle torque (× ``torque_scale``) is the knee motor's command ``exo_knee`` [N m]; ``exo_hip`` is
0. The excitations are the protocol's: ``reference/u_pf`` drives SOL and GAS, ``reference/u_df`` TA.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numba import njit

from leg_testbench.control import RigIO
from leg_testbench.controllers.vmr import seed_arm_referenced_muscles
from leg_testbench.muscles import VMRMuscles
from leg_testbench.muscles.vmr import _vmr_period, muscle_lengths

KNEE_NEUTRAL = math.radians(45.0)  # exo knee flexion that is the virtual ankle's 0° (estimate)
VMR_HIP, VMR_KNEE = 0.0, math.radians(45.0)  # the virtual leg's hip and knee (seed §5.1)
SENSORS = ("knee_angle", "reference/u_pf", "reference/u_df")  # what it reads
ACTUATORS = ("exo_hip", "exo_knee")


class IndegoVirtualAnkle:
    """The Indego knee motor running the ankle virtual muscles (no reflexes, seed §5.1): exo knee encoder
    -> virtual ankle angle -> VMR muscles (SOL, TA, GAS) with the protocol's excitations -> knee torque.
    ``motor_on`` False commands zero (the muscles still run, as signals)."""

    def __init__(self, period: float = 1e-3, substeps: int = 5, torque_scale: float = 1.0, motor_on: bool = True):
        self.period, self.substeps = period, int(substeps)
        self.scale, self.motor_on = float(torque_scale), bool(motor_on)
        self.params = seed_arm_referenced_muscles(("SOL", "TA", "GAS"))
        self.muscles = VMRMuscles(self.params)
        self.u = np.zeros(3)
        self.q = np.array([VMR_HIP, VMR_KNEE, 0.0])
        self._sig = {"torque_command": 0.0, "virtual_ankle": 0.0, "u_pf": 0.0, "u_df": 0.0,
                     "force_SOL": 0.0, "force_TA": 0.0, "force_GAS": 0.0}
        self._cmd = {"exo_hip": 0.0, "exo_knee": 0.0}
        self._started = False

    def reset(self, io: RigIO) -> None:
        self._started = False
        names = [s.name for s in io.sensors]
        missing = [n for n in SENSORS if n not in names]
        if missing:
            raise KeyError(f"IndegoVirtualAnkle needs {missing[0]!r} in y; it has {names}")
        self._idx = [names.index(n) for n in SENSORS]  # positions in y, resolved once (no name lookups per tick)

    def step(self, t: float, y) -> Mapping[str, float]:
        knee, u_pf, u_df = y.values.take(self._idx).tolist()
        self.q[2] = knee - KNEE_NEUTRAL
        self.u[:] = (u_pf, u_df, u_pf)  # SOL, TA, GAS
        if not self._started:
            self.muscles.reset(self.q, activation=0.0)
            self._started = True
        tau = float(self.muscles.step(self.q, self.u, self.period, self.substeps)[2]) * self.scale
        self._cmd["exo_knee"] = tau if self.motor_on else 0.0
        s = self._sig
        s["torque_command"], s["virtual_ankle"], s["u_pf"], s["u_df"] = tau, self.q[2], u_pf, u_df
        s["force_SOL"], s["force_TA"], s["force_GAS"] = self.muscles.force.tolist()
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return self._sig

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part (leg_testbench.compiled), once the muscles started (the first tick)."""
        if not self._started:
            return None
        from leg_testbench.compiled import Call, CompiledController

        m = self.muscles
        self._command_array = np.array([0.0, self._cmd["exo_knee"]])
        self._signal_array = np.zeros(len(self._sig))
        call = Call(_virtual_ankle_tick, (frame, np.array(self._idx, dtype=np.int64), self.q, self.u, m.L0, m.d, m.lm,
                                          m.V, self.period / self.substeps, self.substeps, m.state, m._lm_prev,
                                          m._u_prev, m.force, m.torque, self.scale, self.motor_on,
                                          self._command_array, self._signal_array))
        return CompiledController((call,), ACTUATORS, self._command_array, self._signal_array, sync=self._sync)

    def _sync(self) -> None:
        self._cmd["exo_knee"] = float(self._command_array[1])
        self._sig.update(zip(tuple(self._sig), self._signal_array.tolist()))


@njit(cache=True)
def _virtual_ankle_tick(frame, idx, q, u, L0, d, lm, V, h, nsub, state, lm_prev, u_prev, force, torque, scale, motor_on,
                        command, signals):
    """IndegoVirtualAnkle.step after its first tick: the same operations (VMRMuscles.step)."""
    knee, u_pf, u_df = frame[idx[0]], frame[idx[1]], frame[idx[2]]
    q[2] = knee - KNEE_NEUTRAL
    u[0], u[1], u[2] = u_pf, u_df, u_pf
    muscle_lengths(L0, d, q, lm)
    _vmr_period(V, h, nsub, state, lm_prev, lm, u_prev, u, force, d, torque)
    lm_prev[:] = lm
    u_prev[:] = u
    tau = torque[2] * scale
    command[1] = tau if motor_on else 0.0
    signals[0], signals[1], signals[2], signals[3] = tau, q[2], u_pf, u_df
    signals[4], signals[5], signals[6] = force[0], force[1], force[2]
