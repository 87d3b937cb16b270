"""Virtual muscle reflex (VMR) control of seed 002: Geyer–Herr reflexes on Rosenbrock virtual muscles.

Pure law (no MuJoCo, no I/O). Seed 002 §4.1 and appendix D; muscles: ``leg_testbench.muscles.vmr``
(implicit state equation, first-order Rosenbrock step, eq. C.2), muscle set ``vmr_leg_muscles``.

Ankle (D.1–D.4), the 8 optimised parameters (S0 and G of SOL, TA, GAS; G_SOLTA; l_off,TA):

    stance: u_SOL = S0_SOL + G_SOL F_SOL(t − t_SOL)
            u_TA  = S0_TA + G_TA [L_CE,TA(t − t_TA) − l_off,TA]⁺ − G_SOLTA F_SOL(t − t_TA)
            u_GAS = S0_GAS + G_GAS F_GAS(t − t_GAS)
    swing:  u_SOL = S0_SOL, u_GAS = S0_GAS, u_TA = S0_TA + G_TA [L_CE,TA(t − t_TA) − l_off,TA]⁺

D.2 as extracted lost the operator between the length term and G_SOLTA F_SOL; the text says "a
negative force feedback from the Soleus", so it is a minus (reconstructed). The [·]⁺ on the length
term follows the Geyer–Herr model the appendix summarises (reference §1.5). Forces are in units of
F_max (the gains are per F_max as in Geyer–Herr), L_CE in units of L_ce,opt. Stance: GRF > 10 N (§4.1).

Knee and hip (D.5–D.11): :func:`knee_hip_stimulation`. The extracted D.8–D.11 are garbled (D.8 gives
the hip flexors the same trunk-lean sign as the extensors, D.9/D.10 add the ipsilateral load where
D.8 subtracts it, and D.11 multiplies the HAM length term by a lean error). The appendix states it
summarises Geyer and Herr [20], so they are reconstructed as the Geyer–Herr laws (reference §3.3):
trunk PD weighted by the ipsilateral load, HFL with the opposite sign, ±ΔS in trailing double
support, swing HFL with the take-off lean and length feedback, swing HAM/GLU force feedback. D.5 is
readable and used as printed (VAS force feedback, knee-angle inhibition, −k_bw |F_contra| DSup).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from leg_testbench.muscles import VMRMuscles, vmr_leg_muscles

ANKLE_MUSCLES = ("SOL", "TA", "GAS")


@dataclass(frozen=True)
class VMRAnkleParams:
    """D.1–D.4's 8 parameters; nominal values: Geyer–Herr's released code (reference §3.4)."""

    S0_SOL: float = 0.01
    G_SOL: float = 1.2
    S0_TA: float = 0.01
    G_TA: float = 1.1
    S0_GAS: float = 0.01
    G_GAS: float = 1.1
    G_SOLTA: float = 0.4
    loff_TA: float = 0.72
    stance_threshold: float = 10.0  # [N], §4.1
    stim_min: float = 0.0
    stim_max: float = 1.0


def ankle_stimulation(p: VMRAnkleParams, stance: bool, f_sol_dSOL: float, f_gas_dGAS: float, f_sol_dTA: float,
                      lce_ta_dTA: float) -> tuple[float, float, float]:
    """(u_SOL, u_TA, u_GAS) from the delayed normalised signals, D.1–D.4, clipped to [stim_min, stim_max]."""
    length = max(lce_ta_dTA - p.loff_TA, 0.0)
    if stance:
        u = (p.S0_SOL + p.G_SOL * f_sol_dSOL, p.S0_TA + p.G_TA * length - p.G_SOLTA * f_sol_dTA,
             p.S0_GAS + p.G_GAS * f_gas_dGAS)
    else:
        u = (p.S0_SOL, p.S0_TA + p.G_TA * length, p.S0_GAS)
    lo, hi = p.stim_min, p.stim_max
    return tuple(min(max(v, lo), hi) for v in u)


class DelayLine:
    """Ring buffer at the control rate: ``push(v)`` then ``read(k)`` gives the value pushed k ticks ago."""

    def __init__(self, max_ticks: int):
        self.buf = np.zeros(max_ticks + 1)
        self.w = -1
        self.filled = False

    def push(self, value: float) -> None:
        if not self.filled:
            self.buf[:] = value
            self.filled = True
        self.w = (self.w + 1) % self.buf.size
        self.buf[self.w] = value

    def read(self, ticks: int) -> float:
        return float(self.buf[(self.w - ticks) % self.buf.size])


class VMRAnkleController:
    """Seed 002's ankle VMR: SOL, TA, GAS Rosenbrock muscles with D.1–D.4 reflexes (default muscles:
    ``vmr_leg_muscles``, referenced at 0°, as the ``indego-vmr-fit`` kernel; see the model card, issue 17).

    Inputs per tick: joint angles q = (hip, knee, ankle) [rad] in the natural convention (flexion,
    dorsiflexion positive) and the leg's vertical GRF [N]. Output: (hip, knee, ankle) torques [N m],
    same convention (ankle plantarflexion torque is negative, as the seed's Fig. 4.3).
    """

    def __init__(self, params: VMRAnkleParams | None = None, period: float = 1e-3, substeps: int = 1,
                 muscles=None, delays: dict | None = None):
        self.params = params or VMRAnkleParams()
        self.period, self.substeps = period, int(substeps)
        mp = muscles or vmr_leg_muscles(ANKLE_MUSCLES)
        self.muscles = VMRMuscles(mp)
        self.i_sol, self.i_ta, self.i_gas = (mp.index(n) for n in ANKLE_MUSCLES)
        d = delays or {n: float(mp.delays[mp.index(n)]) for n in ANKLE_MUSCLES}
        self.ticks = {n: int(round(d[n] / period)) for n in ANKLE_MUSCLES}
        top = max(self.ticks.values())
        self.f_sol, self.f_gas, self.l_ta = DelayLine(top), DelayLine(top), DelayLine(top)
        self.u = np.zeros(mp.n)
        self.stance = False

    def reset(self, q: np.ndarray, activation: float = 0.01) -> None:
        self.muscles.reset(q, activation)
        for line in (self.f_sol, self.f_gas, self.l_ta):
            line.filled = False
        self.u[:] = activation

    def step(self, q: np.ndarray, grf_z: float) -> np.ndarray:
        m, fmax = self.muscles, self.muscles.params.f_max
        self.f_sol.push(m.force[self.i_sol] / fmax[self.i_sol])
        self.f_gas.push(m.force[self.i_gas] / fmax[self.i_gas])
        self.l_ta.push(m.lce_norm[self.i_ta])
        self.stance = grf_z > self.params.stance_threshold
        t = self.ticks
        u_sol, u_ta, u_gas = ankle_stimulation(self.params, self.stance, self.f_sol.read(t["SOL"]),
                                               self.f_gas.read(t["GAS"]), self.f_sol.read(t["TA"]),
                                               self.l_ta.read(t["TA"]))
        self.u[self.i_sol], self.u[self.i_ta], self.u[self.i_gas] = u_sol, u_ta, u_gas
        return m.step(q, self.u, self.period, self.substeps)


@dataclass(frozen=True)
class VMRKneeHipParams:
    """D.5–D.11 parameters (nominal: Geyer–Herr code values, reference §3.4)."""

    S0_VAS: float = 0.08
    G_VAS: float = 1.2
    k_phi: float = 2.0
    phi_k_off: float = math.radians(10.0)  # knee flexion [rad] below which (towards straight) VAS is inhibited
    k_bw: float = 1.0  # per body weight of |F_contra|
    S0_BAL: float = 0.05
    k_p: float = 1.0 / math.radians(30.0)
    k_d: float = 0.2
    theta_ref: float = math.radians(6.0)
    delta_S: float = 0.25
    S0_HFL: float = 0.01
    S0_GLU: float = 0.01
    S0_HAM: float = 0.01
    G_HFL: float = 0.5
    loff_HFL: float = 0.65
    G_HAMHFL: float = 4.0
    loff_HAM: float = 0.85
    G_HAM: float = 0.65
    G_GLU: float = 0.5
    k_lean: float = 2.0 / 100.0 * 180.0 / math.pi


def knee_hip_stimulation(p: VMRKneeHipParams, stance: bool, dsup: float, *, f_vas: float, knee_flexion: float,
                         knee_flexion_rate: float, load_ipsi: float, load_contra: float, theta: float,
                         theta_rate: float, theta_to: float, f_ham: float, f_glu: float, lce_hfl: float,
                         lce_ham: float) -> dict[str, float]:
    """u for VAS, HAM, GLU, HFL (D.5–D.11 reconstructed, see module docstring); all signals already
    delayed; forces per F_max, loads per body weight, knee angle as flexion (natural convention)."""
    clip = lambda v: min(max(v, 0.0), 1.0)
    if stance:
        # D.5: inhibition while the knee is within φ_k,off of straight and extending (flexion decreasing)
        over = max(p.phi_k_off - knee_flexion, 0.0) if knee_flexion_rate < 0.0 else 0.0
        u_vas = p.S0_VAS + p.G_VAS * f_vas - p.k_phi * over - p.k_bw * abs(load_contra) * dsup
        pd = p.k_p * (theta - p.theta_ref) + p.k_d * theta_rate
        ext = clip((p.S0_BAL + max(pd, 0.0)) * p.k_bw * abs(load_ipsi))
        u_ham = ext  # D.10
        u_glu = 0.7 * (ext - p.delta_S * dsup)  # D.9
        u_hfl = clip((p.S0_BAL + max(-pd, 0.0)) * p.k_bw * abs(load_ipsi)) + p.delta_S * dsup  # D.8
    else:
        u_vas = p.S0_VAS
        u_ham = p.S0_HAM + p.G_HAM * f_ham  # D.6
        u_glu = p.S0_GLU + p.G_GLU * f_glu  # D.7
        u_hfl = (p.S0_HFL + p.k_lean * theta_to + p.G_HFL * max(lce_hfl - p.loff_HFL, 0.0)
                 - p.G_HAMHFL * max(lce_ham - p.loff_HAM, 0.0))  # D.11
    return {k: clip(v) for k, v in (("VAS", u_vas), ("HAM", u_ham), ("GLU", u_glu), ("HFL", u_hfl))}


# --- Geyer–Herr referencing of the VMR muscles ---------------------------------------------------------
# GH2010's MTU geometry (reference §1.6, §2): l_MTU = l_opt + l_slack + Σ_j Δl_j, Δl_j = ρ r0 [sin(φ_ref − φ_max)
# − sin(φ − φ_max)] (ankle, knee; sign by muscle) or ρ r0 (φ_ref − φ) (hip), so the CE sits at its optimum and
# the tendon at slack at φ = φ_ref; lever arms r0 cos(φ − φ_max) at ankle and knee, constant at the hip.
# GH inner angles from the natural convention (flexion and dorsiflexion > 0): φ_hip = 180° − hip flexion,
# φ_knee = 180° − knee flexion, φ_ankle = 90° − dorsiflexion (reference §1.6: larger in plantarflexion).
# A torque that increases φ is a natural-convention torque of the opposite sign at every joint.
GH_ANGLE_OFFSET = np.array([math.pi, math.pi, 0.5 * math.pi])  # (hip, knee, ankle): φ = offset − q


def gh_angles(q: np.ndarray) -> np.ndarray:
    """GH inner angles (hip, knee, ankle) [rad] from natural-convention q (hip, knee, ankle)."""
    return GH_ANGLE_OFFSET - np.asarray(q, dtype=float)


def gh_referenced_muscles(names) -> tuple:
    """(VMRParams, packed geometry) for GH2010 muscles ``names`` (of SOL, TA, GAS, VAS, HAM, GLU, HFL),
    joints in the VMR order (hip, knee, ankle): F_max, l_opt, SEE slack and delays from GH's table
    (reference §2; the same figures as ``vmr_leg_muscles`` where it has the muscle), the seed's VMR
    constants (Table B.1 form), and GH's φ_ref, φ_max, r0, ρ. ``L0`` is the MTU length at φ_ref
    (l_opt + slack); ``d`` holds the natural-convention lever arms at q = 0 (information: the
    :class:`ReferencedVMRMuscles` recompute them at every step)."""
    from leg_testbench.muscles.gh import mtu_geometry
    from leg_testbench.muscles.params import GH_DELAYS, gh_leg_muscles

    hill, geo = gh_leg_muscles()
    rows = [hill.index(n) for n in names]
    cols = [geo.joints.index(j) for j in ("hip", "knee", "ankle")]
    G = np.ascontiguousarray(geo.packed()[rows][:, cols, :])
    P = np.ascontiguousarray(hill.packed()[rows])
    l_opt, slack = P[:, 2].copy(), P[:, 3].copy()
    lm, arms = np.zeros(len(rows)), np.zeros((len(rows), 3))
    mtu_geometry(G, P, gh_angles(np.zeros(3)), lm, arms)
    base = vmr_leg_muscles(("SOL",))
    params = base.with_(names=tuple(names), f_max=P[:, 0].copy(), l_opt=l_opt, see_slack=slack, L0=l_opt + slack,
                        d=-arms, delays=np.array([GH_DELAYS[n] for n in names]))
    return params, G


def gh_reference_angles(names) -> np.ndarray:
    """(M, 3) GH φ_ref of ``names`` as natural-convention angles (hip, knee, ankle) [rad]; 0 where a
    muscle does not cross the joint."""
    from leg_testbench.muscles.params import G_KIND, G_PHIREF, NONE

    _, G = gh_referenced_muscles(names)
    q = GH_ANGLE_OFFSET[None, :] - G[..., G_PHIREF]
    return np.where(G[..., G_KIND] == NONE, 0.0, q)


def seed_arm_referenced_muscles(names) -> "VMRParams":
    """The seed's constant lever arms (Table B.1 form, the ``vmr_leg_muscles`` figures) with the MTU length
    referenced as in Geyer–Herr: l_MTU = l_opt + slack at GH's φ_ref (so L0 = l_opt + slack + Σ_j d_j q_ref,j,
    with l_m = L0 − Σ_j d_j q_j). For SOL, TA, GAS (the ankle set of the seed's Biodex protocol)."""
    base = vmr_leg_muscles(names)
    q_ref = gh_reference_angles(names)
    return base.with_(L0=base.l_opt + base.see_slack + np.sum(base.d * q_ref, axis=1))


class ReferencedVMRMuscles(VMRMuscles):
    """The seed's VMR muscles (Rosenbrock, eq. C.2) on GH2010's MTU geometry (:func:`gh_referenced_muscles`):
    MTU length and lever arms from the joint angles, optimum length at φ_ref. Same interface as
    ``VMRMuscles`` (q natural convention (hip, knee, ankle) [rad], torques natural sense [N m])."""

    def __init__(self, params, geometry: np.ndarray):
        super().__init__(params)
        self.G = np.ascontiguousarray(geometry, dtype=float)
        self._P = np.ascontiguousarray(np.column_stack([params.f_max, np.zeros(params.n), params.l_opt,
                                                        params.see_slack]), dtype=float)
        self._arms = np.zeros((params.n, 3))
        self.arms = np.zeros((params.n, 3))  # natural-convention lever arms at the last q [m]

    def geometry(self, q: np.ndarray) -> None:
        """MTU lengths (self.lm) and natural lever arms (self.arms) at q."""
        from leg_testbench.muscles.gh import mtu_geometry

        mtu_geometry(self.G, self._P, GH_ANGLE_OFFSET - np.asarray(q, dtype=float), self.lm, self._arms)
        np.negative(self._arms, out=self.arms)

    def reset(self, q: np.ndarray, activation: float = 0.01) -> None:
        from leg_testbench.muscles.vmr import equilibrium

        self.geometry(q)
        a = np.full(self.params.n, activation)
        equilibrium(self.V, self.state, self.lm, a)
        self._lm_prev[:] = self.lm
        self._u_prev[:] = activation
        self.force[:] = 0.0
        self.torque[:] = 0.0

    def step(self, q: np.ndarray, u: np.ndarray, period: float, substeps: int = 1) -> np.ndarray:
        from leg_testbench.muscles.vmr import _vmr_period

        self.geometry(q)
        _vmr_period(self.V, period / substeps, substeps, self.state, self._lm_prev, self.lm, self._u_prev, u,
                    self.force, self.arms, self.torque)
        self._lm_prev[:] = self.lm
        self._u_prev[:] = u
        return self.torque


def static_moments(muscles: VMRMuscles, q: np.ndarray, activation: float = 0.01) -> np.ndarray:
    """Joint moments (hip, knee, ankle) [N m, natural sense] of a muscle set held still at q with every
    muscle at ``activation`` (static equilibrium, L̇_CE = 0: F_SEE = a F1 + F_PEE). At 1 % activation
    this is the set's passive moment (what Riener & Edrich 1999 measured on relaxed subjects, with
    the ligaments and capsule besides). Resets ``muscles``."""
    from leg_testbench.muscles.reference import vmr_terms

    q = np.asarray(q, dtype=float)
    muscles.reset(q, activation)
    st = muscles.state
    a = np.full(muscles.params.n, activation)
    force = muscles.params.f_max * vmr_terms(muscles.V, st[:, 0], np.zeros_like(a), a, muscles.lm)["Fsee"]
    arms = muscles.arms if isinstance(muscles, ReferencedVMRMuscles) else muscles.d
    return force @ arms
