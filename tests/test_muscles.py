"""Muscle kernels (leg_testbench.muscles) against the laws they implement.

The numba kernels are compiled on first use (cache=True: a fresh checkout compiles once, ~10 s)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from leg_testbench.muscles import GHMuscles, VMRMuscles, gh_leg_muscles, vmr_leg_muscles
from leg_testbench.muscles import gh, reference, vmr
from leg_testbench.muscles.params import P_LOPT, P_LSLACK


@pytest.fixture(scope="module")
def gh_set():
    return gh_leg_muscles(("l_", "r_"))


# --- Geyer–Herr form -----------------------------------------------------------------------------------
def test_gh_isometric_force_at_optimal_length_is_fmax(gh_set):
    p, g = gh_set
    P, C = p.packed(), p.constants()
    lmtu = P[:, P_LOPT] + P[:, P_LSLACK] * (1 + p.eps_ref)  # tendon at reference strain when l_CE = l_opt
    lce = P[:, P_LOPT] * 1.03  # start off the optimum: the muscle must settle there
    act = np.ones(p.n)
    force = np.zeros(p.n)
    gh.gh_substeps(P, C, lmtu, np.ones(p.n), lce, act, 2.5e-4, 8000, force)
    np.testing.assert_allclose(force, p.f_max, rtol=1e-6)
    np.testing.assert_allclose(lce, P[:, P_LOPT], rtol=1e-6)


def test_gh_zero_force_below_tendon_slack(gh_set):
    p, _ = gh_set
    P, C = p.packed(), p.constants()
    lce = P[:, P_LOPT].copy()
    lmtu = lce + P[:, P_LSLACK] * 0.999
    force = np.full(p.n, np.nan)
    gh.gh_substeps(P, C, lmtu, np.ones(p.n), lce.copy(), np.ones(p.n), 2.5e-4, 0, force)  # force of this state
    assert np.all(force == 0.0)
    lmtu_taut = lce + P[:, P_LSLACK] * 1.001
    gh.gh_substeps(P, C, lmtu_taut, np.ones(p.n), lce.copy(), np.ones(p.n), 2.5e-4, 0, force)
    np.testing.assert_allclose(force, p.f_max * (0.001 / p.eps_ref) ** 2, rtol=1e-9)


def test_gh_force_velocity_ends_and_plateau():
    N, K = 1.5, 5.0
    assert gh.force_velocity(-1.0, N, K) == pytest.approx(0.0, abs=1e-15)  # zero at -v_max
    assert gh.force_velocity(0.0, N, K) == pytest.approx(1.0)
    assert gh.force_velocity(1.0, N, K) == pytest.approx(N)  # eccentric enhancement at +v_max
    plateau = N + (N - 1) / (7.56 * K)  # limit v -> inf
    assert gh.force_velocity(1e9, N, K) == pytest.approx(plateau, rel=1e-6)
    for v in np.linspace(-1, 1, 41):  # the inverse used by the kernel
        assert gh.fv_inverse(gh.force_velocity(v, N, K), N, K) == pytest.approx(v, abs=1e-12)


def test_gh_activation_is_the_analytic_first_order_response(gh_set):
    p, _ = gh_set
    P, C = p.packed(), p.constants()
    act = np.full(p.n, 0.01)
    lce = P[:, P_LOPT].copy()
    lmtu = lce + P[:, P_LSLACK]
    force = np.zeros(p.n)
    dt, S = 2.5e-4, 0.8
    for k in range(1, 41):
        gh.gh_substeps(P, C, lmtu, np.full(p.n, S), lce, act, dt, 1, force)
        expected = S + (0.01 - S) * math.exp(-k * dt / p.tau)
        np.testing.assert_allclose(act, expected, rtol=0, atol=1e-12)


def test_gh_numba_matches_numpy_reference(gh_set):
    p, g = gh_set
    P, C, G = p.packed(), p.constants(), g.packed()
    rng = np.random.default_rng(1)
    angles = np.radians([85, 165, 170, 95, 150, 140]) + rng.normal(0, 0.1, 6)
    lmtu_ref, arms_ref = reference.mtu_geometry(G, P, angles)
    lmtu, arms = np.zeros(p.n), np.zeros((p.n, 6))
    gh.mtu_geometry(G, P, angles, lmtu, arms)
    np.testing.assert_allclose(lmtu, lmtu_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(arms, arms_ref, rtol=0, atol=1e-12)
    lce = lmtu - P[:, P_LSLACK] * (1 + rng.uniform(0, 0.05, p.n))
    act = rng.uniform(0.01, 1, p.n)
    stim = rng.uniform(0.01, 1, p.n)
    ref = reference.gh_substeps(P, C, lmtu, stim, lce, act, 2.5e-4, 200)
    force = np.zeros(p.n)
    gh.gh_substeps(P, C, lmtu, stim, lce, act, 2.5e-4, 200, force)
    np.testing.assert_allclose(lce, ref[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(act, ref[1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(force, ref[2], rtol=1e-9, atol=1e-9)


def test_gh_mtu_length_at_reference_and_lever_arm_is_its_slope(gh_set):
    """l_MTU = l_opt + l_slack with every joint at φ_ref, and dl_MTU/dφ = −ρ·(signed lever arm)."""
    p, g = gh_set
    P, G = p.packed(), g.packed()
    m = p.index("l_SOL")
    angles = np.radians([80.0, 175, 175, 90, 175, 175])
    lmtu, arms = np.zeros(p.n), np.zeros((p.n, 6))
    gh.mtu_geometry(G, P, angles, lmtu, arms)
    assert lmtu[m] == pytest.approx(P[m, P_LOPT] + P[m, P_LSLACK], abs=1e-15)
    eps = 1e-6
    for j in range(6):
        up, dn = angles.copy(), angles.copy()
        up[j] += eps
        dn[j] -= eps
        lu, ld = np.zeros(p.n), np.zeros(p.n)
        gh.mtu_geometry(G, P, up, lu, np.zeros((p.n, 6)))
        gh.mtu_geometry(G, P, dn, ld, np.zeros((p.n, 6)))
        np.testing.assert_allclose((lu - ld) / (2 * eps), -g.rho[:, j] * arms[:, j], atol=1e-8)


def test_gh_torque_directions_per_group():
    """Each muscle alone at nominal angles: plantarflexors/extensors raise their joint angle (τ > 0)."""
    p, g = gh_leg_muscles()
    expected = {"SOL": {"ankle": +1}, "TA": {"ankle": -1}, "GAS": {"ankle": +1, "knee": -1}, "VAS": {"knee": +1},
                "HAM": {"knee": -1, "hip": +1}, "GLU": {"hip": +1}, "HFL": {"hip": -1}}
    angles = np.radians([90.0, 170.0, 170.0])
    for name, signs in expected.items():
        m = GHMuscles(p, g)
        m.reset(angles)
        stim = np.full(p.n, 0.0)
        stim[p.index(name)] = 1.0
        m.act[:] = 0.0
        for _ in range(100):
            torque = m.step(angles, stim, 1e-3, 4)
        for j, joint in enumerate(g.joints):
            s = signs.get(joint, 0)
            if s == 0:
                assert torque[j] == 0.0, (name, joint)
            else:
                assert s * torque[j] > 10.0, (name, joint, torque[j])


# --- VMR form ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def vmr_set():
    return vmr_leg_muscles()


def test_vmr_isometric_force_at_optimal_length_is_fmax(vmr_set):
    V = vmr_set.packed()
    lm = vmr_set.l_opt + vmr_set.see_slack * (1 + vmr_set.umax)
    state = np.zeros((vmr_set.n, 4))
    vmr.equilibrium(V, state, lm, np.ones(vmr_set.n))
    np.testing.assert_allclose(state[:, 0], 1.0, atol=1e-12)
    force = np.zeros(vmr_set.n)
    u = np.ones(vmr_set.n)
    vmr.rosenbrock_step(V, 1e-4, state, lm, lm, u, u, force)
    np.testing.assert_allclose(force, vmr_set.f_max, rtol=1e-9)


def test_vmr_zero_force_below_tendon_slack(vmr_set):
    V = vmr_set.packed()
    state = np.zeros((vmr_set.n, 4))
    state[:, 0], state[:, 1] = 1.0, 1.0
    lm = vmr_set.l_opt + vmr_set.see_slack * 0.999
    t = reference.vmr_terms(V, state[:, 0], state[:, 2], state[:, 1], lm)
    assert np.all(t["Fsee"] == 0.0)


def test_vmr_force_velocity_ends_plateau_and_smoothness(vmr_set):
    vmax, A, gmax = vmr_set.v_max, vmr_set.A, vmr_set.gmax
    assert vmr.force_velocity(-vmax, vmax, A, gmax) == pytest.approx(0.0, abs=1e-15)
    assert vmr.force_velocity(0.0, vmax, A, gmax) == pytest.approx(1.0)
    assert vmr.force_velocity(1e9, vmax, A, gmax) == pytest.approx(gmax, rel=1e-6)
    e = 1e-7
    slope_c = (vmr.force_velocity(0.0, vmax, A, gmax) - vmr.force_velocity(-e, vmax, A, gmax)) / e
    slope_e = (vmr.force_velocity(e, vmax, A, gmax) - vmr.force_velocity(0.0, vmax, A, gmax)) / e
    assert slope_e == pytest.approx(slope_c, rel=1e-5)  # continuity parameter c makes the slope continuous


def test_vmr_activation_is_the_first_order_response(vmr_set):
    V = vmr_set.packed()
    n, h, u = 500, 8e-5, 0.7
    lm = vmr_set.L0.copy()
    state = np.zeros((vmr_set.n, 4))
    vmr.equilibrium(V, state, lm, np.full(vmr_set.n, 0.01))
    uu = np.full(vmr_set.n, u)
    force = np.zeros(vmr_set.n)
    k = u / vmr_set.t_act + (1 - u) / vmr_set.t_deact
    err = 0.0
    for i in range(1, n + 1):
        vmr.rosenbrock_step(V, h, state, lm, lm, uu, uu, force)
        err = max(err, abs(state[0, 1] - (u + (0.01 - u) * math.exp(-k * i * h))))
    assert err < 2e-3  # backward-Euler-like first order: k h = 0.0045


def test_vmr_numba_matches_numpy_reference(vmr_set):
    V = vmr_set.packed()
    rng = np.random.default_rng(3)
    state = np.column_stack([rng.uniform(0.7, 1.2, 6), rng.uniform(0.01, 1, 6), rng.normal(0, 2, 6),
                             rng.normal(0, 5, 6)])
    lm0 = vmr_set.L0 + rng.normal(0, 0.01, 6)
    lm1 = lm0 + rng.normal(0, 1e-4, 6)
    u0, u1 = rng.uniform(0, 1, 6), rng.uniform(0, 1, 6)
    ref = reference.vmr_rosenbrock_step(V, 5e-4, state, lm0, lm1, u0, u1)
    s = state.copy()
    vmr.rosenbrock_step(V, 5e-4, s, lm0, lm1, u0, u1, np.zeros(6))
    np.testing.assert_allclose(s, ref, rtol=1e-12, atol=1e-9)


def _radau_forces(params, idx, t_end, q_fun, u_fun):
    """High-accuracy reference: L̇ solved from f1 = 0 (bracketing root), then solve_ivp Radau."""
    V = params.packed()
    d, L0 = params.d[idx], params.L0[idx]

    def lm(t, i):
        return L0[i] - d[i] @ q_fun(t)

    def ldot(i, L, a, t):
        m = idx[i]
        lmi = lm(t, i)
        g = lambda v: vmr._terms(V, m, L, v, a, lmi)[0]
        return brentq(g, -3 * params.v_max, 50 * params.v_max, xtol=1e-13, rtol=1e-13)

    def rhs(t, y):
        out = np.empty_like(y)
        u = u_fun(t)[idx]
        k = u / params.t_act + (1 - u) / params.t_deact
        for i in range(len(idx)):
            L, a = y[2 * i], y[2 * i + 1]
            out[2 * i] = ldot(i, L, a, t)
            out[2 * i + 1] = (u[i] - a) * k[i]
        return out

    state = np.zeros((params.n, 4))
    lm_init = params.L0 - params.d @ q_fun(0.0)
    vmr.equilibrium(V, state, lm_init, u_fun(0.0))
    y0 = np.ravel([[state[m, 0], state[m, 1]] for m in idx])
    t_eval = np.linspace(0, t_end, 501)
    sol = solve_ivp(rhs, (0, t_end), y0, method="Radau", t_eval=t_eval, rtol=1e-9, atol=1e-11)
    assert sol.success
    F = np.empty((len(t_eval), len(idx)))
    for i, m in enumerate(idx):
        lms = np.array([lm(t, i) for t in t_eval])
        F[:, i] = params.f_max[m] * reference.vmr_terms(V[m:m + 1].repeat(len(t_eval), 0), sol.y[2 * i],
                                                        np.zeros(len(t_eval)), sol.y[2 * i + 1], lms)["Fsee"]
    return t_eval, F, state


def test_vmr_rosenbrock_agrees_with_radau_within_half_percent_of_peak(vmr_set):
    """Walking-like ankle/knee motion and 1 Hz excitations, anterior/posterior out of phase (§3.2)."""
    params = vmr_set
    idx = [params.index("SOL"), params.index("GAS"), params.index("TA")]
    q_fun = lambda t: np.array([0.0, 0.5 * (1 - math.cos(2 * math.pi * t)), 0.2 * math.sin(2 * math.pi * t)])
    phase = np.array([0.0 if n in ("TA", "RF", "VAS") else math.pi for n in params.names])
    u_fun = lambda t: 0.5 + 0.45 * np.sin(2 * math.pi * t + phase)
    t_end, h = 1.0, 8e-5
    t_eval, F_ref, state0 = _radau_forces(params, idx, t_end, q_fun, u_fun)
    n = int(round(t_end / h)) + 1
    tk = np.arange(n) * h
    q = np.array([q_fun(t) for t in tk])
    u = np.array([u_fun(t) for t in tk])
    forces, torques = np.zeros((n, params.n)), np.zeros((n, 3))
    vmr.simulate(params.packed(), params.L0, params.d, h, q, u, state0, forces, torques)
    for i, m in enumerate(idx):
        F = np.interp(t_eval, tk, forces[:, m])
        err = np.max(np.abs(F - F_ref[:, i])) / np.max(np.abs(F_ref[:, i]))
        assert err < 0.005, (params.names[m], err)


def test_vmr_torque_directions_per_group(vmr_set):
    """Seed 002 Fig. 3.5 logic at q = 0: each muscle alone, natural convention (flexion/dorsiflexion > 0)."""
    expected = {"VAS": (0, -1, 0), "SOL": (0, 0, -1), "TA": (0, 0, +1), "RF": (+1, -1, 0), "HAM": (-1, +1, 0),
                "GAS": (0, +1, -1)}
    for name, signs in expected.items():
        m = VMRMuscles(vmr_set)
        m.reset(np.zeros(3), activation=0.0)
        u = np.zeros(vmr_set.n)
        u[vmr_set.index(name)] = 1.0
        for _ in range(200):
            torque = m.step(np.zeros(3), u, 1e-3)
        for j in range(3):
            if signs[j] == 0:
                assert abs(torque[j]) < 1.0, (name, j, torque)
            else:
                assert signs[j] * torque[j] > 10.0, (name, j, torque)
