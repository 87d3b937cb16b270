"""Nussbaum-gain adaptive position control of a tendon-sheath (Bowden) transmission (seed 000, eqs. 2–7).

The plant is eq. (1), y = c u + D with c > 0 and D = d + Δn unknown and bounded by an unknown D*.
The law needs neither c nor D:

    e = y - y_r,   z = e + α ∫ e dt                                   (2)
    ū = m z + v(z, t) D̂* - y_r + ė/α,   v = z / (|z| + ε e^(-βt))      (5)
    u = N(ζ) ū,   N(ζ) = ζ² cos ζ                                       (4)
    ζ̇ = δ1 ū z                                                          (6)
    D̂̇* = δ2 z² / (|z| + ε e^(-βt))                                      (7)

Eq. (5) of the extracted text reads "mz + z/(|z|+εe^(-βt)) D̂* - y_r + ė_r/α"; the derivation of eq. (9)
(the -ū term cancels α y_r and ė_r in ż = ė + α e) confirms these signs. The derivation's line
"ζ = δ1 u z" is garbled: eq. (6) with ū is what makes the (cN(ζ)+1) ū z term integrate to
∫(cN+1)dζ/δ in eq. (11), so eq. (6) is used as printed.

ė in eq. (5) is the derivative of the tracking error; on the static plant y depends on u at the same
instant, so ė contains u̇ and is not available as written. :class:`NussbaumAdaptive` therefore takes ė
from its caller, who chooses how to realise it (``edot_mode`` in the experiments: a first-order
filtered derivative of the measured error, the reference part -ẏ_r only, or none).

Pure: no I/O, no MuJoCo. Two uses: the continuous-time pieces (:meth:`virtual_input`, :meth:`rates`)
for an experiment that integrates the loop itself, and :meth:`step` for a sampled controller that
integrates its own states by forward Euler over its period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class NussbaumGains:
    """The design parameters of eqs. (2)–(7); defaults are the seed's §4 values."""

    m: float = 30.0
    epsilon: float = 1.0
    beta: float = 0.01
    delta1: float = 100.0
    delta2: float = 10.0
    alpha: float = 5.0
    zeta0: float = 1.0
    dhat0: float = 0.0

    def __post_init__(self):
        for name in ("m", "epsilon", "beta", "delta1", "delta2", "alpha"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Nussbaum gain {name} must be > 0, got {getattr(self, name)}")


def nussbaum(zeta: float) -> float:
    """N(ζ) = ζ² cos ζ: sup and inf of (1/ζ)∫N are +∞ and -∞, so the sign of the gain is found online."""
    return zeta * zeta * math.cos(zeta)


def nussbaum_derivative(zeta: float) -> float:
    return 2.0 * zeta * math.cos(zeta) - zeta * zeta * math.sin(zeta)


class NussbaumAdaptive:
    """The adaptive law; its states are ∫e (``integral``), ζ (``zeta``) and D̂* (``dhat``)."""

    def __init__(self, gains: NussbaumGains = NussbaumGains()):
        self.gains = gains
        self.integral = 0.0
        self.zeta = gains.zeta0
        self.dhat = gains.dhat0
        # last outputs, for logging
        self.z = 0.0
        self.ubar = 0.0
        self.u = 0.0

    def reset(self) -> None:
        self.integral, self.zeta, self.dhat = 0.0, self.gains.zeta0, self.gains.dhat0
        self.z = self.ubar = self.u = 0.0

    # -- continuous-time pieces ------------------------------------------------------------------
    def smoothing(self, t: float) -> float:
        """ε e^(-βt): the width of the smooth sign function v at time t."""
        return self.gains.epsilon * math.exp(-self.gains.beta * t)

    def virtual_input(self, t: float, z: float, dhat: float, y_ref: float, edot: float) -> float:
        """ū of eq. (5)."""
        g = self.gains
        return g.m * z + z / (abs(z) + self.smoothing(t)) * dhat - y_ref + edot / g.alpha

    def rates(self, t: float, z: float, ubar: float) -> tuple[float, float]:
        """(ζ̇, D̂̇*) of eqs. (6) and (7)."""
        g = self.gains
        return g.delta1 * ubar * z, g.delta2 * z * z / (abs(z) + self.smoothing(t))

    # -- sampled use -----------------------------------------------------------------------------
    def step(self, t: float, error: float, edot: float, y_ref: float, dt: float) -> float:
        """The command u at time t from the measured error, then the states advanced by dt (Euler)."""
        g = self.gains
        z = error + g.alpha * self.integral
        ubar = self.virtual_input(t, z, self.dhat, y_ref, edot)
        u = nussbaum(self.zeta) * ubar
        zeta_dot, dhat_dot = self.rates(t, z, ubar)
        self.integral += error * dt
        self.zeta += zeta_dot * dt
        self.dhat += dhat_dot * dt
        self.z, self.ubar, self.u = z, ubar, u
        return u
