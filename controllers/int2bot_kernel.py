"""The Int²Bot tracking controller's tick compiled (issue 16): computed torque (eq. 2) on the analytic
model of eq. 1 plus the fuzzy friction compensation (Fig. 4), the same arithmetic as the readable laws
(``computed_torque``, ``int2bot_model``, ``friction_compensation``), which stay the reference
(``leg_testbench.kernels.reference_implementations``; the tests compare both within 1e-12).

Both compute in the same order (the reference's M q̈ is products summed in order, not a BLAS ``dot``),
so the kernel gives the reference's numbers bit for bit.
"""

from __future__ import annotations

import math

import numba
from numba import njit
import numpy as np

# constants' layout: the dynamics model, then per joint (ankle, knee) gains and compensation settings
I_A, I_RT, I_T, M_S, M_T, L_S, L_SP, L_TP, G, K_IT, PRINTED = range(11)
KP, KV, COULOMB, VISCOUS, RAMP, SPEED_LOW, SPEED_HIGH = (11 + 2 * k for k in range(7))
N_CONSTANTS = 25
# out's layout: τ and the compensation torque in the seed's convention (ψ, φ), whether it was on, the
# signals' errors (measured - reference, natural convention) and references (natural)
TAU, FC, FC_ON, ERROR, REFERENCE = 0, 2, 4, 5, 7
N_OUT = 9


def pack_constants(dynamics, kp, kv, compensation) -> np.ndarray:
    """The kernel's constants from the reference objects (Int2BotDynamics, gains, FuzzyFrictionCompensation)."""
    c = np.zeros(N_CONSTANTS)
    c[:9] = (dynamics.I_a, dynamics.I_rt, dynamics.I_t, dynamics.m_s, dynamics.m_t, dynamics.l_s,
             dynamics.l_sp, dynamics.l_tp, dynamics.g)
    printed = dynamics.variant == "as_printed"
    c[K_IT], c[PRINTED] = (2.0 if printed else 1.0), float(printed)
    for start, values in ((KP, kp), (KV, kv), (COULOMB, compensation.coulomb), (VISCOUS, compensation.viscous),
                          (RAMP, compensation.ramp_torque), (SPEED_LOW, compensation.speed_low),
                          (SPEED_HIGH, compensation.speed_high)):
        c[start:start + 2] = np.asarray(values, dtype=float)
    return c


@numba.njit(cache=True)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@numba.njit(cache=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@numba.njit(cache=True)
def tracking_tick(v, idx, c, out):
    """One tick: ``v`` the frame's values, ``idx`` the positions of READS in it, ``c`` pack_constants(),
    ``out`` (N_OUT,) the results (layout above)."""
    # natural -> seed convention: ψ = π - ankle, φ = knee
    q0, q1 = math.pi - v[idx[0]], v[idx[1]]
    qd0, qd1 = -v[idx[2]], v[idx[3]]
    r0, r1 = math.pi - v[idx[4]], v[idx[5]]
    rd0, rd1 = -v[idx[6]], v[idx[7]]
    rdd0, rdd1 = -v[idx[8]], v[idx[9]]
    a0 = rdd0 + c[KP] * (r0 - q0) + c[KV] * (rd0 - qd0)
    a1 = rdd1 + c[KP + 1] * (r1 - q1) + c[KV + 1] * (rd1 - qd1)
    k, mt, ls, lt = c[K_IT], c[M_T], c[L_S], c[L_TP]
    cphi = math.cos(q1)
    m11 = c[I_A] + k * c[I_T] + mt * (ls * ls + 2.0 * cphi * ls * lt + lt * lt)
    m12 = k * c[I_T] + mt * (lt * lt + ls * cphi * lt)
    m22 = mt * lt * lt + c[I_RT] + k * c[I_T]
    tm0 = m11 * a0 + m12 * a1
    tm1 = m12 * a0 + m22 * a1
    h = mt * ls * lt * math.sin(q1)
    if c[PRINTED] != 0.0:
        c0 = -2.0 * h * qd1 * qd1 - h * qd0 * qd1
        c1 = h * qd1 * qd0
    else:
        c0 = -h * (2.0 * qd0 * qd1 + qd1 * qd1)
        c1 = h * qd0 * qd0
    thigh = c[G] * lt * mt * math.sin(q0 + q1)
    g0 = thigh + c[G] * (c[L_SP] * c[M_S] + ls * mt) * math.sin(q0)
    tau0 = tm0 + c0 + g0
    tau1 = tm1 + c1 + thigh
    fc0 = fc1 = 0.0
    on = v[idx[10]] > 0.5
    if on:
        for j in range(2):
            qd, tm = (qd0, tm0) if j == 0 else (qd1, tm1)
            low = c[COULOMB + j] * _clip(tm / c[RAMP + j], -1.0, 1.0)
            high = c[COULOMB + j] * _sign(qd) + c[VISCOUS + j] * qd
            mu = _clip((abs(qd) - c[SPEED_LOW + j]) / (c[SPEED_HIGH + j] - c[SPEED_LOW + j]), 0.0, 1.0)
            fc = (1.0 - mu) * low + mu * high
            if j == 0:
                fc0 = fc
            else:
                fc1 = fc
        tau0 += fc0
        tau1 += fc1
    out[TAU], out[TAU + 1], out[FC], out[FC + 1] = tau0, tau1, fc0, fc1
    out[FC_ON] = 1.0 if on else 0.0
    out[ERROR], out[ERROR + 1] = r0 - q0, q1 - r1
    out[REFERENCE], out[REFERENCE + 1] = v[idx[4]], r1



@njit(cache=True)
def compiled_tick(v, idx, c, out, command, signals):
    """:func:`tracking_tick`, then the command (ankle_torque, knee_torque) and the signals in the
    controller's key order, natural convention (the compiled loop's controller and the Python path's)."""
    tracking_tick(v, idx, c, out)
    command[0], command[1] = -out[TAU], out[TAU + 1]  # seed -> natural convention
    signals[0], signals[1] = out[REFERENCE], out[REFERENCE + 1]
    signals[2], signals[3] = out[ERROR], out[ERROR + 1]
    signals[4], signals[5] = -out[FC], out[FC + 1]
    signals[6] = out[FC_ON]
