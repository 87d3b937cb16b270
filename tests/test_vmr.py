"""Seed 002 VMR controller (controllers.vmr)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from leg_testbench.controllers import vmr


def test_ankle_laws_as_printed():
    p = vmr.VMRAnkleParams()
    sol, ta, gas = vmr.ankle_stimulation(p, True, 0.5, 0.3, 0.4, 0.82)
    assert sol == pytest.approx(0.01 + 1.2 * 0.5)
    assert ta == 0.0  # 0.01 + 1.1·0.10 − 0.4·0.4 < 0: clipped
    assert gas == pytest.approx(0.01 + 1.1 * 0.3)
    sol, ta, gas = vmr.ankle_stimulation(p, False, 0.5, 0.3, 0.4, 0.82)
    assert (sol, gas) == (0.01, 0.01)
    assert ta == pytest.approx(0.01 + 1.1 * 0.10)  # no SOL inhibition in swing


def test_stance_threshold_is_10_newton_and_sol_reflex_reacts_one_delay_later():
    c = vmr.VMRAnkleController(period=1e-3)
    q = np.array([0.0, 0.1, 0.05])
    c.reset(q)
    u_sol, stance, f_sol = [], [], []
    fmax = c.muscles.params.f_max[c.i_sol]
    for k in range(80):
        f_sol.append(c.muscles.force[c.i_sol] / fmax)  # what the tick pushes into the delay line
        c.step(q, 9.9 if k < 20 else 10.1)
        stance.append(c.stance)
        u_sol.append(c.u[c.i_sol])
    assert not stance[19] and stance[20]
    assert u_sol[19] == 0.01
    for k in (20, 40, 79):  # stance: force feedback on F_SOL exactly 20 ticks (20 ms) back
        assert u_sol[k] == pytest.approx(0.01 + 1.2 * f_sol[k - 20], rel=1e-12)
    assert f_sol[40] != pytest.approx(f_sol[20], rel=1e-3)  # the force did change, so the lag is tested


def test_delay_line_reads_exactly_k_ticks_back():
    line = vmr.DelayLine(20)
    for k in range(50):
        line.push(float(k))
    assert line.read(0) == 49 and line.read(20) == 29


def test_ankle_controller_plantarflexes_in_stance():
    c = vmr.VMRAnkleController(period=1e-3)
    q = np.array([0.0, 0.1, 0.1])  # dorsiflexed ankle stretches SOL/GAS
    c.reset(q)
    for _ in range(400):
        tq = c.step(q, 700.0)
    assert tq[2] < -20.0  # plantarflexion torque (natural convention: negative)


def test_knee_hip_reconstruction_signs():
    p = vmr.VMRKneeHipParams()
    common = dict(f_vas=0.3, knee_flexion=0.5, knee_flexion_rate=0.0, load_ipsi=1.0, load_contra=0.0,
                  theta_to=0.0, f_ham=0.2, f_glu=0.2, lce_hfl=0.65, lce_ham=0.85)
    fwd = vmr.knee_hip_stimulation(p, True, 0.0, theta=math.radians(16), theta_rate=0.0, **common)
    back = vmr.knee_hip_stimulation(p, True, 0.0, theta=math.radians(-4), theta_rate=0.0, **common)
    assert fwd["HAM"] > back["HAM"] and fwd["GLU"] > back["GLU"] and fwd["HFL"] < back["HFL"]
    ds = vmr.knee_hip_stimulation(p, True, 1.0, theta=math.radians(6), theta_rate=0.0, **common)
    single = vmr.knee_hip_stimulation(p, True, 0.0, theta=math.radians(6), theta_rate=0.0, **common)
    assert ds["HFL"] - single["HFL"] == pytest.approx(0.25)
    straight = dict(common, knee_flexion=0.05, knee_flexion_rate=-1.0)
    inh = vmr.knee_hip_stimulation(p, True, 0.0, theta=0.1, theta_rate=0.0, **straight)
    assert inh["VAS"] == pytest.approx(0.08 + 1.2 * 0.3 - 2.0 * (math.radians(10) - 0.05))
