"""The hip robot's Mauch S-N-S knee (leg_testbench.prosthesis.HydraulicKneeDamper, stance control):
stance resistance to flexion, release by a loaded hyperextension moment, re-engagement at extension."""

import mujoco
import numpy as np
import pytest

from leg_testbench.prosthesis import HydraulicKneeDamper

# A prosthetic shank (1.33 kg, Hale 1990) on a knee with its extension stop at 0, gravity off; a
# second motor applies a test moment; a force sensor on the shank stands for the load cell.
KNEE = """
<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.0001" integrator="implicitfast" gravity="0 0 0"/>
  <worldbody>
    <body name="shank" pos="0 0 1">
      <joint name="knee" type="hinge" axis="0 1 0" range="0 2.1" solreflimit="0.005 1"/>
      <inertial pos="0 0 -0.25" mass="1.33" diaginertia="0.01 0.01 0.001"/>
      <site name="cell"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="knee_damper" joint="knee" gear="1" ctrllimited="false"/>
    <motor name="test_moment" joint="knee" gear="1" ctrllimited="false"/>
  </actuator>
  <sensor><force name="cell" site="cell"/></sensor>
</mujoco>
"""
STANCE_C, RELEASE = 26.2, 20.0


def run(moment, seconds, q0=0.0, load_sensor=None, damper=None):
    model = mujoco.MjModel.from_xml_string(KNEE)
    data = mujoco.MjData(model)
    damper = damper or HydraulicKneeDamper("knee", "knee_damper", 1.5, 0.75, stance_flexion_damping=STANCE_C,
                                           stance_release_moment=RELEASE, load_sensor=load_sensor,
                                           stance_release_load=100.0)
    data.qpos[0] = q0
    mujoco.mj_forward(model, data)
    damper.reset(model, data)
    q, stance = [], []
    for k in range(int(seconds / model.opt.timestep)):
        data.ctrl[1] = moment(k * model.opt.timestep) if callable(moment) else moment
        damper.control(model, data)
        mujoco.mj_step(model, data)
        q.append(data.qpos[0])
        stance.append(damper.stance)
    return np.array(q), np.array(stance), damper, data


def test_stance_mode_yields_at_moment_over_resistance():
    # an extended knee starts in stance mode; under a flexion moment M it yields at q̇ = M / c_stance
    # once the shank's inertia has come up to speed (time constant I/c ~ 4 ms)
    q, stance, damper, data = run(10.0, 0.2)
    assert stance.all()
    assert data.qvel[0] == pytest.approx(10.0 / STANCE_C, rel=0.01)
    # swing control only: the same moment flexes it through the swing setting (I/c ~ 60 ms)
    swing_only = HydraulicKneeDamper("knee", "knee_damper", 1.5, 0.75)
    _, stance2, _, data2 = run(10.0, 0.3, damper=swing_only)
    assert not stance2.any()
    assert data2.qvel[0] == pytest.approx(10.0 / 1.5, rel=0.02)


def test_hyperextension_moment_releases_stance_only_above_the_setting():
    # the stop carries the applied hyperextension moment (static equilibrium); below the release
    # setting the knee stays in stance, above it the valve switches to swing
    _, below, damper, _ = run(-0.8 * RELEASE, 0.1)
    assert below.all() and damper.stop_moment == pytest.approx(0.8 * RELEASE, rel=0.01)
    _, above, damper, _ = run(-1.2 * RELEASE, 0.1)
    assert not above[-1]


def test_unloaded_stop_impact_does_not_release():
    # with the load gate the same hyperextension moment on an unloaded shank (the terminal-swing
    # impact on the stop) keeps stance mode: the load cell reads no compression
    _, stance, damper, _ = run(-3 * RELEASE, 0.1, load_sensor="cell")
    assert damper.stop_moment > RELEASE and stance.all()


def test_stance_re_engages_when_the_swing_returns_to_extension():
    # released, the knee swings to 0.4 rad under a flexion moment, then an extension moment brings
    # it back to the stop: stance mode again (terminal swing), and not before the stop
    def moment(t):
        return -1.2 * RELEASE if t < 0.05 else (5.0 if t < 0.25 else -3.0)

    q, stance, _, _ = run(moment, 0.8)
    released = np.flatnonzero(~stance)
    assert released.size and q[released].max() > 0.2  # swung in swing mode
    back = np.flatnonzero(stance[released[0]:])[0] + released[0]
    assert q[back] <= 0.02 + 1e-6 and q[:back].max() > 0.2
