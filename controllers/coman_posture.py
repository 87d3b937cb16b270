"""Joint-space posture law for COMAN: PD torque references for the SEA joints, position references
for the stiff joints. Pure: arrays in, arrays out (no MuJoCo, no I/O)."""

from __future__ import annotations

import numpy as np


class JointPD:
    """τ_ref = kp (q_d − q) − kd q̇ [N m], element-wise; optional torque bound ±limit."""

    def __init__(self, kp, kd, limit: float = np.inf):
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.limit = float(limit)

    def torque(self, q_des: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        tau = self.kp * (np.asarray(q_des) - q) - self.kd * qd
        return np.clip(tau, -self.limit, self.limit)
