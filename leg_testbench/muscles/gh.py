"""Geyer–Herr Hill MTU, numba kernels (reference ``geyer_herr_2010.md`` §1, as wired in [MDL]).

State per muscle: l_CE [m] and activation A. Per substep of length dt (explicit, N substeps per
control period as seed 001 §III-B does, 4 per 1 ms):

    l_SE = l_MTU − l_CE,  f_SE = (ε/ε_ref)²⁺,  f_L = c^|(l̃−1)/w|³,  f_PE = ((l̃−1)/w)² for l̃ > 1,
    f_BE = ((l̃ − (1−w))/(w/2))² for l̃ < 1 − w,
    f_v = (f_SE + f_BE) / (A f_L + f_PE)      ([MDL] form: PE scaled with f_v, reference §1.4.2)
    ṽ = f_v⁻¹ (concentric / eccentric / linear overshoot branches, §1.4.3), dl_CE/dt = v_max l_opt ṽ
    dA/dt = (S − A)/τ                         (seed 001 eq. 1)

l_CE is advanced by forward Euler; A by the exact solution for S held over the substep
(A ← S + (A − S) e^{−dt/τ}), which is the analytic first-order response the model specifies.
MTU force F = F_max f_SE. Lever arms and l_MTU from joint angles: see ``params.Geometry``.
Everything loops over arrays of muscles and allocates nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .params import (C_C, C_EREF, C_K, C_N, C_TAU, C_W, COSINE, CONSTANT, G_KIND, G_PHIMAX, G_PHIREF, G_R0,
                     G_RHO, G_SIGN, P_FMAX, P_LOPT, P_LSLACK, P_VMAX)

FV_DENOMINATOR_FLOOR = 1e-9  # guard on A f_L + f_PE ([MDL] has none; reference §1.4.2)


@njit(cache=True)
def fv_inverse(fv: float, N: float, K: float) -> float:
    """CE velocity ṽ [v_max units, lengthening > 0] for a force-velocity factor f_v (reference §1.4.3)."""
    if fv <= 1.0:
        return (fv - 1.0) / (1.0 + K * fv)
    if fv <= N:
        x = (fv - N) / (N - 1.0)
        return (1.0 + x) / (1.0 - 7.56 * K * x)
    return 1.0 + 0.01 * (fv - N)


@njit(cache=True)
def force_velocity(v: float, N: float, K: float) -> float:
    """f_v(ṽ): (1 + ṽ)/(1 − K ṽ) concentric, N + (N − 1)(ṽ − 1)/(7.56 K ṽ + 1) eccentric."""
    if v <= 0.0:
        return (1.0 + v) / (1.0 - K * v)
    return N + (N - 1.0) * (v - 1.0) / (7.56 * K * v + 1.0)


@njit(cache=True)
def _elements(lce, lmtu, lopt, lslack, w, c, eref):
    """(f_SE, f_L, f_PE, f_BE) of one muscle."""
    eps = (lmtu - lce - lslack) / lslack
    fse = (eps / eref) ** 2 if eps > 0.0 else 0.0
    lt = lce / lopt
    x = abs((lt - 1.0) / w)
    fl = math.exp(math.log(c) * x * x * x)
    fpe = ((lt - 1.0) / w) ** 2 if lt > 1.0 else 0.0
    fbe = ((lt - (1.0 - w)) / (0.5 * w)) ** 2 if lt < 1.0 - w else 0.0
    return fse, fl, fpe, fbe


@njit(cache=True)
def gh_substeps(P, C, lmtu, stim, lce, act, dt, nsub, force):
    """Advance all muscles by ``nsub`` substeps of ``dt`` with l_MTU and S held; force[m] = F_MTU [N]."""
    w, c, N, K, eref, tau = C[C_W], C[C_C], C[C_N], C[C_K], C[C_EREF], C[C_TAU]
    decay = math.exp(-dt / tau)
    for m in range(P.shape[0]):
        lopt, lslack, vmax = P[m, P_LOPT], P[m, P_LSLACK], P[m, P_VMAX]
        s = stim[m]
        l, a = lce[m], act[m]
        for _ in range(nsub):
            fse, fl, fpe, fbe = _elements(l, lmtu[m], lopt, lslack, w, c, eref)
            den = a * fl + fpe
            if den < FV_DENOMINATOR_FLOOR:
                den = FV_DENOMINATOR_FLOOR
            v = fv_inverse((fse + fbe) / den, N, K)
            l += dt * vmax * lopt * v
            a = s + (a - s) * decay
        lce[m], act[m] = l, a
        fse, fl, fpe, fbe = _elements(l, lmtu[m], lopt, lslack, w, c, eref)
        force[m] = P[m, P_FMAX] * fse


@njit(cache=True)
def mtu_geometry(G, P, angles, lmtu, arms):
    """l_MTU [m] (M,) and signed lever arms arms[m, j] [m] (τ_j = Σ_m arms[m, j] F_m) at ``angles``."""
    M, J = G.shape[0], G.shape[1]
    for m in range(M):
        total = P[m, P_LOPT] + P[m, P_LSLACK]
        for j in range(J):
            kind = int(G[m, j, G_KIND])
            if kind == COSINE:
                s, r0, pmax, pref, rho = G[m, j, G_SIGN], G[m, j, G_R0], G[m, j, G_PHIMAX], G[m, j, G_PHIREF], G[m, j, G_RHO]
                phi = angles[j]
                total += s * rho * r0 * (math.sin(pref - pmax) - math.sin(phi - pmax))
                arms[m, j] = s * r0 * math.cos(phi - pmax)
            elif kind == CONSTANT:
                s, r0, pref, rho = G[m, j, G_SIGN], G[m, j, G_R0], G[m, j, G_PHIREF], G[m, j, G_RHO]
                total += s * rho * r0 * (pref - angles[j])
                arms[m, j] = s * r0
            else:
                arms[m, j] = 0.0
        lmtu[m] = total


@njit(cache=True)
def gh_control_step(P, C, G, angles, stim, lce, act, dt, nsub, force, lmtu, arms, torque):
    """One control period: geometry at ``angles``, ``nsub`` muscle substeps of ``dt``, joint torques."""
    mtu_geometry(G, P, angles, lmtu, arms)
    gh_substeps(P, C, lmtu, stim, lce, act, dt, nsub, force)
    for j in range(torque.shape[0]):
        torque[j] = 0.0
    for m in range(force.shape[0]):
        for j in range(torque.shape[0]):
            torque[j] += arms[m, j] * force[m]


class GHMuscles:
    """Holder of a GH muscle set's state and work arrays; nothing is allocated per step."""

    def __init__(self, params, geometry):
        self.params, self.geometry = params, geometry
        self.P, self.C, self.G = params.packed(), params.constants(), geometry.packed()
        M, J = params.n, len(geometry.joints)
        self.lce = np.zeros(M)
        self.act = np.zeros(M)
        self.force = np.zeros(M)
        self.lmtu = np.zeros(M)
        self.arms = np.zeros((M, J))
        self.torque = np.zeros(J)

    def reset(self, angles: np.ndarray, activation: float = 0.01) -> None:
        """Tendon at slack (reference §1.4.4: l_CE(0) = l_MTU(φ₀) − l_slack), A = ``activation``."""
        mtu_geometry(self.G, self.P, np.asarray(angles, dtype=float), self.lmtu, self.arms)
        self.lce[:] = self.lmtu - self.P[:, P_LSLACK]
        self.act[:] = activation
        self.force[:] = 0.0
        self.torque[:] = 0.0

    def step(self, angles: np.ndarray, stim: np.ndarray, period: float, substeps: int = 4) -> np.ndarray:
        gh_control_step(self.P, self.C, self.G, angles, stim, self.lce, self.act, period / substeps, substeps,
                        self.force, self.lmtu, self.arms, self.torque)
        return self.torque

    @property
    def lce_norm(self) -> np.ndarray:
        return self.lce / self.P[:, P_LOPT]
