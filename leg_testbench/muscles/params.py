"""Muscle parameter sets as plain data: per-muscle arrays, shared constants, joint geometry.

Two formulations share the geometry model (lever arms and MTU length from joint angles):

* Geyer–Herr (GH) form: ``HillParams`` + ``Geometry``; figures from ``../shared/reference/
  geyer_herr_2010.md`` §1–2 (Geyer's released code [MECH], same numbers in [THATTE]/[SONG]).
* VMR form (seed 002, appendix B): ``VMRParams``; the seed names the parameters (Table B.1) but gives
  no values ("obtained from previous literature [54]"), so the set here is an estimate built from the
  GH table where the muscles coincide, with van den Bogert's Hill constants (A = 0.25, g_max = 1.5),
  see ``vmr_leg_muscles``.

Kernels take the arrays from :meth:`HillParams.packed`/:meth:`Geometry.packed`/:meth:`VMRParams.packed`
(one float64 2-D array each), so a numba call unboxes few arguments.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

# Geometry kinds per (muscle, joint).
NONE, COSINE, CONSTANT = 0, 1, 2
# Column indices of Geometry.packed() (shape (M, J, 6)).
G_KIND, G_SIGN, G_R0, G_PHIMAX, G_PHIREF, G_RHO = range(6)
# Column indices of HillParams.packed() (shape (M, 4)).
P_FMAX, P_VMAX, P_LOPT, P_LSLACK = range(4)
# Shared constants vector of HillParams.constants().
C_W, C_C, C_N, C_K, C_EREF, C_TAU = range(6)


@dataclass(frozen=True)
class HillParams:
    """Geyer–Herr Hill MTU parameters (reference §1.1 shared constants, §2 table)."""

    names: tuple[str, ...]
    f_max: np.ndarray  # [N]
    v_max: np.ndarray  # [l_opt/s]
    l_opt: np.ndarray  # [m]
    l_slack: np.ndarray  # [m]
    w: float = 0.56  # width of the force-length curve [l_opt]
    c: float = 0.05  # force left at l_opt (1 ± w)
    N: float = 1.5  # eccentric force enhancement [F_max]
    K: float = 5.0  # force-velocity curvature
    eps_ref: float = 0.04  # tendon reference strain [l_slack]
    tau: float = 0.01  # excitation -> activation time constant [s]

    @property
    def n(self) -> int:
        return len(self.names)

    def packed(self) -> np.ndarray:
        return np.ascontiguousarray(np.column_stack([self.f_max, self.v_max, self.l_opt, self.l_slack]), dtype=float)

    def constants(self) -> np.ndarray:
        return np.array([self.w, self.c, self.N, self.K, self.eps_ref, self.tau], dtype=float)

    def index(self, name: str) -> int:
        return self.names.index(name)


@dataclass(frozen=True)
class Geometry:
    """Lever arms and MTU length changes per (muscle, joint), reference §1.6.

    kind COSINE: r(φ) = r0 cos(φ − φ_max), Δl = sign ρ r0 [sin(φ_ref − φ_max) − sin(φ − φ_max)];
    kind CONSTANT: r = r0, Δl = sign ρ r0 (φ_ref − φ). sign = +1: the muscle lengthens when φ
    decreases (plantarflexors, knee and hip extensors), −1 when φ increases (TA, knee flexors, HFL).
    Joint torque (positive increases φ): τ_j = Σ_m sign r(φ) F_m. l_MTU = l_opt + l_slack + Σ_j Δl.
    Angles are Geyer–Herr inner angles [rad] (ankle 90° neutral, knee/hip 180° straight).
    """

    joints: tuple[str, ...]
    kind: np.ndarray  # (M, J) int
    sign: np.ndarray  # (M, J)
    r0: np.ndarray  # (M, J) [m]
    phi_max: np.ndarray  # (M, J) [rad]
    phi_ref: np.ndarray  # (M, J) [rad]
    rho: np.ndarray  # (M, J)

    def packed(self) -> np.ndarray:
        return np.ascontiguousarray(np.stack([self.kind.astype(float), self.sign, self.r0, self.phi_max,
                                              self.phi_ref, self.rho], axis=-1), dtype=float)


# --- the Geyer–Herr 2010 leg (reference §2, [MECH]) ------------------------------------------------
GH_MUSCLES = ("SOL", "TA", "GAS", "VAS", "HAM", "GLU", "HFL")
GH_JOINTS = ("ankle", "knee", "hip")
_GH_TABLE = {  # F_max [N], v_max [l_opt/s], l_opt [m], l_slack [m]
    "SOL": (4000.0, 6.0, 0.04, 0.26),
    "TA": (800.0, 12.0, 0.06, 0.24),
    "GAS": (1500.0, 12.0, 0.05, 0.40),
    "VAS": (6000.0, 12.0, 0.08, 0.23),
    "HAM": (3000.0, 12.0, 0.10, 0.31),
    "GLU": (1500.0, 12.0, 0.11, 0.13),
    "HFL": (2000.0, 12.0, 0.11, 0.10),
}
# (muscle, joint): kind, sign, r0 [m], phi_max [deg], phi_ref [deg], rho
_GH_GEOMETRY = {
    ("SOL", "ankle"): (COSINE, +1, 0.05, 110.0, 80.0, 0.5),
    ("TA", "ankle"): (COSINE, -1, 0.04, 80.0, 110.0, 0.7),
    ("GAS", "ankle"): (COSINE, +1, 0.05, 110.0, 80.0, 0.7),
    ("GAS", "knee"): (COSINE, -1, 0.05, 140.0, 165.0, 0.7),
    ("VAS", "knee"): (COSINE, +1, 0.06, 165.0, 125.0, 0.7),
    ("HAM", "knee"): (COSINE, -1, 0.05, 180.0, 180.0, 0.7),
    ("HAM", "hip"): (CONSTANT, +1, 0.08, 0.0, 155.0, 0.7),
    ("GLU", "hip"): (CONSTANT, +1, 0.10, 0.0, 150.0, 0.5),
    ("HFL", "hip"): (CONSTANT, -1, 0.10, 0.0, 180.0, 0.5),
}
# Feedback delays per muscle (reference §2 last row): long 20 ms ankle, mid 10 ms knee, short 5 ms hip.
GH_DELAYS = {"SOL": 0.020, "TA": 0.020, "GAS": 0.020, "VAS": 0.010, "HAM": 0.005, "GLU": 0.005, "HFL": 0.005}


def gh_leg_muscles(sides: Sequence[str] = ("",)) -> tuple[HillParams, Geometry]:
    """The 7 GH2010 muscles per leg; ``sides`` e.g. ("l_", "r_") gives 14 muscles over 6 joints
    (joint names prefixed likewise, left leg first). Default: one leg, 3 joints."""
    names, rows = [], []
    joints = tuple(f"{s}{j}" for s in sides for j in GH_JOINTS)
    J = len(joints)
    M = 7 * len(sides)
    kind = np.zeros((M, J), dtype=np.int64)
    sign, r0, phimax, phiref, rho = (np.zeros((M, J)) for _ in range(5))
    for si, s in enumerate(sides):
        for k, m in enumerate(GH_MUSCLES):
            i = si * 7 + k
            names.append(f"{s}{m}")
            rows.append(_GH_TABLE[m])
            for jk, j in enumerate(GH_JOINTS):
                g = _GH_GEOMETRY.get((m, j))
                if g is None:
                    continue
                col = si * 3 + jk
                kind[i, col], sign[i, col], r0[i, col] = g[0], g[1], g[2]
                phimax[i, col], phiref[i, col], rho[i, col] = math.radians(g[3]), math.radians(g[4]), g[5]
    t = np.array(rows, dtype=float)
    params = HillParams(tuple(names), t[:, 0].copy(), t[:, 1].copy(), t[:, 2].copy(), t[:, 3].copy())
    return params, Geometry(joints, kind, sign, r0, phimax, phiref, rho)


# --- the VMR form (seed 002, appendix B) -------------------------------------------------------------
# Column indices of VMRParams.packed() (shape (M, 13)).
(V_FMAX, V_LOPT, V_W, V_PEESLACK, V_SEESLACK, V_KPEE, V_UMAX, V_VMAX, V_TACT, V_TDEACT, V_GMAX,
 V_AHILL, V_BETA) = range(13)


@dataclass(frozen=True)
class VMRParams:
    """Seed 002 Table B.1 parameters (three-element Hill model with CE-parallel damping).

    Moment arms are constant (Table B.1: d_hip, d_knee, d_ankle), signed so that τ_j = d_j F and
    l_m = L0 − Σ_j d_j q_j, with q in the natural convention (0 = neutral; hip flexion, knee
    flexion, ankle dorsiflexion positive, as Winter's tables).
    """

    names: tuple[str, ...]
    f_max: np.ndarray  # [N]
    l_opt: np.ndarray  # L_ce,opt [m]
    see_slack: np.ndarray  # [m]
    L0: np.ndarray  # MTU length with all joints at 0 [m]
    d: np.ndarray  # (M, 3) moment arms [m] for (hip, knee, ankle)
    width: float = 0.56  # W, force-length width [L_ce,opt]
    pee_slack: float = 1.0  # [L_ce,opt]
    k_pee: float = 1.0 / 0.56**2  # [F_max / L_ce,opt^2]: PEE force F_max at L_CE = 1 + W (as GH's PE)
    umax: float = 0.04  # SEE strain at F_max
    v_max: float = 10.0  # [L_ce,opt / s]
    t_act: float = 0.01  # [s]
    t_deact: float = 0.04  # [s]
    gmax: float = 1.5  # eccentric force plateau [F_max]
    A: float = 0.25  # Hill's a [F_max]
    beta: float = 0.001  # CE-parallel damping [F_max s / L_ce,opt]
    joints: tuple[str, ...] = ("hip", "knee", "ankle")
    delays: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        return len(self.names)

    def packed(self) -> np.ndarray:
        M = self.n
        cols = [self.f_max, self.l_opt, np.full(M, self.width), np.full(M, self.pee_slack), self.see_slack,
                np.full(M, self.k_pee), np.full(M, self.umax), np.full(M, self.v_max), np.full(M, self.t_act),
                np.full(M, self.t_deact), np.full(M, self.gmax), np.full(M, self.A), np.full(M, self.beta)]
        return np.ascontiguousarray(np.column_stack(cols), dtype=float)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def with_(self, **kw) -> "VMRParams":
        return replace(self, **kw)


VMR_MUSCLES = ("VAS", "SOL", "TA", "RF", "HAM", "GAS")  # seed 002 §3.2: 3 mono- + 3 bi-articular groups
# F_max, l_opt, SEE slack: GH table (reference §2) where the muscle exists there; RF is an estimate
# (between VAS and HAM: 1200 N, 0.08 m, 0.35 m). Moment arms (hip, knee, ankle) [m]: the GH r0 values
# at their maxima with the natural-convention sign (negative: extends the hip / extends the knee /
# plantarflexes); RF's hip arm 0.035 m is an estimate.
_VMR_TABLE = {
    "VAS": (6000.0, 0.08, 0.23, (0.0, -0.06, 0.0)),
    "SOL": (4000.0, 0.04, 0.26, (0.0, 0.0, -0.05)),
    "TA": (800.0, 0.06, 0.24, (0.0, 0.0, 0.04)),
    "RF": (1200.0, 0.08, 0.35, (0.035, -0.05, 0.0)),
    "HAM": (3000.0, 0.10, 0.31, (-0.08, 0.05, 0.0)),
    "GAS": (1500.0, 0.05, 0.40, (0.0, 0.05, -0.05)),
}
VMR_DELAYS = {"VAS": 0.010, "SOL": 0.020, "TA": 0.020, "RF": 0.005, "HAM": 0.005, "GAS": 0.020}


def vmr_leg_muscles(names: Sequence[str] = VMR_MUSCLES) -> VMRParams:
    """The seed-002 leg muscle set (estimate, see module docstring). L0 puts the CE at optimal
    length and the tendon at slack with all joints at 0."""
    rows = [_VMR_TABLE[n] for n in names]
    f_max = np.array([r[0] for r in rows])
    l_opt = np.array([r[1] for r in rows])
    slack = np.array([r[2] for r in rows])
    d = np.array([r[3] for r in rows])
    return VMRParams(tuple(names), f_max, l_opt, slack, l_opt + slack, d,
                     delays=np.array([VMR_DELAYS[n] for n in names]))
