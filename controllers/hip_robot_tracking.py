"""Hip robot stage tracking: two independent SISO sliding-mode loops (seed 004 §3.1, Table VI).

The robot's motion controller as run on its dSpace board: the vertical (ballscrew) stage and the
rotary (thigh) stage each track their reference with the law of :mod:`sliding_mode` (eq. 3.9,
boundary layer of §3.4), on the seed's own stage models (Tables IV-V), and command the two
amplifier voltages.

It reads the encoder readings ``vertical_position``/``vertical_velocity`` (slide, m, up, 0 at the
top limit switch) and ``thigh_angle``/``thigh_velocity`` (rad, flexion > 0), and the protocol's
references as inputs: ``reference/vertical``, ``reference/vertical_velocity``,
``reference/vertical_acceleration`` in the seed's vertical-stage coordinate (ballscrew angle [rad,
rad/s, rad/s²], > 0 lowers the hip: y₁ = -(2π/lead) x slide position), and ``reference/thigh``,
``reference/thigh_velocity``, ``reference/thigh_acceleration`` [rad, rad/s, rad/s²]. It writes
``vertical_amp`` and ``rotary_amp`` [V]. The ballscrew lead comes from the rig's constants
(``lead_m``); the gains are its parameters (:data:`PARAMS`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numba import njit

from leg_testbench.control import ControllerContext, RigIO, SignalFrame
from leg_testbench.errors import BadInput
from leg_testbench.rig import Param

from .sliding_mode import LINEAR_GAINS, LINEAR_STAGE, ROTARY_GAINS, ROTARY_STAGE, SlidingMode, SlidingModeGains

SENSORS = ("vertical_position", "vertical_velocity", "thigh_angle", "thigh_velocity")
INPUTS = ("reference/vertical", "reference/vertical_velocity", "reference/vertical_acceleration",
          "reference/thigh", "reference/thigh_velocity", "reference/thigh_acceleration")
ACTUATORS = ("vertical_amp", "rotary_amp")

# The shipped controller's own parameters (--set keys of the experiments that use it).
PARAMS = (
    Param("linear_eta", LINEAR_GAINS.eta, "", "SMC η, linear stage (Table VI)", 0.0, 1e9),
    Param("linear_lambda", LINEAR_GAINS.lam, "1/s", "SMC λ, linear stage (Table VI)", 1e-6, 1e9),
    Param("linear_phi", LINEAR_GAINS.phi, "", "SMC boundary layer Φ, linear stage (Table VI)", 0.0, 1e9),
    Param("rotary_eta", ROTARY_GAINS.eta, "", "SMC η, rotary stage (Table VI)", 0.0, 1e9),
    Param("rotary_lambda", ROTARY_GAINS.lam, "1/s", "SMC λ, rotary stage (Table VI)", 1e-6, 1e9),
    Param("rotary_phi", ROTARY_GAINS.phi, "", "SMC boundary layer Φ, rotary stage (Table VI)", 0.0, 1e9),
    Param("boundary_layer", True, "", "sat(s/Φ) (§3.4); off: the pure signum of eq. 3.9"),
)


def gains_from_params(p: Mapping) -> tuple[SlidingModeGains, SlidingModeGains]:
    """The linear and rotary stage gains from :data:`PARAMS`' keys."""
    phi_lin = p["linear_phi"] if p["boundary_layer"] else 0.0
    phi_rot = p["rotary_phi"] if p["boundary_layer"] else 0.0
    return (SlidingModeGains(p["linear_eta"], p["linear_lambda"], phi_lin),
            SlidingModeGains(p["rotary_eta"], p["rotary_lambda"], phi_rot))


class HipRobotController:
    """Two SMC loops on the reference inputs; reads encoders, commands amplifier voltages."""

    def __init__(self, period: float, lead_m: float, linear: SlidingModeGains = LINEAR_GAINS,
                 rotary: SlidingModeGains = ROTARY_GAINS, u_max: float = 10.0):
        self.period = float(period)
        self._m_to_rad = 2.0 * math.pi / lead_m  # ballscrew radians per metre of carriage travel
        self.vertical = SlidingMode(LINEAR_STAGE, linear, u_max)
        self.rotary = SlidingMode(ROTARY_STAGE, rotary, u_max)
        self._command = {"vertical_amp": 0.0, "rotary_amp": 0.0}
        self._signals = {"vertical_reference": 0.0, "thigh_reference": 0.0, "vertical_s": 0.0, "thigh_s": 0.0,
                         "vertical_error": 0.0, "thigh_error": 0.0}
        self._idx = np.zeros(0, dtype=np.intp)

    @classmethod
    def from_params(cls, p: Mapping, constants: Mapping[str, float], period: float) -> HipRobotController:
        linear, rotary = gains_from_params(p)
        return cls(period, constants["lead_m"], linear, rotary, constants.get("amplifier_max_v", 10.0))

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> HipRobotController:
        """The shipped controller of a slot (gains from the experiment's parameters)."""
        return cls.from_params(ctx.params, ctx.constants, ctx.period)

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        missing = [n for n in SENSORS + INPUTS if n not in names]
        if missing:
            raise BadInput(f"hip robot controller: needs {missing[0]!r} in y; it has {names}")
        self._idx = np.array([names.index(n) for n in SENSORS + INPUTS], dtype=np.intp)
        for key in self._signals:
            self._signals[key] = 0.0

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        z, vz, th_y, th_yd, v, vd, vdd, th, thd, thdd = y.values[self._idx].tolist()
        m_to_rad = self._m_to_rad
        # natural -> seed: ballscrew rad, > 0 lowers (experiments.hip_robot.rig.to_seed_vertical)
        u1 = self.vertical.command(-m_to_rad * z, -m_to_rad * vz, v, vd, vdd)
        u2 = self.rotary.command(th_y, th_yd, th, thd, thdd)
        command = self._command
        command["vertical_amp"] = -u1  # seed u1 > 0 drives the carriage down; the slide's +z is up
        command["rotary_amp"] = u2
        s = self._signals
        s["vertical_reference"] = -v / m_to_rad  # natural slide coordinate [m]
        s["thigh_reference"] = th
        s["vertical_s"], s["thigh_s"] = self.vertical.s, self.rotary.s
        s["vertical_error"], s["thigh_error"] = self.vertical.e, self.rotary.e
        return command

    def signals(self) -> Mapping[str, float]:
        return self._signals

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part (leg_testbench.compiled): the same two laws in one kernel.
        The commands and signals arrays are the kernel's (signals() then shows the last Python tick)."""
        from leg_testbench.compiled import Call, CompiledController

        laws = np.array([[law.gains.lam, law.gains.eta, law._inv_phi, law._j_over_k, law._b_over_j, law.u_max]
                         for law in (self.vertical, self.rotary)])
        self._command_array, self._signal_array = np.zeros(2), np.zeros(len(self._signals))
        call = Call(_tick, (frame, self._idx.astype(np.int64), self._m_to_rad, laws, self._command_array,
                            self._signal_array))
        return CompiledController((call,), ACTUATORS, self._command_array, self._signal_array)


@njit(cache=True)
def _sliding_mode(y, yd, r, rd, rdd, law):
    """SlidingMode.command (eq. 3.9, boundary layer or signum, saturated): (u, s, e)."""
    lam, eta, inv_phi, j_over_k, b_over_j, u_max = law[0], law[1], law[2], law[3], law[4], law[5]
    e = r - y
    s = (rd - yd) + lam * e
    if inv_phi == math.inf:
        switch = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    else:
        x = s * inv_phi
        switch = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
    u = j_over_k * (rdd + lam * rd + (b_over_j - lam) * yd + eta * switch)
    return (u_max if u > u_max else (-u_max if u < -u_max else u)), s, e


@njit(cache=True)
def _tick(frame, idx, m_to_rad, laws, command, signals):
    """HipRobotController.step: the vertical and rotary laws, commands and signals in key order."""
    z, vz, th_y, th_yd = frame[idx[0]], frame[idx[1]], frame[idx[2]], frame[idx[3]]
    v, vd, vdd, th, thd, thdd = frame[idx[4]], frame[idx[5]], frame[idx[6]], frame[idx[7]], frame[idx[8]], frame[idx[9]]
    u1, s1, e1 = _sliding_mode(-m_to_rad * z, -m_to_rad * vz, v, vd, vdd, laws[0])
    u2, s2, e2 = _sliding_mode(th_y, th_yd, th, thd, thdd, laws[1])
    command[0], command[1] = -u1, u2
    signals[0], signals[1] = -v / m_to_rad, th
    signals[2], signals[3] = s1, s2
    signals[4], signals[5] = e1, e2
