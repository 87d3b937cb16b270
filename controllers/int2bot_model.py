"""The Int²Bot's analytic dynamics (seed 003, eq. 1 and Table II), in the seed's own convention.

q = [ψ, φ]: ψ the shank angle measured from the downward vertical (180° = upright), φ the knee
angle (0 = straight, flexion positive, same sense of rotation as ψ); τ = [τ_a, τ_k].

The extracted text of Table II and of C(q̇, q) is garbled. ``variant="reconstructed"`` (default)
is the Lagrangian of the two-link chain that the seed derives (eq. 1 via Lagrange's equations):
    m11 = I_a + I_t + m_t (l_s² + 2 cos φ l_s l_t' + l_t'²)
    m12 = m21 = I_t + m_t (l_t'² + l_s cos φ l_t')
    m22 = m_t l_t'² + I_rt + I_t
    C   = [-m_t l_s l_t' sin φ (2 ψ̇ φ̇ + φ̇²),  m_t l_s l_t' sin φ ψ̇²]
    G   = g [l_t' m_t sin(ψ+φ) + (l_s' m_s + l_s m_t) sin ψ,  l_t' m_t sin(ψ+φ)]   (as printed)
``variant="as_printed"`` uses the text as extracted (2 I_t in M, C as printed), which lets a user
study the effect of that model mismatch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Int2BotDynamics:
    I_a: float = 0.16939  # reduced ankle inertia incl. drive train [kg m²] (Table III prints 16.939: model card)
    I_rt: float = 0.0305  # knee actuator (rotor) inertia [kg m²]
    I_t: float = 0.0062  # thigh inertia about its COM [kg m²]
    m_s: float = 0.8001  # shank mass [kg]
    m_t: float = 0.2054  # thigh mass [kg]
    l_s: float = 0.6  # shank length [m]
    l_sp: float = 0.4557  # COM(shank) - ankle [m]
    l_tp: float = 0.3411  # COM(thigh) - knee [m]
    g: float = 9.81
    variant: str = "reconstructed"

    def __post_init__(self):
        if self.variant not in ("reconstructed", "as_printed"):
            raise ValueError(f"variant must be 'reconstructed' or 'as_printed', got {self.variant!r}")

    @classmethod
    def from_constants(cls, c: Mapping[str, float], variant: str = "reconstructed") -> "Int2BotDynamics":
        return cls(I_a=c["I_a"], I_rt=c["I_rt"], I_t=c["I_t"], m_s=c["m_s"], m_t=c["m_t"], l_s=c["l_s"],
                   l_sp=c["l_sp"], l_tp=c["l_tp"], g=c.get("g", 9.81), variant=variant)

    def mass_matrix(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        phi = q[1]
        k = 2.0 if self.variant == "as_printed" else 1.0
        mt, ls, lt = self.m_t, self.l_s, self.l_tp
        c = math.cos(phi)
        m11 = self.I_a + k * self.I_t + mt * (ls * ls + 2.0 * c * ls * lt + lt * lt)
        m12 = k * self.I_t + mt * (lt * lt + ls * c * lt)
        m22 = mt * lt * lt + self.I_rt + k * self.I_t
        if out is None:
            out = np.empty((2, 2))
        out[0, 0], out[0, 1], out[1, 0], out[1, 1] = m11, m12, m12, m22
        return out

    def coriolis(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        h = self.m_t * self.l_s * self.l_tp * math.sin(q[1])
        psid, phid = qd[0], qd[1]
        if out is None:
            out = np.empty(2)
        if self.variant == "as_printed":
            out[0] = -2.0 * h * phid * phid - h * psid * phid
            out[1] = h * phid * psid
        else:
            out[0] = -h * (2.0 * psid * phid + phid * phid)
            out[1] = h * psid * psid
        return out

    def gravity(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        psi, phi = q[0], q[1]
        thigh = self.g * self.l_tp * self.m_t * math.sin(psi + phi)
        if out is None:
            out = np.empty(2)
        out[0] = thigh + self.g * (self.l_sp * self.m_s + self.l_s * self.m_t) * math.sin(psi)
        out[1] = thigh
        return out
