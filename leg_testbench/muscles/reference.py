"""Plain-numpy reference implementations of the muscle kernels (same equations, vectorised over
muscles with ``np.where``), used to check the numba kernels and readable as the specification."""

from __future__ import annotations

import numpy as np

from .params import (C_C, C_EREF, C_K, C_N, C_TAU, C_W, COSINE, CONSTANT, G_KIND, G_PHIMAX, G_PHIREF, G_R0,
                     G_RHO, G_SIGN, P_FMAX, P_LOPT, P_LSLACK, P_VMAX, V_AHILL, V_BETA, V_FMAX, V_GMAX, V_KPEE,
                     V_LOPT, V_PEESLACK, V_SEESLACK, V_TACT, V_TDEACT, V_UMAX, V_VMAX, V_W)


def gh_elements(P, C, lce, lmtu):
    w, c, eref = C[C_W], C[C_C], C[C_EREF]
    lslack, lopt = P[:, P_LSLACK], P[:, P_LOPT]
    eps = (lmtu - lce - lslack) / lslack
    fse = np.where(eps > 0, (eps / eref) ** 2, 0.0)
    lt = lce / lopt
    fl = np.exp(np.log(c) * np.abs((lt - 1) / w) ** 3)
    fpe = np.where(lt > 1, ((lt - 1) / w) ** 2, 0.0)
    fbe = np.where(lt < 1 - w, ((lt - (1 - w)) / (0.5 * w)) ** 2, 0.0)
    return fse, fl, fpe, fbe


def gh_fv_inverse(fv, N, K):
    x = (fv - N) / (N - 1)
    return np.where(fv <= 1, (fv - 1) / (1 + K * fv),
                    np.where(fv <= N, (1 + x) / (1 - 7.56 * K * x), 1 + 0.01 * (fv - N)))


def gh_substeps(P, C, lmtu, stim, lce, act, dt, nsub):
    """Returns (lce, act, force) after nsub substeps (inputs not modified)."""
    N, K, tau = C[C_N], C[C_K], C[C_TAU]
    lce, act = np.array(lce, dtype=float), np.array(act, dtype=float)
    for _ in range(nsub):
        fse, fl, fpe, fbe = gh_elements(P, C, lce, lmtu)
        v = gh_fv_inverse((fse + fbe) / np.maximum(act * fl + fpe, 1e-9), N, K)
        lce = lce + dt * P[:, P_VMAX] * P[:, P_LOPT] * v
        act = stim + (act - stim) * np.exp(-dt / tau)
    fse = gh_elements(P, C, lce, lmtu)[0]
    return lce, act, P[:, P_FMAX] * fse


def mtu_geometry(G, P, angles):
    kind, s, r0 = G[..., G_KIND], G[..., G_SIGN], G[..., G_R0]
    pmax, pref, rho = G[..., G_PHIMAX], G[..., G_PHIREF], G[..., G_RHO]
    phi = np.asarray(angles)[None, :]
    cos_dl = s * rho * r0 * (np.sin(pref - pmax) - np.sin(phi - pmax))
    const_dl = s * rho * r0 * (pref - phi)
    dl = np.where(kind == COSINE, cos_dl, np.where(kind == CONSTANT, const_dl, 0.0))
    arms = np.where(kind == COSINE, s * r0 * np.cos(phi - pmax), np.where(kind == CONSTANT, s * r0, 0.0))
    return P[:, P_LOPT] + P[:, P_LSLACK] + dl.sum(axis=1), arms


# --- VMR (seed 002) ----------------------------------------------------------------------------------
def vmr_terms(V, L, Ld, a, lm):
    """Normalised force terms and partial derivatives, see ``muscles.vmr``; returns a dict."""
    W, pslack, sslack, kpee = V[:, V_W], V[:, V_PEESLACK], V[:, V_SEESLACK], V[:, V_KPEE]
    umax, vmax, gmax, A, beta, lopt = V[:, V_UMAX], V[:, V_VMAX], V[:, V_GMAX], V[:, V_AHILL], V[:, V_BETA], V[:, V_LOPT]
    x = (L - 1) / W
    F1 = np.exp(-x * x)
    dF1 = -2 * x / W * F1
    c = vmax * A * (gmax - 1) / (A + 1)
    conc = Ld < 0
    F2 = np.where(conc, (vmax + Ld) / (vmax - Ld / A), (gmax * Ld + c) / (Ld + c))
    dF2 = np.where(conc, (1 + 1 / A) * vmax / (vmax - Ld / A) ** 2, (gmax - 1) * c / (Ld + c) ** 2)
    e = L - pslack
    Fpee = np.where(e > 0, kpee * e * e, 0.0)
    dFpee = np.where(e > 0, 2 * kpee * e, 0.0)
    ksee = 1 / (umax * sslack) ** 2
    s = lm - L * lopt - sslack
    Fsee = np.where(s > 0, ksee * s * s, 0.0)
    dFsee_ds = np.where(s > 0, 2 * ksee * s, 0.0)
    f1 = Fsee - a * F1 * F2 - Fpee - beta * Ld
    return dict(f1=f1, Fsee=Fsee, dL=-dFsee_ds * lopt - a * dF1 * F2 - dFpee, dLd=-a * F1 * dF2 - beta,
                da=-F1 * F2, dlm=dFsee_ds)


def vmr_rosenbrock_step(V, h, state, lm0, lm1, u0, u1):
    """One step of eq. (C.2); state (M, 4) = [L_CE/L_opt, a, L̇_CE, ȧ]; returns a new array."""
    L, a, Ld, ad = state.T
    t = vmr_terms(V, L, Ld, a, lm0)
    tact, tdeact = V[:, V_TACT], V[:, V_TDEACT]
    k = u0 / tact + (1 - u0) / tdeact
    f2 = ad - (u0 - a) * k
    df2_du = -(k + (u0 - a) * (1 / tact - 1 / tdeact))
    Amat = t["dL"] + t["dLd"] / h
    B = t["da"]
    D = k + 1.0 / h
    E = t["dLd"] * Ld - t["f1"] - t["dlm"] * (lm1 - lm0)
    F = ad - f2 - df2_du * (u1 - u0)
    da = F / D
    dL = (E - B * da) / Amat
    return np.column_stack([L + dL, a + da, dL / h, da / h])
