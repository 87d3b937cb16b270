"""Cartesian impedance of one arm, seed 001 eq. (5): τ = Jᵀ(q) K_C (x_des − x) − D_J q̇.

Pure: the wrist position x, its desired position x_des (both in the pelvis base frame, axes of the
seed's Fig. 1 inertial base: x forward, y left, z up), the 3×n wrist-position Jacobian J in the same
frame and the joint velocities come in; joint torques go out. The experiment computes x and J with
MuJoCo (``mj_jacSite``). Seed §III-C figures: k_y = 500 N/m, k_x = k_z = 0 (the wrists move freely
in planes parallel to the sagittal one), joint damping 0.1 N m s/rad on the three controlled joints
(shoulder sagittal, shoulder lateral, elbow; the shoulder yaw is held at a constant position).
"""

from __future__ import annotations

import numpy as np
from numba import njit

STIFFNESS = (0.0, 500.0, 0.0)  # k_x, k_y, k_z [N/m], seed §III-C
DAMPING = 0.1  # [N m s/rad] per joint, seed §III-C
MIN_LEVER = 0.02  # [m] smallest arm lever (singular value of J) through which a wrist force is inferred


class ArmImpedance:
    def __init__(self, stiffness=STIFFNESS, damping=DAMPING, n_joints: int = 3):
        self.K = np.diag(np.asarray(stiffness, dtype=float))
        self.D = np.full(n_joints, float(damping)) if np.ndim(damping) == 0 else np.asarray(damping, dtype=float)

    def torque(self, jac: np.ndarray, x: np.ndarray, x_des: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Eq. (5): joint torques [N m] for a 3×n Jacobian [m/rad], positions [m], velocities [rad/s]."""
        return jac.T @ (self.K @ (np.asarray(x_des) - np.asarray(x))) - self.D * np.asarray(qd)

    def wrist_force(self, jac: np.ndarray, x: np.ndarray, x_des: np.ndarray, qd: np.ndarray,
                    min_lever: float = MIN_LEVER) -> np.ndarray:
        """The Cartesian force [N] the arm exerts at the wrist under eq. (5), the seed's Fig. 4: the spring
        term K_C (x_des − x) itself, plus the joint damping mapped to the wrist, J^{T+} (−D_J q̇).
        Directions in which the arm's lever is below ``min_lever`` [m] (singular values of J, the
        stretched elbow) are left out of the damping part: there the arm's structure, not its torques,
        carries a force, and J^{T+} would turn a small damping torque into kilonewtons."""
        spring = self.K @ (np.asarray(x_des) - np.asarray(x))
        damping = _levered_force(np.ascontiguousarray(jac, dtype=np.float64), -self.D * np.asarray(qd, dtype=np.float64),
                                 float(min_lever))
        return spring + damping


@njit(cache=True)
def _levered_force(jac, tau, min_lever):
    """Σ over the singular directions of J with σ > min_lever of u (vᵀ τ) / σ: the force whose
    Jacobian-transpose image is τ there (J^{T+} τ, truncated). A kernel: it runs every control tick for
    both arms, and numpy's SVD call costs 5× the arithmetic."""
    u, sigma, vt = np.linalg.svd(jac)
    out = np.zeros(u.shape[0])
    for k in range(sigma.size):
        if sigma[k] > min_lever:
            c = 0.0
            for j in range(vt.shape[1]):
                c += vt[k, j] * tau[j]
            c /= sigma[k]
            for i in range(u.shape[0]):
                out[i] += u[i, k] * c
    return out
