"""Indego exo controllers for walking (seed 002 §5.2): the VMR knee/hip reflexes in the hip and knee motors,
and the motors off.

Pure laws (no MuJoCo, no I/O). They read the exo's own sensors: the encoders ``hip_angle``,
``knee_angle``, ``ankle_angle`` (+ ``_velocity``) [rad, natural convention: flexion and dorsiflexion
> 0], the foot-plate FSRs ``fsr_heel``, ``fsr_toe`` and the other foot's load ``contra_load`` [N], the
trunk sensor ``trunk_pitch`` (+ ``_velocity``) [rad; forward lean = −trunk pitch]; and they write the
motor torques ``exo_hip``, ``exo_knee`` [N m] (the drive clips them at 40 N m). The phase-based PD the
device ships is :mod:`controllers.indego_phase_pd`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from leg_testbench.controllers.vmr import (DelayLine, ReferencedVMRMuscles, VMRKneeHipParams, gh_referenced_muscles,
                                          knee_hip_stimulation)
from leg_testbench.muscles.params import VMRParams

STANCE_N = 20.0  # stance threshold on the FSR sum / the other foot's load [N] (estimate; FSR noise 2 N)

# what each law reads (the entries of y), in the order of the rig's sensors
VMR_SENSORS = ("hip_angle", "knee_angle", "knee_velocity", "ankle_angle", "fsr_heel", "fsr_toe", "trunk_pitch",
               "trunk_pitch_velocity", "contra_load")
ACTUATORS = ("exo_hip", "exo_knee")


class PassiveExo:
    """Motors off: commands zero torque and reads nothing."""

    def __init__(self, period: float = 1e-3):
        self.period = period

    def reset(self, io) -> None:
        pass

    def step(self, t, y):
        return {"exo_hip": 0.0, "exo_knee": 0.0}

    def signals(self):
        return {}


KNEE_HIP_MUSCLES = ("VAS", "HAM", "GAS", "GLU", "HFL")


def knee_hip_muscles() -> tuple[VMRParams, np.ndarray]:
    """VAS, HAM, GAS, GLU, HFL referenced as in Geyer–Herr (``controllers.vmr.gh_referenced_muscles``:
    GH2010's F_max, l_opt, slack, delays; optimum length at φ_ref; lever arms r0 cos(φ − φ_max) at the
    knee and ankle, constant at the hip). Returns (params, packed geometry)."""
    return gh_referenced_muscles(KNEE_HIP_MUSCLES)


class IndegoVMRKneeHip:
    """The exo's hip and knee motors driven by virtual muscles VAS, HAM, GLU, HFL, GAS with the D.5–D.11
    reflexes (``knee_hip_stimulation``) and GAS's D.3; the ankle encoder feeds GAS (seed §5.2).
    Stance: FSR sum > ``STANCE_N``; double support: also the other foot loaded; trunk lean forward =
    −trunk pitch; loads per ``body_weight`` [N] (wearer + exo). Exo torque = ``share`` × muscle torque.
    Reads :data:`VMR_SENSORS`.

    ``trunk_zero``: the Indego's trunk sensor sits on the pelvis, not on a trunk. With ``trunk_zero`` set,
    the sensor is calibrated so that this reading (the wearer's own walking posture) is the GH
    reference lean θ_ref: θ = θ_ref − (trunk_pitch − trunk_zero) (a sensor offset, not a gain)."""

    def __init__(self, body_weight: float, share: float, period: float = 1e-3, substeps: int = 2,
                 params: VMRKneeHipParams | None = None, g_gas: float = 1.1, s0_gas: float = 0.01,
                 trunk_zero: float | None = None):
        self.period, self.substeps, self.share, self.bw = period, int(substeps), float(share), float(body_weight)
        self.p = params or VMRKneeHipParams()
        # trunk-sensor calibration: the reading [rad] at which the wearer stands at the reflex's reference
        # lean θ_ref (None: the sensor's own zero, upright, is θ = 0)
        self.trunk_zero = trunk_zero
        self.mp, geometry = knee_hip_muscles()
        self.muscles = ReferencedVMRMuscles(self.mp, geometry)
        self.i = {n: self.mp.index(n) for n in self.mp.names}
        self.ticks = {n: max(int(round(float(self.mp.delays[self.i[n]]) / period)), 1) for n in self.mp.names}
        top = max(self.ticks.values()) + 1
        self.lines = {k: DelayLine(top) for k in ("f_VAS", "f_HAM", "f_GLU", "f_GAS", "l_HFL", "l_HAM", "knee", "knee_rate",
                                                   "ipsi", "contra", "theta", "theta_rate")}
        self.g_gas, self.s0_gas = g_gas, s0_gas
        self.u = np.full(self.mp.n, 0.01)
        self.q = np.zeros(3)
        self.theta_to = 0.0
        self._was_stance = False
        self._started = False
        self._cmd = {"exo_hip": 0.0, "exo_knee": 0.0}
        self._sig = {"muscle_hip_torque": 0.0, "muscle_knee_torque": 0.0, "stance": 0.0,
                     **{f"u_{n}": 0.0 for n in self.mp.names}}

    def reset(self, io) -> None:
        self._started = False

    def step(self, t: float, y) -> Mapping[str, float]:
        q = self.q
        q[0], q[1], q[2] = y["hip_angle"], y["knee_angle"], y["ankle_angle"]
        if not self._started:
            self.muscles.reset(q, 0.01)
            for line in self.lines.values():
                line.filled = False
            self._started = True
        m, fmax, i = self.muscles, self.mp.f_max, self.i
        ipsi = (y["fsr_heel"] + y["fsr_toe"]) / self.bw
        contra = y["contra_load"] / self.bw
        stance = ipsi * self.bw > STANCE_N
        if self.trunk_zero is None:
            theta = -y["trunk_pitch"]
        else:
            theta = self.p.theta_ref - (y["trunk_pitch"] - self.trunk_zero)
        theta_rate = -y["trunk_pitch_velocity"]
        if self._was_stance and not stance:
            self.theta_to = theta
        self._was_stance = stance
        L = self.lines
        for key, v in (("f_VAS", m.force[i["VAS"]] / fmax[i["VAS"]]), ("f_HAM", m.force[i["HAM"]] / fmax[i["HAM"]]),
                       ("f_GLU", m.force[i["GLU"]] / fmax[i["GLU"]]), ("f_GAS", m.force[i["GAS"]] / fmax[i["GAS"]]),
                       ("l_HFL", m.lce_norm[i["HFL"]]), ("l_HAM", m.lce_norm[i["HAM"]]), ("knee", q[1]),
                       ("knee_rate", y["knee_velocity"]), ("ipsi", ipsi), ("contra", contra), ("theta", theta),
                       ("theta_rate", theta_rate)):
            L[key].push(float(v))
        tk, tv, th = self.ticks["GAS"], self.ticks["VAS"], self.ticks["HAM"]
        dsup = 1.0 if (stance and contra * self.bw > STANCE_N) else 0.0
        u = knee_hip_stimulation(self.p, stance, dsup, f_vas=L["f_VAS"].read(tv), knee_flexion=L["knee"].read(tv),
                                 knee_flexion_rate=L["knee_rate"].read(tv), load_ipsi=L["ipsi"].read(th),
                                 load_contra=L["contra"].read(tv), theta=L["theta"].read(th),
                                 theta_rate=L["theta_rate"].read(th), theta_to=self.theta_to,
                                 f_ham=L["f_HAM"].read(th), f_glu=L["f_GLU"].read(th), lce_hfl=L["l_HFL"].read(th),
                                 lce_ham=L["l_HAM"].read(th))
        u_gas = self.s0_gas + (self.g_gas * L["f_GAS"].read(tk) if stance else 0.0)  # D.3
        for n, v in u.items():
            self.u[i[n]] = v
        self.u[i["GAS"]] = min(max(u_gas, 0.0), 1.0)
        tau = m.step(q, self.u, self.period, self.substeps)
        self._cmd["exo_hip"] = self.share * float(tau[0])
        self._cmd["exo_knee"] = self.share * float(tau[1])
        s = self._sig
        s["muscle_hip_torque"], s["muscle_knee_torque"], s["stance"] = float(tau[0]), float(tau[1]), float(stance)
        for n in self.mp.names:
            s[f"u_{n}"] = float(self.u[i[n]])
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return self._sig
