"""Dynamic scaling: a scaled muscle on a scaled model gives the same dimensionless behaviour."""

from __future__ import annotations

import math

import numpy as np

from leg_testbench.muscles import (GHMuscles, VMRMuscles, gh_leg_muscles, scale_factors, scale_hill, scale_vmr,
                                   vmr_leg_muscles)


def _gh_run(p, g, period, n, substeps=16):
    # 16 substeps: well inside explicit Euler's stable range, so round-off is not amplified (at 4
    # substeps the hip muscles chatter and the two runs agree only to ~1e-7)
    m = GHMuscles(p, g)
    base = np.radians([90.0, 170.0, 170.0])
    m.reset(base)
    out = np.zeros((n, 3))
    for k in range(n):
        s = k / n  # dimensionless time: the same motion and stimulation on both time axes
        angles = base + np.radians([15, -30, -25]) * math.sin(2 * math.pi * 2 * s)
        stim = 0.5 + 0.45 * np.sin(2 * math.pi * 3 * s + np.arange(p.n))
        out[k] = m.step(angles, stim, period, substeps)
    return out


def test_gh_scaled_muscles_give_scaled_torques():
    # GH2010 human (leg ~1 m, 80 kg) to a COMAN-sized robot (leg ~0.45 m, 31 kg)
    s = scale_factors(0.45, 31.0, 1.0, 80.0)
    p, g = gh_leg_muscles()
    ps, gs = scale_hill(p, g, s)
    n = 600
    human = _gh_run(p, g, 1e-3, n)
    robot = _gh_run(ps, gs, 1e-3 * s.time, n)
    assert np.max(np.abs(human)) > 50.0  # the muscles did work
    np.testing.assert_allclose(robot / s.torque, human, rtol=1e-9, atol=1e-9 * np.max(np.abs(human)))
    # ... and not trivially: the unscaled set on the scaled time axis differs
    other = _gh_run(p, g, 1e-3 * s.time, n)
    assert np.max(np.abs(other - human)) > 0.05 * np.max(np.abs(human))


def test_vmr_scaled_muscles_give_scaled_torques():
    s = scale_factors(0.45, 31.0, 1.0, 80.0)
    p = vmr_leg_muscles()
    ps = scale_vmr(p, s)
    n = 400

    def run(params, period):
        m = VMRMuscles(params)
        m.reset(np.zeros(3))
        out = np.zeros((n, 3))
        for k in range(n):
            x = k / n
            q = np.array([0.4, 0.6, 0.2]) * math.sin(2 * math.pi * 2 * x)
            u = 0.5 + 0.45 * np.sin(2 * math.pi * 3 * x + np.arange(params.n))
            out[k] = m.step(q, u, period, 2)
        return out

    human, robot = run(p, 1e-3), run(ps, 1e-3 * s.time)
    assert np.max(np.abs(human)) > 50.0
    np.testing.assert_allclose(robot / s.torque, human, rtol=1e-8, atol=1e-9 * np.max(np.abs(human)))
