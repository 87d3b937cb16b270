"""PID with a filtered derivative and a clamped integrator: the plain baseline for the adaptive laws.

u = kp e + ki ∫e + kd ė_f (+ feedforward), e = reference - measurement; ė_f is the error rate given by
the caller (e.g. encoder velocities) passed through a first-order low-pass. The integrator stops
growing while the output is saturated (conditional integration). Pure: no I/O, no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PIDGains:
    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative_cutoff_hz: float = 50.0
    limit: float = math.inf  # |u| bound


class PID:
    def __init__(self, gains: PIDGains, period: float):
        self.gains, self.period = gains, period
        self._alpha = math.exp(-2.0 * math.pi * gains.derivative_cutoff_hz * period)
        self.integral = 0.0
        self.rate = 0.0

    def reset(self) -> None:
        self.integral = 0.0
        self.rate = 0.0

    def step(self, error: float, error_rate: float, feedforward: float = 0.0) -> float:
        g = self.gains
        self.rate = self._alpha * self.rate + (1.0 - self._alpha) * error_rate
        u = feedforward + g.kp * error + g.ki * self.integral + g.kd * self.rate
        if -g.limit < u < g.limit or (u >= g.limit and error < 0) or (u <= -g.limit and error > 0):
            self.integral += error * self.period
        return min(max(u, -g.limit), g.limit)
