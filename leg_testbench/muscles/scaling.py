"""Dynamic scaling of muscle parameters to a robot's size and mass (seed 001 §III-B, its ref. [21]).

Two bodies are dynamically similar when lengths scale by λ_L, masses by λ_M and gravity by λ_g; then
time scales by λ_T = sqrt(λ_L/λ_g), velocities by sqrt(λ_L λ_g), forces by λ_M λ_g (m g) and joint
torques by λ_M λ_g λ_L. Applied to a Hill MTU: F_max × λ_M λ_g; l_opt, l_slack, lever arms,
MTU lengths × λ_L; v_max (in l_opt/s) × 1/λ_T; time constants and neural delays × λ_T; the
dimensionless shape constants (w, c, N, K, ε_ref, angles, ρ) are unchanged. A scaled muscle driven by
the same joint-angle and stimulation histories on the scaled time axis gives F/(λ_M λ_g) and
τ/(λ_M λ_g λ_L) identical to the original (tests/test_muscles_scaling.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .params import Geometry, HillParams, VMRParams


@dataclass(frozen=True)
class ScaleFactors:
    length: float
    mass: float
    gravity: float = 1.0

    @property
    def time(self) -> float:
        return math.sqrt(self.length / self.gravity)

    @property
    def force(self) -> float:
        return self.mass * self.gravity

    @property
    def torque(self) -> float:
        return self.force * self.length

    @property
    def velocity(self) -> float:
        return self.length / self.time


def scale_factors(robot_length: float, robot_mass: float, human_length: float, human_mass: float,
                  gravity_ratio: float = 1.0) -> ScaleFactors:
    """Factors from a human (e.g. leg length 1.0 m, 80 kg for GH2010) to a robot."""
    return ScaleFactors(robot_length / human_length, robot_mass / human_mass, gravity_ratio)


def scale_hill(params: HillParams, geometry: Geometry, s: ScaleFactors) -> tuple[HillParams, Geometry]:
    p = replace(params, f_max=params.f_max * s.force, l_opt=params.l_opt * s.length,
                l_slack=params.l_slack * s.length, v_max=params.v_max / s.time, tau=params.tau * s.time)
    g = replace(geometry, r0=geometry.r0 * s.length)
    return p, g


def scale_vmr(params: VMRParams, s: ScaleFactors) -> VMRParams:
    return replace(params, f_max=params.f_max * s.force, l_opt=params.l_opt * s.length,
                   see_slack=params.see_slack * s.length, L0=params.L0 * s.length, d=params.d * s.length,
                   v_max=params.v_max / s.time, t_act=params.t_act * s.time, t_deact=params.t_deact * s.time,
                   beta=params.beta * s.time, delays=np.asarray(params.delays) * s.time)


def scale_delays(delays, s: ScaleFactors):
    return {k: v * s.time for k, v in delays.items()} if isinstance(delays, dict) else np.asarray(delays) * s.time
