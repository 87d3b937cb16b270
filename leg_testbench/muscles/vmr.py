"""Seed 002 (appendix B–C) virtual-muscle formulation: implicit state equation and the fixed-step,
linear, first-order Rosenbrock solver of eq. (C.2), numba kernels.

State per muscle x = [L_CE, a] (L_CE in units of L_ce,opt), with its derivative ẋ = [L̇_CE, ȧ] kept
as part of the state (the Rosenbrock step needs ẋ_n). All forces are in units of F_max.

Implicit state equation f(x, ẋ, u) = 0 (eq. 3.3/C.1), two rows per muscle:

    f1 = F_SEE(L_m, L_CE) − a F1(L_CE) F2(L̇_CE) − F_PEE(L_CE) − β L̇_CE        (eq. 3.2, no pennation)
    f2 = ȧ − (u − a)(u/T_act + (1 − u)/T_deact)                               (eq. 3.1)

Force laws (appendix B), with reconstructions where the extracted text is garbled:

* (B.1) F1 = exp(−((L_CE − 1)/W)²). The printed form lost the minus sign (without it F1 grows away
  from the optimum); reconstructed.
* (B.2) concentric (L̇ < 0): F2 = (V_max + L̇)/(V_max − L̇/A). Printed "(V_max + L̇)/(V_max − A)",
  whose denominator is a constant; reconstructed as van den Bogert's Hill hyperbola (ref. [26]), which
  gives F2(−V_max) = 0 and F2(0) = 1.
* (B.3) eccentric (L̇ ≥ 0): F2 = (g_max L̇ + c)/(L̇ + c), c = V_max A (g_max − 1)/(A + 1) so that F2
  and its slope are continuous at 0. Printed "(G_max + c)/(L̇ + c)" (not 1 at L̇ = 0); reconstructed.
* (B.4) F_PEE = k_PEE (L_CE − PEE_slack)² for L_CE > PEE_slack, else 0.
* (B.5) F_SEE = k_SEE (L_m − L_CE L_ce,opt − SEE_slack)² when positive, else 0, with
  k_SEE = 1/(u_max SEE_slack)² (F_max at strain u_max, Table B.1).
* F_damp = β L̇_CE (appendix B text).
* (3.1) printed "(u − a)(u/T_act − (1 − u)/T_deact)": with the minus sign a relaxed muscle (u = 0)
  would *gain* activation; reconstructed with "+", van den Bogert's form (ref. [26]).

Rosenbrock step (C.2): (∂f/∂x + (1/h) ∂f/∂ẋ) Δx = ∂f/∂ẋ ẋ_n − f(x_n, ẋ_n, u_n) − ∂f/∂u (u_{n+1} − u_n).
With the sparsity of (C.3) the 2×2 system per muscle is [[A, B], [0, D]] Δx = [E, F]:

    A = ∂f1/∂L + ∂f1/∂L̇ / h,  B = ∂f1/∂a,  D = ∂f2/∂a + ∂f2/∂ȧ / h,
    E = ∂f1/∂L̇ L̇_n − f1 − ∂f1/∂L_m (L_m,n+1 − L_m,n),   F = ∂f2/∂ȧ ȧ_n − f2 − ∂f2/∂u (u_{n+1} − u_n)
    Δa = F / D,  ΔL_CE = (E − B Δa) / A,  ẋ_{n+1} = Δx / h.

Two notes on the reconstruction: the seed prints "ΔL_CE = (E − BΔa)", leaving out the division by A
that back-substitution in [[A, B], [0, D]] needs (A is not 1 here); and the MTU length L_m is an
input exactly like u, so its change over the step enters E the same way as u's enters F (C.2 names
only u). Set ``lm_input_term=False`` on the kernels to drop that term.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .params import (V_AHILL, V_BETA, V_FMAX, V_GMAX, V_KPEE, V_LOPT, V_PEESLACK, V_SEESLACK, V_TACT, V_TDEACT,
                     V_UMAX, V_VMAX, V_W)

# Columns of the VMR state array (M, 4).
S_L, S_A, S_LD, S_AD = range(4)


@njit(cache=True)
def force_length(L, W):
    x = (L - 1.0) / W
    return math.exp(-x * x)


@njit(cache=True)
def force_velocity(Ld, vmax, A, gmax):
    """F2(L̇) [F_max], L̇ in L_ce,opt/s, lengthening positive."""
    if Ld < 0.0:
        return (vmax + Ld) / (vmax - Ld / A)
    c = vmax * A * (gmax - 1.0) / (A + 1.0)
    return (gmax * Ld + c) / (Ld + c)


@njit(cache=True)
def _terms(V, m, L, Ld, a, lm):
    """f1 and its partials ∂/∂L, ∂/∂L̇, ∂/∂a, ∂/∂L_m for muscle m; also F_SEE."""
    W, lopt = V[m, V_W], V[m, V_LOPT]
    vmax, A, gmax, beta = V[m, V_VMAX], V[m, V_AHILL], V[m, V_GMAX], V[m, V_BETA]
    x = (L - 1.0) / W
    F1 = math.exp(-x * x)
    dF1 = -2.0 * x / W * F1
    if Ld < 0.0:
        den = vmax - Ld / A
        F2 = (vmax + Ld) / den
        dF2 = (1.0 + 1.0 / A) * vmax / (den * den)
    else:
        c = vmax * A * (gmax - 1.0) / (A + 1.0)
        F2 = (gmax * Ld + c) / (Ld + c)
        dF2 = (gmax - 1.0) * c / ((Ld + c) * (Ld + c))
    e = L - V[m, V_PEESLACK]
    if e > 0.0:
        Fpee = V[m, V_KPEE] * e * e
        dFpee = 2.0 * V[m, V_KPEE] * e
    else:
        Fpee = 0.0
        dFpee = 0.0
    sslack = V[m, V_SEESLACK]
    ksee = 1.0 / (V[m, V_UMAX] * sslack) ** 2
    s = lm - L * lopt - sslack
    if s > 0.0:
        Fsee = ksee * s * s
        dFsee = 2.0 * ksee * s
    else:
        Fsee = 0.0
        dFsee = 0.0
    f1 = Fsee - a * F1 * F2 - Fpee - beta * Ld
    return f1, -dFsee * lopt - a * dF1 * F2 - dFpee, -a * F1 * dF2 - beta, -F1 * F2, dFsee, Fsee


# Columns of the per-muscle constants that a run computes once (:func:`step_constants`).
K_W_INV, K_LOPT, K_VMAX, K_A_INV, K_GMAX, K_C, K_GM1C, K_KPEE, K_PEESLACK, K_KSEE, K_SEESLACK, K_BETA, \
    K_TACT_INV, K_TDEACT_INV, K_FMAX, K_DF2C = range(16)


@njit(cache=True)
def step_constants(V):
    """Per-muscle constants of a Rosenbrock step, from the figures V (M, ...): reciprocals, the
    eccentric constant c, the SEE stiffness; computed once per run instead of at every step."""
    M = V.shape[0]
    K = np.empty((M, 16))
    for m in range(M):
        A, vmax, gmax = V[m, V_AHILL], V[m, V_VMAX], V[m, V_GMAX]
        c = vmax * A * (gmax - 1.0) / (A + 1.0)
        K[m, K_W_INV] = 1.0 / V[m, V_W]
        K[m, K_LOPT] = V[m, V_LOPT]
        K[m, K_VMAX] = vmax
        K[m, K_A_INV] = 1.0 / A
        K[m, K_GMAX] = gmax
        K[m, K_C] = c
        K[m, K_GM1C] = (gmax - 1.0) * c
        K[m, K_KPEE] = V[m, V_KPEE]
        K[m, K_PEESLACK] = V[m, V_PEESLACK]
        K[m, K_KSEE] = 1.0 / (V[m, V_UMAX] * V[m, V_SEESLACK]) ** 2
        K[m, K_SEESLACK] = V[m, V_SEESLACK]
        K[m, K_BETA] = V[m, V_BETA]
        K[m, K_TACT_INV] = 1.0 / V[m, V_TACT]
        K[m, K_TDEACT_INV] = 1.0 / V[m, V_TDEACT]
        K[m, K_FMAX] = V[m, V_FMAX]
        K[m, K_DF2C] = (1.0 + 1.0 / A) * vmax
    return K


@njit(cache=True)
def rosenbrock_step_k(K, h, state, lm0, lm1, u0, u1, force, lm_input_term=True):
    """:func:`rosenbrock_step` with the constants of :func:`step_constants`: one exp and three
    divisions per muscle-step; the force at x_{n+1} needs only the SEE law."""
    hinv = 1.0 / h
    for m in range(K.shape[0]):
        L, a, Ld, ad = state[m, S_L], state[m, S_A], state[m, S_LD], state[m, S_AD]
        w_inv, lopt = K[m, K_W_INV], K[m, K_LOPT]
        x = (L - 1.0) * w_inv
        F1 = math.exp(-x * x)
        dF1 = -2.0 * x * w_inv * F1
        if Ld < 0.0:
            r = 1.0 / (K[m, K_VMAX] - Ld * K[m, K_A_INV])
            F2 = (K[m, K_VMAX] + Ld) * r
            dF2 = K[m, K_DF2C] * r * r
        else:
            r = 1.0 / (Ld + K[m, K_C])
            F2 = (K[m, K_GMAX] * Ld + K[m, K_C]) * r
            dF2 = K[m, K_GM1C] * r * r
        e = L - K[m, K_PEESLACK]
        if e > 0.0:
            Fpee = K[m, K_KPEE] * e * e
            dFpee = 2.0 * K[m, K_KPEE] * e
        else:
            Fpee = 0.0
            dFpee = 0.0
        ksee, sslack = K[m, K_KSEE], K[m, K_SEESLACK]
        s = lm0[m] - L * lopt - sslack
        if s > 0.0:
            Fsee = ksee * s * s
            dFsee = 2.0 * ksee * s
        else:
            Fsee = 0.0
            dFsee = 0.0
        beta = K[m, K_BETA]
        f1 = Fsee - a * F1 * F2 - Fpee - beta * Ld
        dL = -dFsee * lopt - a * dF1 * F2 - dFpee
        dLd = -a * F1 * dF2 - beta
        da_ = -F1 * F2
        tact_inv, tdeact_inv = K[m, K_TACT_INV], K[m, K_TDEACT_INV]
        u = u0[m]
        k = u * tact_inv + (1.0 - u) * tdeact_inv
        f2 = ad - (u - a) * k
        df2_du = -(k + (u - a) * (tact_inv - tdeact_inv))
        Am = dL + dLd * hinv
        D = k + hinv
        E = dLd * Ld - f1
        if lm_input_term:
            E -= dFsee * (lm1[m] - lm0[m])
        F = ad - f2 - df2_du * (u1[m] - u)
        delta_a = F / D
        delta_L = (E - da_ * delta_a) / Am
        L1 = L + delta_L
        state[m, S_L] = L1
        state[m, S_A] = a + delta_a
        state[m, S_LD] = delta_L * hinv
        state[m, S_AD] = delta_a * hinv
        s1 = lm1[m] - L1 * lopt - sslack
        force[m] = K[m, K_FMAX] * ksee * s1 * s1 if s1 > 0.0 else 0.0


@njit(cache=True)
def rosenbrock_step(V, h, state, lm0, lm1, u0, u1, force, lm_input_term=True):
    """Advance all muscles one step h (eq. C.2). state (M, 4) in place; force[m] = F_SEE [N] at x_{n+1}."""
    rosenbrock_step_k(step_constants(V), h, state, lm0, lm1, u0, u1, force, lm_input_term)


@njit(cache=True)
def muscle_lengths(L0, d, q, lm):
    """l_m = L0 − Σ_j d_j q_j for all muscles (constant moment arms, natural joint convention)."""
    for m in range(L0.shape[0]):
        total = L0[m]
        for j in range(q.shape[0]):
            total -= d[m, j] * q[j]
        lm[m] = total


@njit(cache=True)
def equilibrium(V, state, lm, a):
    """Static state (L̇ = 0, ȧ = 0) at activation a[m] and MTU length lm[m]: F_SEE = a F1 + F_PEE by
    bisection on L_CE in [0.05, 3] L_opt."""
    for m in range(V.shape[0]):
        lo, hi = 0.05, 3.0
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            f1 = _terms(V, m, mid, 0.0, a[m], lm[m])[0]
            if f1 > 0.0:  # tendon pulls harder than the CE holds: the CE is too short
                lo = mid
            else:
                hi = mid
        state[m, S_L] = 0.5 * (lo + hi)
        state[m, S_A] = a[m]
        state[m, S_LD] = 0.0
        state[m, S_AD] = 0.0


# The whole-run kernel's step: the same functions compiled with fastmath (reassociation, FMA), as a
# C-MEX built with -ffast-math would be; over a 30 s walk it departs from the plain step by ~1e-14
# of the peak torque and runs ~10 % faster (seed 002's speed figure is for such a compiled run).
# Everything it calls is its own fastmath copy: numba compiles a callee with its caller's fastmath
# when that caller compiles it first, and the plain path would then run (and cache) that variant, so
# the controllers' results depended on which kernel a machine happened to compile first. The copies
# are not cached themselves: numba's cache key has no compile flags, so a copy of the same function
# would share (and overwrite) the plain one's cache entry; ``simulate``'s own cache holds their code.
def _fast(kernel):
    return njit(cache=False, fastmath=True)(kernel.py_func)


_rosenbrock_step_k_fast = _fast(rosenbrock_step_k)
_step_constants_fast = _fast(step_constants)
_muscle_lengths_fast = _fast(muscle_lengths)
_terms_fast = _fast(_terms)


@njit(cache=True, fastmath=True)
def simulate(V, L0, d, h, q, u, state, forces, torques, lm_input_term=True):
    """Fixed-step run over samples k = 0..n-1 at t = k h: q (n, J) joint angles [rad], u (n, M)
    excitations. Writes forces (n, M) [N] and torques (n, J) [N m]; sample 0 is the initial state."""
    n, M, J = q.shape[0], L0.shape[0], q.shape[1]
    K = _step_constants_fast(V)
    lm0 = np.empty(M)
    lm1 = np.empty(M)
    f = np.empty(M)
    _muscle_lengths_fast(L0, d, q[0], lm0)
    for m in range(M):
        forces[0, m] = V[m, V_FMAX] * _terms_fast(V, m, state[m, S_L], state[m, S_LD], state[m, S_A], lm0[m])[5]
    for k in range(n):
        if k > 0:
            _muscle_lengths_fast(L0, d, q[k], lm1)
            _rosenbrock_step_k_fast(K, h, state, lm0, lm1, u[k - 1], u[k], f, lm_input_term)
            for m in range(M):
                forces[k, m] = f[m]
                lm0[m] = lm1[m]
        for j in range(J):
            acc = 0.0
            for m in range(M):
                acc += d[m, j] * forces[k, m]
            torques[k, j] = acc


class VMRMuscles:
    """State and work arrays of a VMR muscle set for use in a controller (no allocation per step)."""

    def __init__(self, params):
        self.params = params
        self.V = params.packed()
        M = params.n
        self.state = np.zeros((M, 4))
        self.force = np.zeros(M)
        self.lm = np.zeros(M)
        self._lm_prev = np.zeros(M)
        self._u_prev = np.zeros(M)
        self.torque = np.zeros(len(params.joints))
        self.L0 = np.ascontiguousarray(params.L0, dtype=float)
        self.d = np.ascontiguousarray(params.d, dtype=float)

    def reset(self, q: np.ndarray, activation: float = 0.01) -> None:
        muscle_lengths(self.L0, self.d, np.asarray(q, dtype=float), self.lm)
        a = np.full(self.params.n, activation)
        equilibrium(self.V, self.state, self.lm, a)
        self._lm_prev[:] = self.lm
        self._u_prev[:] = activation
        self.force[:] = self.params.f_max * a * 0.0
        self.torque[:] = 0.0

    def step(self, q: np.ndarray, u: np.ndarray, period: float, substeps: int = 1) -> np.ndarray:
        """Advance by ``period`` in ``substeps`` Rosenbrock steps, q and u ramped linearly over it."""
        muscle_lengths(self.L0, self.d, q, self.lm)
        _vmr_period(self.V, period / substeps, substeps, self.state, self._lm_prev, self.lm, self._u_prev, u,
                    self.force, self.d, self.torque)
        self._lm_prev[:] = self.lm
        self._u_prev[:] = u
        return self.torque

    @property
    def activation(self) -> np.ndarray:
        return self.state[:, S_A]

    @property
    def lce_norm(self) -> np.ndarray:
        return self.state[:, S_L]


@njit(cache=True)
def _vmr_period(V, h, nsub, state, lm_a, lm_b, u_a, u_b, force, d, torque):
    M = V.shape[0]
    K = step_constants(V)
    l0 = np.empty(M)
    l1 = np.empty(M)
    v0 = np.empty(M)
    v1 = np.empty(M)
    for i in range(nsub):
        s0, s1 = i / nsub, (i + 1) / nsub
        for m in range(M):
            l0[m] = lm_a[m] + s0 * (lm_b[m] - lm_a[m])
            l1[m] = lm_a[m] + s1 * (lm_b[m] - lm_a[m])
            v0[m] = u_a[m] + s0 * (u_b[m] - u_a[m])
            v1[m] = u_a[m] + s1 * (u_b[m] - u_a[m])
        rosenbrock_step_k(K, h, state, l0, l1, v0, v1, force, True)
    for j in range(torque.shape[0]):
        acc = 0.0
        for m in range(M):
            acc += d[m, j] * force[m]
        torque[j] = acc
