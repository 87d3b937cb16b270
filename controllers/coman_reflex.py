"""The Geyer–Herr reflex controller dynamically scaled to COMAN (seed 001 §III-B), with the seed's extra
swing TA stimulation and zero-position tracking of the non-sagittal leg joints.

Pure (no MuJoCo, no I/O): sensor readings in, joint commands out.

* Scaling (seed §III-B, its ref. [21]; ``leg_testbench.muscles.scaling``): lengths × λ_L (COMAN leg,
  hip axis to sole, / GH2010's 1.0 m), masses × λ_M (COMAN / 80 kg), time × λ_T = √λ_L. Muscles:
  F_max × λ_M, l_opt, l_slack, lever arms × λ_L, v_max / λ_T, τ_act × λ_T. Reflex layer: the neural
  delays, the load low-pass and the trunk-rate gain k_d [s/rad] × λ_T; force gains (per F_max),
  length offsets (per l_opt) and angle gains are dimensionless and stay. Load λ = F/T fz / (m_upper g),
  the mass above the hips (the GH HAT); stance threshold 10 N × λ_M.
* Conventions: COMAN (URDF = seed Fig. 1) hip flexion < 0, knee flexion > 0, ankle dorsiflexion < 0 →
  GH inner angles φ_ankle = π/2 + q, φ_knee = π − q, φ_hip = π + q; a GH torque (positive increases φ)
  is τ = SIGN · τ_GH with SIGN = (+1, −1, +1) per (ankle, knee, hip). :data:`SIGN`, :data:`OFFSET`.
* Trunk pitch θ (forward lean > 0) from the waist IMU's orientation plus the WaistSag encoder (seed
  §III-B: "integrate signals provided by the IMU ... adding the trunk angles contribution using forward
  kinematics"); θ̇ from the gyro about the waist's y axis plus the WaistSag rate.
* Extra swing TA stimulation (seed §III-B): S_TA += k_φa (φ_a − φ_a,th) on a swing leg, φ_a the COMAN
  ankle angle, k_φa = 4, φ_a,th = −0.1 rad; the sum clipped to [S_min, S_max] as every stimulation.
* Start (seed §IV-A: "an initial contact between the robot feet and the running treadmill initiated
  the reflex chain"): until a foot's fz first exceeds the stance threshold, a joint PD holds the
  initial posture; at that tick the muscles start (tendons at slack, A = 0.01) and the reflexes run.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from leg_testbench.controllers.reflex_geyer_herr import K_SMAX, K_SMIN, SIDES, TA, GeyerHerrController, GHReflexParams, reflex_step
from leg_testbench.muscles import gh_leg_muscles, scale_factors, scale_hill
from leg_testbench.muscles.gh import gh_control_step, mtu_geometry
from leg_testbench.muscles.params import P_LSLACK
from leg_testbench.muscles.scaling import ScaleFactors

HUMAN_LEG_LENGTH, HUMAN_MASS = 1.0, 80.0  # GH2010 (reference geyer_herr_2010.md §4.1)
HUMAN_STANCE_THRESHOLD = 10.0  # [N] the walker's contact threshold
SIGN = np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0])  # (l_ankle, l_knee, l_hip, r_ankle, r_knee, r_hip)
OFFSET = np.array([math.pi / 2, math.pi, math.pi] * 2)
TIME_FIELDS = ("delay_short", "delay_mid", "delay_long", "load_filter_tau", "k_d")
K_TA_EXTRA, PHI_TA_TH = 4.0, -0.1  # seed §III-B
# Geyer & Herr 2010 joint soft limits (reference geyer_herr_2010.md §4.4, [MECH] §1.6), GH inner angles:
# ankle [70°, 130°], knee ≤ 175°, hip ≤ 230°; c = 0.3 N m/deg, ω_max = 1°/s (human size, scaled below)
SOFT_LO = np.radians([70.0, -1e6, -1e6] * 2)
SOFT_HI = np.radians([130.0, 175.0, 230.0] * 2)
SOFT_C, SOFT_WMAX = 0.3 / math.radians(1.0), math.radians(1.0)


def coman_scale(leg_length: float, mass: float) -> ScaleFactors:
    return scale_factors(leg_length, mass, HUMAN_LEG_LENGTH, HUMAN_MASS)


def scaled_reflex_params(base: GHReflexParams, s: ScaleFactors) -> GHReflexParams:
    """Time-valued reflex parameters × λ_T; the rest are dimensionless."""
    return replace(base, **{f: getattr(base, f) * s.time for f in TIME_FIELDS})


def scaled_muscles(s: ScaleFactors):
    params, geometry = gh_leg_muscles(SIDES)
    return scale_hill(params, geometry, s)


def to_gh(q: np.ndarray) -> np.ndarray:
    """COMAN sagittal angles (l_ank, l_knee, l_hip, r_ank, r_knee, r_hip) [rad] -> GH inner angles."""
    return OFFSET + SIGN * np.asarray(q)


@njit(cache=True)
def trunk_pitch(v, iq, ig, r_rel, iws, iwsv):
    """(θ, θ̇): waist pitch from the IMU quaternion v[iq:iq+4] (w, x, y, z) with R_waist = R_imu R_rel^T,
    rate from the gyro v[ig:ig+3] (IMU frame) about the waist y axis, plus the WaistSag angle and rate."""
    w, x, y, z = v[iq], v[iq + 1], v[iq + 2], v[iq + 3]
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z); R[0, 1] = 2 * (x * y - z * w); R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w); R[1, 1] = 1 - 2 * (x * x + z * z); R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w); R[2, 1] = 2 * (y * z + x * w); R[2, 2] = 1 - 2 * (x * x + y * y)
    # waist x axis in the world: R_imu @ (R_rel^T e_x) = R @ r_rel[0, :]
    ax = R[0, 0] * r_rel[0, 0] + R[0, 1] * r_rel[0, 1] + R[0, 2] * r_rel[0, 2]
    az = R[2, 0] * r_rel[0, 0] + R[2, 1] * r_rel[0, 1] + R[2, 2] * r_rel[0, 2]
    theta = math.atan2(-az, ax)
    # gyro about the waist y axis: ω_imu · (R_rel^T e_y) = ω_imu · r_rel[1, :]
    rate = v[ig] * r_rel[1, 0] + v[ig + 1] * r_rel[1, 1] + v[ig + 2] * r_rel[1, 2]
    if iws >= 0:
        theta += v[iws]
        rate += v[iwsv]
    return theta, rate


@njit(cache=True)
def coman_tick(layout, thr, w, v, phi, x, K, fmax, delays, buf, state, alpha, stim, signals,
               P, C, G, lce, act, dt, nsub, force, lmtu, arms, torque, cmd, r_rel, k_ta, phi_ta_th, soft):
    """One 1 ms control tick in one numba call: sensors -> GH inputs -> reflexes -> extra swing TA ->
    muscles (nsub substeps) -> SEA torque references cmd (COMAN signs). ``layout`` (int64): 6 joint
    angles, 2 knee rates, 2 fz (l, r), quat start, gyro start, WaistSag angle, WaistSag rate (−1: none),
    6 joint rates (GH joint order). ``soft`` = (c, ω_max) of the scaled soft limits (c = 0: none)."""
    for j in range(6):
        phi[j] = SIGN[j] * v[layout[j]] + OFFSET[j]
    M = force.shape[0]
    for m in range(M):
        x[m] = force[m]  # IN_F
        x[14 + m] = lce[m] / P[m, 2]  # IN_LCE
    for leg in range(2):
        g = v[layout[8 + leg]]
        x[28 + leg] = 1.0 if g > thr else 0.0  # IN_CONTACT
        x[30 + leg] = g / w  # IN_LOAD
        x[34 + leg] = SIGN[1] * v[layout[6 + leg]]  # IN_KNEE_RATE (GH)
    x[32] = phi[1]
    x[33] = phi[4]
    theta, rate = trunk_pitch(v, layout[10], layout[11], r_rel, layout[12], layout[13])
    x[36] = theta
    x[37] = rate
    reflex_step(K, fmax, delays, buf, state, x, alpha, stim, signals)
    smin, smax = K[K_SMIN], K[K_SMAX]
    for leg in range(2):
        if signals[leg] < 0.5:  # swing: S_TA+ = k (φ_a − φ_a,th), φ_a the COMAN ankle angle
            qa = phi[3 * leg] - OFFSET[3 * leg]
            s = stim[7 * leg + TA] + k_ta * (qa - phi_ta_th)
            stim[7 * leg + TA] = smin if s < smin else (smax if s > smax else s)
    gh_control_step(P, C, G, phi, stim, lce, act, dt, nsub, force, lmtu, arms, torque)
    c, wm = soft[0], soft[1]
    for j in range(6):
        tau = torque[j]
        if c > 0.0:
            dphi = SIGN[j] * v[layout[14 + j]]
            p = phi[j]
            if p > SOFT_HI[j] and dphi > -wm:
                tau -= c * (p - SOFT_HI[j]) * (1.0 + dphi / wm)
            elif p < SOFT_LO[j] and dphi < wm:
                tau -= c * (p - SOFT_LO[j]) * (1.0 - dphi / wm)
        cmd[j] = SIGN[j] * tau


class ComanReflex:
    """The scaled GH law with COMAN's sensors and sign conventions (see module docstring).

    ``step(v)`` takes a rig sensor vector laid out per ``layout`` (see :func:`coman_tick`) and returns
    the 6 SEA torque references [N m] in GH joint order (l_ankle, l_knee, l_hip, r_ankle, r_knee, r_hip).
    """

    def __init__(self, params: GHReflexParams, s: ScaleFactors, upper_body_weight: float, *,
                 period: float = 1e-3, substeps: int = 4, ta_extra: bool = True, k_ta: float = K_TA_EXTRA,
                 phi_ta_th: float = PHI_TA_TH, imu_rpy=(math.pi / 2, 0.0, math.pi / 2), soft_limits: bool = True):
        self.scale = s
        self.law = GeyerHerrController(scaled_reflex_params(params, s), period=period, substeps=substeps,
                                       stance_threshold=HUMAN_STANCE_THRESHOLD * s.mass,
                                       load_weight=upper_body_weight, muscles=scaled_muscles(s))
        self.k_ta = float(k_ta) if ta_extra else 0.0
        self.phi_ta_th = float(phi_ta_th)
        # soft limits scaled: stiffness [N m/rad] × λ_M λ_L, relaxation speed [rad/s] / λ_T
        self.soft = np.array([SOFT_C * s.torque, SOFT_WMAX / s.time]) if soft_limits else np.zeros(2)
        # R_rel (IMU in waist), URDF rpy = fixed axes x, y, z (Rz Ry Rx): rows = waist axes in the IMU frame
        self.r_rel = np.ascontiguousarray(Rotation.from_euler("xyz", imu_rpy).as_matrix())
        self.phi = np.zeros(6)
        self.cmd = np.zeros(6)
        m = self.law.muscles
        self._lce_prev = np.zeros_like(m.lce)
        self._muscle_mass = muscle_masses(m.P)
        self.metabolic_power = 0.0  # [W] of the last period (Umberger 2003, see umberger_power)

    @property
    def stance_threshold(self) -> float:
        return self.law.stance_threshold

    def reset(self, q: np.ndarray) -> None:
        """Muscles at the COMAN angles q (GH joint order), tendons slack; reflex history cleared."""
        self.law.reset(to_gh(q))

    def step(self, layout: np.ndarray, v: np.ndarray) -> np.ndarray:
        r, m, law = self.law.reflex, self.law.muscles, self.law
        self._lce_prev[:] = m.lce
        coman_tick(layout, law.stance_threshold, law.load_weight, v, self.phi, law.x, r.K, r.fmax, r.delays, r.buf,
                   r.state, r.alpha, r.stim, r.signals, m.P, m.C, m.G, m.lce, m.act, law.period / law.substeps,
                   law.substeps, m.force, m.lmtu, m.arms, m.torque, self.cmd, self.r_rel, self.k_ta, self.phi_ta_th, self.soft)
        self.metabolic_power = umberger_power(m.P, m.C, self._lce_prev, m.lce, m.act, r.stim, m.force, law.period,
                                              FAST_TWITCH_PCT, self._muscle_mass)
        return self.cmd


@njit(cache=True)
def coman_start(q, G, P, lmtu, arms, lce, act, force, torque, buf, state, stim, signals, stim_min):
    """ComanReflex.reset at the first contact: the muscles at the COMAN angles q (GH order) with their
    tendons slack and activation 0.01, the reflex history cleared (GHMuscles.reset, GeyerHerrReflex.reset)."""
    angles = OFFSET + SIGN * q
    mtu_geometry(G, P, angles, lmtu, arms)
    for m in range(lce.shape[0]):
        lce[m] = lmtu[m] - P[m, P_LSLACK]
    act[:] = 0.01
    force[:] = 0.0
    torque[:] = 0.0
    buf[:] = 0.0
    state[:] = 0.0
    stim[:] = stim_min
    signals[:] = 0.0


@njit(cache=True)
def coman_step(frame, used, v, layout, thr, w, phi, x, K, fmax, delays, buf, state, alpha, stim, signals, P, C, G,
               lce, act, dt, nsub, force, lmtu, arms, torque, cmd, r_rel, k_ta, phi_ta_th, soft, lce_prev, period, ft,
               mass, metabolic):
    """ComanReflex.step from the slot's frame (its entries ``used`` gathered into ``v``): the tick
    (:func:`coman_tick`) and the period's metabolic power into ``metabolic[0]``; the same operations."""
    for k in range(used.shape[0]):
        v[k] = frame[used[k]]
    lce_prev[:] = lce
    coman_tick(layout, thr, w, v, phi, x, K, fmax, delays, buf, state, alpha, stim, signals, P, C, G, lce, act, dt,
               nsub, force, lmtu, arms, torque, cmd, r_rel, k_ta, phi_ta_th, soft)
    metabolic[0] = umberger_power(P, C, lce_prev, lce, act, stim, force, period, ft, mass)


# --- metabolic energy of the virtual muscles (seed §III-D: "metabolic energy consumption in the virtual
# muscles contraction per unit distance walked") -------------------------------------------------------
# The muscles module has no metabolic model; this is Umberger, Gerritsen & Martin (2003), "A model of
# human muscle energy expenditure", Comput. Methods Biomech. Biomed. Eng. 6(2):99-111, per muscle [W/kg]:
#   A = u if u > a else (u + a)/2 (u stimulation, a activation), S = 1.5 (aerobic);
#   activation/maintenance  Ḣ_AM = (1.28 FT + 25) A^0.6 S, × (0.4 + 0.6 f_L) when l̃_CE > 1;
#   shortening (v̄ ≤ 0)     Ḣ_SL = (−α_ST v̄ (1 − FT/100) − α_FT v̄ FT/100) A² S,
#   lengthening (v̄ > 0)    Ḣ_SL = α_L v̄ A S,   × f_L when l̃_CE > 1;
#   α_ST = 100/v̄_max,ST, α_FT = 153/v̄_max,FT, α_L = 4 α_ST, v̄_max,FT = the muscle's v_max [l_opt/s],
#   v̄_max,ST = v̄_max,FT/2.5; heat Ḣ_AM + Ḣ_SL at least 1 W/kg; work Ẇ = −F v_CE / m (negative work
#   counted as in Umberger 2003). Muscle mass m = ρ F_max l_opt / σ, ρ = 1059.7 kg/m³, σ = 0.25 MPa (the
#   same paper), with the scaled F_max, l_opt. Fast-twitch fractions FT [%]: ESTIMATES from the usual
#   human fibre-type tables (SOL 20, TA 27, GAS 50, VAS 50, HAM 35, GLU 45, HFL 50).
FAST_TWITCH_PCT = np.array([20.0, 27.0, 50.0, 50.0, 35.0, 45.0, 50.0] * 2)
MUSCLE_DENSITY, SPECIFIC_TENSION = 1059.7, 0.25e6


def muscle_masses(P: np.ndarray) -> np.ndarray:
    """ρ F_max l_opt / σ per muscle [kg] from the packed HillParams (columns F_max, v_max, l_opt, l_slack)."""
    return MUSCLE_DENSITY * P[:, 0] * P[:, 2] / SPECIFIC_TENSION


@njit(cache=True)
def umberger_power(P, C, lce_prev, lce, act, stim, force, period, ft, mass):
    """Total metabolic power [W] of the muscles over one control period (module comment above)."""
    w, c = C[0], C[1]
    total = 0.0
    for m in range(P.shape[0]):
        lopt, vmax_ft = P[m, 2], P[m, 1]
        v = (lce[m] - lce_prev[m]) / period / lopt  # [l_opt/s], lengthening > 0
        u, a = stim[m], act[m]
        A = u if u > a else 0.5 * (u + a)
        lt = lce[m] / lopt
        x = abs((lt - 1.0) / w)
        fl = math.exp(math.log(c) * x * x * x)
        f = ft[m] / 100.0
        h_am = (1.28 * ft[m] + 25.0) * A ** 0.6 * 1.5
        a_st = 100.0 / (vmax_ft / 2.5)
        a_ft = 153.0 / vmax_ft
        if v <= 0.0:
            h_sl = (-a_st * v * (1.0 - f) - a_ft * v * f) * A * A * 1.5
        else:
            h_sl = 4.0 * a_st * v * A * 1.5
        if lt > 1.0:
            h_am *= 0.4 + 0.6 * fl
            h_sl *= fl
        heat = h_am + h_sl
        if heat < 1.0:
            heat = 1.0
        work = -force[m] * v * lopt / mass[m]
        total += (heat + work) * mass[m]
    return total
