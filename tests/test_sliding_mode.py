"""Sliding-mode law (seed eq. 3.9, §3.4 boundary layer) on the seed's stage models (Tables IV-VI)."""

import math

import numpy as np
import pytest

from leg_testbench.controllers.sliding_mode import (LINEAR_GAINS, LINEAR_STAGE, ROTARY_GAINS, ROTARY_STAGE, SlidingMode,
                                      SlidingModeGains)


def simulate(model, gains, amplitude, frequency, *, duration=3.0, period=1e-4, substeps=4, disturbance=0.0):
    """J ÿ + b ẏ = k u + τ_d, u held for one control period (semi-implicit Euler substeps)."""
    law = SlidingMode(model, gains)
    w = 2 * math.pi * frequency
    y = yd = 0.0
    n = int(duration / period)
    errors, commands = np.empty(n), np.empty(n)
    h = period / substeps
    for i in range(n):
        t = i * period
        r, rd, rdd = amplitude * math.sin(w * t), amplitude * w * math.cos(w * t), -amplitude * w * w * math.sin(w * t)
        u = law.command(y, yd, r, rd, rdd)
        for _ in range(substeps):
            ydd = (model.k * u + disturbance - model.b * yd) / model.J
            yd += h * ydd
            y += h * yd
        errors[i], commands[i] = r - y, u
    return errors, commands


# Amplitudes of the hip robot's motion: ±25 mm of carriage (ballscrew rad) and ±0.4 rad of thigh.
STAGES = [("linear", LINEAR_STAGE, LINEAR_GAINS, 25e-3 * 2 * math.pi / 0.0127, 0.8),
          ("rotary", ROTARY_STAGE, ROTARY_GAINS, 0.4, 0.8)]


@pytest.mark.parametrize("name, model, gains, amplitude, frequency", STAGES)
def test_converges_below_one_percent_of_amplitude(name, model, gains, amplitude, frequency):
    # with a constant load worth 0.2 V (rotary: 3 N m, about the prosthesis' gravity torque)
    errors, _ = simulate(model, gains, amplitude, frequency, disturbance=0.2 * model.k)
    tail = np.abs(errors[len(errors) // 2:])
    assert tail.max() < 0.01 * amplitude


@pytest.mark.parametrize("name, model, gains, amplitude, frequency", STAGES)
def test_boundary_layer_reduces_chattering(name, model, gains, amplitude, frequency):
    _, smooth = simulate(model, gains, amplitude, frequency, duration=1.5)
    _, signum = simulate(model, SlidingModeGains(gains.eta, gains.lam, 0.0), amplitude, frequency, duration=1.5)

    def sign_changes(u):
        u = u[len(u) // 3:]
        return int(np.count_nonzero(np.diff(np.sign(u)) != 0))

    assert sign_changes(smooth) * 20 < sign_changes(signum)


def test_law_matches_eq_3_9_and_saturates():
    law = SlidingMode(ROTARY_STAGE, ROTARY_GAINS)
    y, yd, r, rd, rdd = 0.1, 0.2, 0.12, 0.5, 1.0
    s = (rd - yd) + 10.0 * (r - y)
    expected = ROTARY_STAGE.J / ROTARY_STAGE.k * (rdd + 10 * rd + (ROTARY_STAGE.b / ROTARY_STAGE.J - 10) * yd
                                                 + 50 * max(-1, min(1, s / 0.5)))
    assert law.command(y, yd, r, rd, rdd) == pytest.approx(expected)
    # Table VI's linear η asks J η / k = 16.7 V outside the boundary layer: the amplifier's ±10 V
    assert SlidingMode(LINEAR_STAGE, LINEAR_GAINS).command(0.0, 0.0, 10.0, 0.0, 0.0) == 10.0
