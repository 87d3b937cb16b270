"""Fuzzy-membership friction compensation (seed 003 §IV-C, Fig. 4, after Rinderknecht & Strah).

Two compensation torques are blended by a membership of the joint speed |q̇|:
- low speed: Coulomb only, its direction taken from the intended torque τ_m of the computed-torque
  law (so friction is compensated *before* the joint moves) and smoothed by a ramp of width
  ``ramp_torque`` around τ_m = 0 to avoid switching on sensor noise;
- high speed: the full characteristic of eq. (4) at the measured speed, τ_C sign(q̇) + a_V q̇.
The membership of "high speed" rises linearly from 0 at ``speed_low`` to 1 at ``speed_high``.
Stiction is not compensated. The gains are set below the plant's true friction (``ratio`` < 1)
to avoid over-compensation, as the seed does; ramp and membership breakpoints are heuristic there
and are estimates here (see models/int2bot/README.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FuzzyFrictionCompensation:
    coulomb: np.ndarray  # compensated Coulomb torque per joint [N m]
    viscous: np.ndarray  # compensated viscous coefficient per joint [N m s/rad]
    ramp_torque: np.ndarray  # width of the τ_m ramp for the low-speed branch [N m]
    speed_low: np.ndarray  # below: low-speed branch only [rad/s]
    speed_high: np.ndarray  # above: high-speed branch only [rad/s]

    def __post_init__(self):
        for name in ("coulomb", "viscous", "ramp_torque", "speed_low", "speed_high"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=float))
        if np.any(self.speed_high <= self.speed_low):
            raise ValueError("speed_high must be above speed_low")
        if np.any(self.ramp_torque <= 0):
            raise ValueError("ramp_torque must be > 0")
        self.membership_high = np.zeros_like(self.coulomb)

    def torque(self, qd: np.ndarray, tau_m: np.ndarray) -> np.ndarray:
        low = self.coulomb * np.clip(tau_m / self.ramp_torque, -1.0, 1.0)
        high = self.coulomb * np.sign(qd) + self.viscous * qd
        mu = np.clip((np.abs(qd) - self.speed_low) / (self.speed_high - self.speed_low), 0.0, 1.0)
        self.membership_high = mu
        return (1.0 - mu) * low + mu * high
