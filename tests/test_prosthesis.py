"""Hydraulic knee damper device: separate flexion/extension settings, energy dissipation."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.prosthesis import HydraulicKneeDamper

# A prosthetic shank (1.33 kg, Hale 1990, COM 0.25 m below the knee) swinging from a fixed knee.
SHANK = """
<mujoco>
  <option timestep="0.0005" integrator="implicitfast"/>
  <worldbody>
    <body name="shank" pos="0 0 1">
      <joint name="knee" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 -0.25" mass="1.33" diaginertia="0.01 0.01 0.001"/>
    </body>
  </worldbody>
  <actuator><motor name="knee_damper" joint="knee" gear="1" ctrllimited="false"/></actuator>
</mujoco>
"""


def swing(flexion, extension, seconds=3.0):
    model = mujoco.MjModel.from_xml_string(SHANK)
    data = mujoco.MjData(model)
    damper = HydraulicKneeDamper("knee", "knee_damper", flexion, extension)
    data.qpos[0] = 0.6  # released from 0.6 rad
    mujoco.mj_forward(model, data)
    damper.reset(model, data)
    energy0 = _energy(model, data)
    peaks = []
    previous = data.qvel[0]
    for _ in range(int(seconds / model.opt.timestep)):
        damper.control(model, data)  # what the runner's control callback does every step
        mujoco.mj_step(model, data)
        damper.post_step(model, data)
        if previous > 0 >= data.qvel[0]:  # turning point on the flexion side
            peaks.append(data.qpos[0])
        previous = data.qvel[0]
    return np.array(peaks), energy0 - _energy(model, data), damper.dissipated


def _energy(model, data):
    mujoco.mj_energyPos(model, data)
    mujoco.mj_energyVel(model, data)
    return float(data.energy.sum())


def test_higher_flexion_setting_loses_amplitude_faster():
    low, _, _ = swing(0.05, 0.05)
    high, _, _ = swing(0.5, 0.05)
    n = min(len(low), len(high), 3)
    assert n >= 2
    assert np.all(high[:n] < low[:n])
    assert high[n - 1] < 0.8 * low[n - 1]


def test_damper_energy_equals_mechanical_energy_lost():
    _, lost, dissipated = swing(0.3, 0.1)
    assert lost > 0.5  # most of the 1.33 kg x 9.81 x 0.25 x (1 - cos 0.6) = 0.57 J
    assert dissipated == pytest.approx(lost, rel=0.02)


def test_settings_apply_by_direction():
    damper = HydraulicKneeDamper("knee", "knee_damper", 2.0, 0.5)
    assert damper.torque(1.0) == pytest.approx(-2.0)  # flexing: flexion setting resists
    assert damper.torque(-1.0) == pytest.approx(0.5)  # extending: extension setting
    quadratic = HydraulicKneeDamper("knee", "knee_damper", 2.0, 0.5, exponent=2)
    assert quadratic.torque(3.0) == pytest.approx(-18.0)
    assert math.isclose(quadratic.torque(-2.0), 2.0)
