"""Sliding-mode control of a DC drive stage (seed 004 eq. 3.1-3.9, boundary layer of §3.4).

Plant model (eq. 3.6-3.7): J ÿ + b ẏ = k u + τ_d, u the amplifier voltage. With e = r - y and the
sliding function s = ė + λe (3.2), imposing ṡ = -η sgn(s) (3.3) gives the control (3.9)

    u = (J/k) [ r̈ + λṙ + (b/J - λ) ẏ + η sgn(s) ]

(The printed eq. 3.8 has "- λṙ"; substituting ÿ from 3.7 into 3.5 gives "+ λṙ", as 3.9 has.)
§3.4 replaces sgn(s) by sat(s/Φ): linear inside the boundary layer |s| < Φ, to attenuate
chattering. The amplifier input is saturated at ±u_max (±10 V). Table VI gives the gains; Tables
IV-V the stage models this law carries (its own model, not the plant's).

Units are the seed's: the linear stage's output y is the ballscrew (motor) angle [rad], so
k = k1 l/(2πη) [N m/V] (Table IV: 375 N/V x 0.0024 m/rad) and J is the stage inertia
[kg m²]; the rotary stage's y is the stage angle [rad], J = J0 + n² Jm, k = k2, b from Table V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class StageModel:
    """J ÿ + b ẏ = k u (eq. 3.7 without the disturbance)."""

    J: float  # inertia [kg m²]
    k: float  # voltage to torque [N m/V]
    b: float = 0.0  # viscous damping [N m s/rad]


@dataclass(frozen=True)
class SlidingModeGains:
    eta: float  # switching gain η [rad/s²]
    lam: float  # λ [1/s]
    phi: float  # boundary-layer width Φ [rad/s]; 0 = pure signum


# Tables IV and V: the linear stage in ballscrew radians (k = k1 l/(2πη) = 375 x 0.0024), the
# rotary stage with J = J0 + n² Jm = 0.3352 + 80² x 1.82e-4.
LINEAR_STAGE = StageModel(J=0.0015, k=375.0 * 0.0024, b=0.0)
ROTARY_STAGE = StageModel(J=0.3352 + 80.0**2 * 1.82e-4, k=15.0, b=9.75)
# Table VI.
LINEAR_GAINS = SlidingModeGains(eta=10000.0, lam=9010.0, phi=166.0)
ROTARY_GAINS = SlidingModeGains(eta=50.0, lam=10.0, phi=0.5)


def sat(x: float) -> float:
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def sgn(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


class SlidingMode:
    """SISO sliding-mode law for one stage; ``command`` is cheap (Python floats only)."""

    def __init__(self, model: StageModel, gains: SlidingModeGains, u_max: float = 10.0):
        if not (model.J > 0 and model.k != 0 and gains.lam > 0 and gains.eta >= 0 and gains.phi >= 0 and u_max > 0):
            raise ValueError("sliding mode needs J > 0, k != 0, λ > 0, η >= 0, Φ >= 0, u_max > 0")
        self.model, self.gains, self.u_max = model, gains, float(u_max)
        self._j_over_k = model.J / model.k
        self._b_over_j = model.b / model.J
        self._inv_phi = 1.0 / gains.phi if gains.phi > 0 else math.inf
        self.s = 0.0
        self.e = 0.0
        self.u_unsat = 0.0

    def command(self, y: float, yd: float, r: float, rd: float, rdd: float) -> float:
        """Amplifier voltage for output y, ẏ and reference r, ṙ, r̈ (eq. 3.9), saturated at ±u_max."""
        lam, eta = self.gains.lam, self.gains.eta
        e = r - y
        s = (rd - yd) + lam * e
        switch = sgn(s) if self._inv_phi == math.inf else sat(s * self._inv_phi)
        u = self._j_over_k * (rdd + lam * rd + (self._b_over_j - lam) * yd + eta * switch)
        self.e, self.s, self.u_unsat = e, s, u
        return self.u_max if u > self.u_max else (-self.u_max if u < -self.u_max else u)
