"""Computed-torque control (seed 003, eq. 2–3): τ = M(q)[q̈_d + k_p q̃ + k_v q̃̇] + C(q̇, q) + G(q).

With a perfect model the closed loop is q̃̈ + k_v q̃̇ + k_p q̃ = 0; k_p = ω², k_v = 2ω gives critical
damping (ω = 13 rad/s: k_p = 169, k_v = 26, Table III). The dynamics model is the controller's
own (any object with ``mass_matrix``, ``coriolis``, ``gravity``), so it may differ from the plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def critically_damped_gains(omega: float) -> tuple[float, float]:
    """(k_p, k_v) = (ω², 2ω) for error decay rate ω [rad/s]."""
    return omega * omega, 2.0 * omega


@dataclass
class ComputedTorque:
    model: object
    kp: np.ndarray = field(default_factory=lambda: np.array([169.0, 169.0]))
    kv: np.ndarray = field(default_factory=lambda: np.array([26.0, 26.0]))

    def __post_init__(self):
        self.kp = np.asarray(self.kp, dtype=float)
        self.kv = np.asarray(self.kv, dtype=float)
        n = self.kp.size
        self._M = np.empty((n, n))
        self._MA = np.empty((n, n))
        self._C = np.empty(n)
        self._G = np.empty(n)
        self.tau_m = np.zeros(n)  # M(q)[q̈_d + k_p q̃ + k_v q̃̇], used by friction compensation

    def torque(self, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray,
               qdd_ref: np.ndarray) -> np.ndarray:
        """Joint torques for the measured state (q, q̇) and reference (q_d, q̇_d, q̈_d)."""
        accel = qdd_ref + self.kp * (q_ref - q) + self.kv * (qd_ref - qd)
        self.model.mass_matrix(q, self._M)
        # M q̈ as products summed in order, not np.dot: BLAS picks a kernel per CPU (fused
        # multiply-adds or not), and the friction-compensated squat amplifies that last bit to 1e-6
        np.multiply(self._M, accel, out=self._MA)
        np.sum(self._MA, axis=1, out=self.tau_m)
        return self.tau_m + self.model.coriolis(q, qd, self._C) + self.model.gravity(q, self._G)
