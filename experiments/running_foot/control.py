"""Running-foot composition: running-gait references and the controller that drives the five DOF.

Gait (all figures estimates for running at ~3.5 m/s, shapes after Novacheck 1998, "The biomechanics of
running", Gait & Posture 7: 77-95; model card): stride 0.70 s, contact 32 % of the stride (0.224 s);
keypoints (phase of stride from initial contact, degrees) of the ankle (dorsiflexion +), the MTPJ
(dorsiflexion +) and the foot's pitch to the ground (toes down +), joined by monotone cubics (PCHIP),
so that the foot-flat segment stays flat. The shank pitch follows as foot pitch + ankle angle.

Stance: the foot rolls without slipping on the belt, which moves back at the belt speed: about the
heel while toes-up, flat, then about the MTPJ; the ankle position follows from that. The load axis
``shank_z`` is a spring (leg stiffness k); its reference is lowered by F(t)/k, with
F(t) = F_peak sin(π t/T_c) the vertical force of a spring-mass runner of the loaded mass, whose impulse
per contact is M g T/2: F_peak = π M g T / (4 T_c). Swing: cubic Hermite from toe-off to touchdown
(touchdown ankle speed: belt speed back, 0.5 m/s down; estimate) plus a 6 cm lift.

The shank servos take position set points; their own drives add velocity feed-forward, which the
controller realises as ctrl = q_ref + (k_v/k_p) q̇_ref (the servo's k_v/k_p is the rig's figure).
The ankle and MTPJ laws (``law = nussbaum | pid``) see only the 12-bit joint encoders and command the
drive pulley angle u; neither knows the transmission's slope, backlash or friction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.interpolate import PchipInterpolator

from leg_testbench.controllers.nussbaum import NussbaumAdaptive, NussbaumGains
from leg_testbench.controllers.pid import PID, PIDGains
from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.rig import Param

from .rig import ANKLE_HEIGHT

STRIDE_S = 0.70
CONTACT_FRACTION = 0.32
# (phase, degrees)
ANKLE_KEYS = ((0.0, 3.0), (0.04, -2.0), (0.16, 18.0), (0.26, 5.0), (0.32, -18.0), (0.40, -22.0),
              (0.65, 5.0), (0.85, 6.0))
MTPJ_KEYS = ((0.0, 10.0), (0.05, 0.0), (0.16, 0.0), (0.29, 35.0), (0.34, 20.0), (0.5, 12.0), (0.8, 10.0))
FOOT_PITCH_KEYS = ((0.0, -10.0), (0.05, 0.0), (0.16, 0.0), (0.32, 40.0), (0.45, 55.0), (0.7, 15.0), (0.9, -5.0))
HEEL_X, MTPJ_X, HEEL_TO_MTPJ = -0.05, 0.14, 0.19  # sole points the foot rolls over, from the ankle [m]
TOUCHDOWN_VZ = -0.5
LIFT_M = 0.06


def _periodic_pchip(keys, period: float = 1.0) -> PchipInterpolator:
    ph = np.array([k[0] for k in keys])
    v = np.radians([k[1] for k in keys])
    ph = np.concatenate([ph - period, ph, ph + period])
    return PchipInterpolator(ph, np.tile(v, 3))


class RunningGait:
    """One stride of references tabulated at ``dt``; ``index(t)`` picks the sample at t mod T."""

    names = ("ankle", "mtpj", "shank_pitch", "shank_x", "shank_z")

    def __init__(self, speed: float, shoe_thickness: float, loaded_mass: float, leg_stiffness: float,
                 stride: float = STRIDE_S, contact_fraction: float = CONTACT_FRACTION, dt: float = 0.001,
                 x_touchdown: float | None = None):
        self.stride, self.dt = stride, dt
        self.contact = contact_fraction * stride
        n = int(round(stride / dt))
        self.n = n
        t = np.arange(n) * dt
        phase = t / stride
        ankle = _periodic_pchip(ANKLE_KEYS)(phase)
        mtpj = _periodic_pchip(MTPJ_KEYS)(phase)
        pitch = _periodic_pchip(FOOT_PITCH_KEYS)(phase)
        h = ANKLE_HEIGHT + shoe_thickness  # ankle above the ground with the sole just touching
        travel = speed * self.contact
        x0 = 0.5 * travel if x_touchdown is None else x_touchdown  # heel's ground point at touchdown
        x = np.empty(n)
        z = np.empty(n)
        stance = t < self.contact
        for i in np.flatnonzero(stance):
            phi = pitch[i]
            ground = x0 - speed * t[i]  # the heel's ground point, moving with the belt
            if phi <= 0.0:  # rolling on the heel
                px, pz, gx = HEEL_X, -h, ground
            else:  # rolling on the MTPJ (flat before: the MTPJ point is HEEL_TO_MTPJ ahead)
                px, pz, gx = MTPJ_X, -h, ground + HEEL_TO_MTPJ
            # ankle = ground point - R(φ) p, R rotates about +y by φ (toes down +)
            c, s = math.cos(phi), math.sin(phi)
            x[i] = gx - (c * px + s * pz)
            z[i] = 0.0 - (-s * px + c * pz)
        i_to = int(np.flatnonzero(stance)[-1])
        xs, zs = x[stance], z[stance]
        vx_to = (xs[-1] - xs[-2]) / dt
        vz_to = (zs[-1] - zs[-2]) / dt
        xs0, zs0 = x[0], z[0]
        swing = ~stance
        T_sw = (n - i_to - 1) * dt
        for i in np.flatnonzero(swing):
            s_ = (t[i] - t[i_to]) / (T_sw + dt)
            x[i] = _hermite(s_, x[i_to], xs0, vx_to * T_sw, -speed * T_sw)
            z[i] = _hermite(s_, z[i_to], zs0, vz_to * T_sw, TOUCHDOWN_VZ * T_sw) + LIFT_M * math.sin(math.pi * s_) ** 2
        # the load axis: reference lowered by F(t)/k in stance
        self.force_peak = math.pi * loaded_mass * 9.81 * stride / (4.0 * self.contact)
        force = np.where(stance, self.force_peak * np.sin(np.pi * np.clip(t / self.contact, 0, 1)), 0.0)
        z_ref = z - force / leg_stiffness
        shank_pitch = pitch + ankle
        q = np.column_stack([ankle, mtpj, shank_pitch, x, z_ref])
        qd = (np.roll(q, -1, axis=0) - np.roll(q, 1, axis=0)) / (2 * dt)
        self.q, self.qd = q, qd
        # per-tick lookups as Python floats (numpy scalar indexing costs more than the arithmetic)
        self.rows = [tuple(a) + tuple(b) for a, b in zip(q.tolist(), qd.tolist())]
        self.force_list = force.tolist()
        self.force_profile = force
        self.stance = stance

    def index(self, t: float) -> int:
        return int(round(t / self.dt)) % self.n


def _hermite(s: float, p0: float, p1: float, m0: float, m1: float) -> float:
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1


CONTROL_PARAMS = (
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
    Param("nb_mtpj_m", 0.05, "", "MTPJ Nussbaum m (0: nb_m; grid in running_foot_cable.py)", 0.0, 1e4),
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
    """Shank servos along the gait; ankle and MTPJ by the chosen law through the cables."""

    def __init__(self, gait: RunningGait, p: Mapping, servo_lead: Mapping[str, float], period: float = 0.001,
                 drive_shank: bool = True):
        self.period = period
        self.gait = gait
        self.drive_shank = drive_shank
        self.laws = {"ankle": _JointLaw(p, period, "ankle"), "mtpj": _JointLaw(p, period, "mtpj")}
        self.lead = np.array([servo_lead[n] for n in ("shank_pitch", "shank_x", "shank_z")])
        self._lead = tuple(float(x) for x in self.lead)
        self._ankle, self._mtpj = self.laws["ankle"], self.laws["mtpj"]
        self._cmd = {"shank_x": 0.0, "shank_z": 0.0, "shank_pitch": 0.0, "ankle_drive": 0.0, "mtpj_drive": 0.0}
        self._sig = {"ankle_reference": 0.0, "mtpj_reference": 0.0, "ankle_state1": 0.0, "ankle_state2": 0.0,
                     "mtpj_state1": 0.0, "mtpj_state2": 0.0, "load_force_reference": 0.0}
        self._idx: list[int] = []

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        self._idx = [names.index(n) for n in ("ankle_angle", "ankle_velocity", "mtpj_angle", "mtpj_velocity")]
        for law in self.laws.values():
            law.reset()

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        v = y.values.tolist()
        g = self.gait
        k = g.index(t)
        q0, q1, q2, q3, q4, qd0, qd1, qd2, qd3, qd4 = g.rows[k]
        cmd, sig = self._cmd, self._sig
        if self.drive_shank:
            lp, lx, lz = self._lead
            cmd["shank_pitch"] = q2 + lp * qd2
            cmd["shank_x"] = q3 + lx * qd3
            cmd["shank_z"] = q4 + lz * qd4
        ia, iva, im, ivm = self._idx
        ankle, mtpj = self._ankle, self._mtpj
        cmd["ankle_drive"] = ankle.command(t, v[ia], v[iva], q0, qd0)
        cmd["mtpj_drive"] = mtpj.command(t, v[im], v[ivm], q1, qd1)
        sig["ankle_reference"], sig["mtpj_reference"] = q0, q1
        sig["ankle_state1"], sig["ankle_state2"] = ankle.signals()
        sig["mtpj_state1"], sig["mtpj_state2"] = mtpj.signals()
        sig["load_force_reference"] = g.force_list[k]
        return cmd

    def signals(self) -> Mapping[str, float]:
        return self._sig
