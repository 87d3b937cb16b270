"""Running-foot controller: shank servos along the gait references, ankle and MTPJ by Nussbaum or PID.

The shank servos take position set points; their own drives add velocity feed-forward, which the
controller realises as ctrl = q_ref + (k_v/k_p) q̇_ref (the servo's k_v/k_p is the rig's figure, the
constants ``<axis>_lead_s``). The ankle and MTPJ laws (``law = nussbaum | pid``) see only the 12-bit
joint encoders and command the drive pulley angle u; neither knows the transmission's slope, backlash
or friction.

What it reads (DESIGN.md "Controller slots"): the joint encoders ``ankle_angle``, ``ankle_velocity``,
``mtpj_angle``, ``mtpj_velocity`` and the protocol's inputs ``reference/<axis>`` and
``reference/<axis>_velocity`` for the axes ankle, mtpj, shank_pitch, shank_x, shank_z. What it writes:
``shank_x``, ``shank_z``, ``shank_pitch``, ``ankle_drive``, ``mtpj_drive``. Its gains are the
parameters :data:`PARAMS` (``law``, ``nb_*``, ``pid_*``). Pure: no I/O, no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numba import njit

from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.controllers.nussbaum import NussbaumAdaptive, NussbaumGains
from leg_testbench.controllers.pid import PID, PIDGains
from leg_testbench.rig import Param

JOINTS = ("ankle", "mtpj")
SHANK = ("shank_pitch", "shank_x", "shank_z")
SENSORS = ("ankle_angle", "ankle_velocity", "mtpj_angle", "mtpj_velocity")
REFERENCES = tuple(f"reference/{axis}{suffix}" for axis in ("ankle", "mtpj", "shank_pitch", "shank_x", "shank_z")
                   for suffix in ("", "_velocity"))
READS = SENSORS + REFERENCES  # the entries of y the controller reads
ACTUATORS = ("shank_x", "shank_z", "shank_pitch", "ankle_drive", "mtpj_drive")

PARAMS = (
    Param("law", "nussbaum", "", "ankle/MTPJ position law on the cable drives", choices=("nussbaum", "pid")),
    # Defaults: the best of equal-size grid searches on running-foot-cable (its module docstring), not the
    # seed's §4 gains (m = 30, δ1 = 100, δ2 = 10, α = 5), which diverge on this sampled, dynamic plant.
    Param("nb_m", 0.25, "", "Nussbaum m (seed §4: 30)", 1e-3, 1e4),
    Param("nb_alpha", 40.0, "1/s", "Nussbaum α (seed: 5)", 1e-3, 1e4),
    Param("nb_delta1", 1.0, "", "Nussbaum δ1 (seed: 100)", 0.0, 1e6),
    Param("nb_delta2", 0.01, "", "Nussbaum δ2 (seed: 10)", 0.0, 1e6),
    Param("nb_epsilon", 1.0, "", "Nussbaum ε (seed: 1)", 1e-6, 1e3),
    Param("nb_beta", 0.01, "1/s", "Nussbaum β (seed: 0.01)", 1e-6, 1e3),
    Param("nb_zeta0", 1.0, "", "Nussbaum ζ(0) (seed: 1)", -1e3, 1e3),
    Param("nb_edot", "reference", "", "ė of eq. (5): measured (encoder velocities), reference (-ẏ_r only) or none",
          choices=("measured", "reference", "none")),
    # Per-joint overrides for the MTPJ (0: the shared nb_* value). The law is the same; only its design
    # parameters differ, as the seed allows (they are free positive constants of eqs. 2-7).
    Param("nb_mtpj_m", 0.05, "", "MTPJ Nussbaum m (0: nb_m; grid in experiments/running_foot/cable.py)", 0.0, 1e4),
    Param("nb_mtpj_alpha", 80.0, "1/s", "MTPJ Nussbaum α (0: nb_alpha)", 0.0, 1e4),
    Param("nb_mtpj_delta1", 0.0, "", "MTPJ Nussbaum δ1 (0: nb_delta1)", 0.0, 1e6),
    Param("nb_mtpj_delta2", 0.0, "", "MTPJ Nussbaum δ2 (0: nb_delta2)", 0.0, 1e6),
    Param("pid_kp", 0.5, "rad/rad", "PID proportional gain (drive angle per joint error)", 0.0, 1e4),
    Param("pid_ki", 20.0, "rad/(rad s)", "PID integral gain", 0.0, 1e6),
    Param("pid_kd", 0.0, "rad s/rad", "PID derivative gain", 0.0, 1e3),
)


class _JointLaw:
    """One joint's law: error -> drive pulley angle command."""

    def __init__(self, p: Mapping, period: float, joint: str = "ankle"):
        self.kind = p["law"]
        pick = (lambda key: p.get(f"nb_{joint}_{key}") or p[f"nb_{key}"])
        self.period = period
        self.edot_mode = p["nb_edot"]
        if self.kind == "nussbaum":
            self.nb = NussbaumAdaptive(NussbaumGains(m=pick("m"), epsilon=p["nb_epsilon"], beta=p["nb_beta"],
                                                     delta1=pick("delta1"), delta2=pick("delta2"),
                                                     alpha=pick("alpha"), zeta0=p["nb_zeta0"]))
        else:
            self.pid = PID(PIDGains(p["pid_kp"], p["pid_ki"], p["pid_kd"]), period)

    def reset(self) -> None:
        (self.nb if self.kind == "nussbaum" else self.pid).reset()

    def command(self, t: float, y: float, ydot: float, y_ref: float, yref_dot: float) -> float:
        if self.kind == "nussbaum":
            mode = self.edot_mode
            edot = (ydot - yref_dot) if mode == "measured" else (-yref_dot if mode == "reference" else 0.0)
            return self.nb.step(t, y - y_ref, edot, y_ref, self.period)
        return self.pid.step(y_ref - y, yref_dot - ydot)

    def signals(self) -> tuple[float, float]:
        if self.kind == "nussbaum":
            return self.nb.zeta, self.nb.dhat
        return self.pid.integral, 0.0


class RunningFootController:
    """Shank servos along their references; ankle and MTPJ by the chosen law through the cables.

    ``p``: the :data:`PARAMS` values; ``servo_lead``: k_v/k_p [s] of each shank servo (the rig's
    constants ``shank_x_lead_s``, ...). Signals: each law's states (Nussbaum ζ and D̂*, or the PID's
    integral and 0) as ``<joint>_state1`` and ``<joint>_state2``."""

    def __init__(self, p: Mapping, servo_lead: Mapping[str, float], period: float = 0.001):
        self.period = period
        self.laws = {"ankle": _JointLaw(p, period, "ankle"), "mtpj": _JointLaw(p, period, "mtpj")}
        self._lead = tuple(float(servo_lead[n]) for n in SHANK)
        self._ankle, self._mtpj = self.laws["ankle"], self.laws["mtpj"]
        self._cmd = {name: 0.0 for name in ACTUATORS}
        self._sig = {"ankle_state1": 0.0, "ankle_state2": 0.0, "mtpj_state1": 0.0, "mtpj_state2": 0.0}
        self._idx = np.arange(len(READS), dtype=np.intp)

    @classmethod
    def from_context(cls, ctx) -> RunningFootController:
        """The shipped controller of a slot (:class:`leg_testbench.control.ControllerContext`)."""
        lead = {n: ctx.constants[f"{n}_lead_s"] for n in SHANK}
        return cls(ctx.params, lead, ctx.period)

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        missing = [n for n in READS if n not in names]
        if missing:
            raise KeyError(f"RunningFootController needs y[{missing[0]!r}]; the slot offers {names}")
        self._idx = np.array([names.index(n) for n in READS], dtype=np.intp)
        for law in self.laws.values():
            law.reset()

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        (ya, yva, ym, yvm, q0, qd0, q1, qd1, q2, qd2, q3, qd3, q4, qd4) = y.values[self._idx].tolist()
        cmd, sig = self._cmd, self._sig
        lp, lx, lz = self._lead
        cmd["shank_pitch"] = q2 + lp * qd2
        cmd["shank_x"] = q3 + lx * qd3
        cmd["shank_z"] = q4 + lz * qd4
        ankle, mtpj = self._ankle, self._mtpj
        cmd["ankle_drive"] = ankle.command(t, ya, yva, q0, qd0)
        cmd["mtpj_drive"] = mtpj.command(t, ym, yvm, q1, qd1)
        sig["ankle_state1"], sig["ankle_state2"] = ankle.signals()
        sig["mtpj_state1"], sig["mtpj_state2"] = mtpj.signals()
        return cmd

    def signals(self) -> Mapping[str, float]:
        return self._sig

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part (leg_testbench.compiled) with the Nussbaum law (None with
        the PID): the laws' states move into arrays at the tick the compiled loop takes over."""
        if any(law.kind != "nussbaum" for law in self.laws.values()):
            return None
        from leg_testbench.compiled import Call, CompiledController

        modes = {"measured": 0.0, "reference": 1.0, "none": 2.0}
        # per joint: m, epsilon, beta, delta1, delta2, alpha, e-dot mode; state: integral, zeta, dhat
        gains = np.array([[law.nb.gains.m, law.nb.gains.epsilon, law.nb.gains.beta, law.nb.gains.delta1,
                           law.nb.gains.delta2, law.nb.gains.alpha, modes[law.edot_mode]]
                          for law in (self._ankle, self._mtpj)])
        self._nb_state = np.array([[law.nb.integral, law.nb.zeta, law.nb.dhat] for law in (self._ankle, self._mtpj)])
        self._command_array, self._signal_array = np.zeros(len(ACTUATORS)), np.zeros(len(self._sig))
        call = Call(_foot_tick, (frame, self._idx.astype(np.int64), np.array(self._lead), gains, self._nb_state,
                                 float(self.period), self._command_array, self._signal_array), with_time=True)
        return CompiledController((call,), ACTUATORS, self._command_array, self._signal_array, sync=self._sync)

    def _sync(self) -> None:
        """The laws' Python state and the signals from the compiled loop's arrays."""
        for law, (integral, zeta, dhat) in zip((self._ankle, self._mtpj), self._nb_state.tolist()):
            law.nb.integral, law.nb.zeta, law.nb.dhat = integral, zeta, dhat
        self._sig.update(zip(tuple(self._sig), self._signal_array.tolist()))


@njit(cache=True)
def _nussbaum_step(t, error, edot, y_ref, dt, g, state):
    """NussbaumAdaptive.step (eqs. 2-7) on ``state`` (integral, zeta, dhat): the same operations."""
    m, epsilon, beta, delta1, delta2, alpha = g[0], g[1], g[2], g[3], g[4], g[5]
    z = error + alpha * state[0]
    smoothing = epsilon * math.exp(-beta * t)
    ubar = m * z + z / (abs(z) + smoothing) * state[2] - y_ref + edot / alpha
    zeta = state[1]
    u = zeta * zeta * math.cos(zeta) * ubar
    zeta_dot = delta1 * ubar * z
    dhat_dot = delta2 * z * z / (abs(z) + epsilon * math.exp(-beta * t))
    state[0] += error * dt
    state[1] += zeta_dot * dt
    state[2] += dhat_dot * dt
    return u


@njit(cache=True)
def _foot_tick(t, frame, idx, lead, gains, state, dt, command, signals):
    """RunningFootController.step with Nussbaum laws: commands in ACTUATORS order, signals in key order."""
    ya, yva, ym, yvm = frame[idx[0]], frame[idx[1]], frame[idx[2]], frame[idx[3]]
    q0, qd0, q1, qd1 = frame[idx[4]], frame[idx[5]], frame[idx[6]], frame[idx[7]]
    q2, qd2, q3, qd3, q4, qd4 = frame[idx[8]], frame[idx[9]], frame[idx[10]], frame[idx[11]], frame[idx[12]], frame[
        idx[13]]
    command[0] = q3 + lead[1] * qd3  # shank_x
    command[1] = q4 + lead[2] * qd4  # shank_z
    command[2] = q2 + lead[0] * qd2  # shank_pitch
    for j in range(2):
        y, ydot, y_ref, yref_dot = (ya, yva, q0, qd0) if j == 0 else (ym, yvm, q1, qd1)
        mode = gains[j, 6]
        edot = (ydot - yref_dot) if mode == 0.0 else (-yref_dot if mode == 1.0 else 0.0)
        command[3 + j] = _nussbaum_step(t, y - y_ref, edot, y_ref, dt, gains[j], state[j])
        signals[2 * j], signals[2 * j + 1] = state[j, 1], state[j, 2]


class Idle:
    """Commands 0 to every actuator it is given (a replay: the rig's drives hold their reference pose)."""

    def __init__(self, period: float = 0.001):
        self.period = period
        self._cmd: dict[str, float] = {}

    @classmethod
    def from_context(cls, ctx) -> Idle:
        return cls(ctx.period)

    def reset(self, io: RigIO) -> None:
        self._cmd = {a.name: 0.0 for a in io.actuators}

    def step(self, t: float, y) -> Mapping[str, float]:
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return {}
