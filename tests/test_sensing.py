"""Sensor models: quantisation, seeded noise, delay, encoder velocity."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.sensing import ActuatorTorqueSensor, Encoder, ForceSensor, Noise, SensorSuite

XML = """
<mujoco>
  <worldbody>
    <body name="link">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.02" mass="1"/>
      <site name="s"/>
    </body>
  </worldbody>
  <actuator><motor name="m" joint="hinge"/></actuator>
  <sensor><actuatorfrc name="f" actuator="m"/></sensor>
</mujoco>
"""


@pytest.fixture
def model_data():
    m = mujoco.MjModel.from_xml_string(XML)
    return m, mujoco.MjData(m)


def test_encoder_quantises_to_counts(model_data):
    m, d = model_data
    suite = SensorSuite(m, [Encoder("angle", "hinge", 40_000)], period=0.001)
    out = np.zeros(1)
    quantum = 2 * math.pi / 40_000
    for angle in (0.0, 0.123456, -1.0, 2.5):
        d.qpos[0] = angle
        suite.reset(d)
        suite.read(d, out)
        counts = out[0] / quantum
        assert counts == pytest.approx(round(counts), abs=1e-9)
        assert abs(out[0] - angle) <= quantum / 2 + 1e-15


def test_encoder_velocity_converges_to_true_speed(model_data):
    m, d = model_data
    period, speed = 0.001, 1.3
    suite = SensorSuite(m, [Encoder("angle", "hinge", 108_000, velocity="speed", velocity_cutoff_hz=50)], period)
    out = np.zeros(2)
    suite.reset(d)
    for k in range(1, 400):  # 0.4 s: many filter time constants (1 / (2π 50 Hz) = 3.2 ms)
        d.qpos[0] = speed * k * period
        suite.read(d, out)
    quantum_speed = 2 * math.pi / 108_000 / period
    assert out[1] == pytest.approx(speed, abs=quantum_speed)


def test_noise_is_seeded_and_has_its_amplitude(model_data):
    m, d = model_data
    mujoco.mj_forward(m, d)
    specs = [ActuatorTorqueSensor("tau", "m", noise=Noise(0.4, "uniform")),
             ForceSensor("f", "f", noise=Noise(0.1, "gaussian"))]

    def sample(seed):
        suite = SensorSuite(m, specs, 0.001, seed=seed)
        suite.reset(d)
        out = np.zeros((20_000, 2))
        for row in out:
            suite.read(d, row)
        return out

    a, b, c = sample(1), sample(1), sample(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.max(np.abs(a[:, 0])) <= 0.4
    assert np.std(a[:, 0]) == pytest.approx(0.4 / math.sqrt(3), rel=0.03)  # uniform on ±a
    assert np.std(a[:, 1]) == pytest.approx(0.1, rel=0.03)


def test_delay_in_ticks(model_data):
    m, d = model_data
    suite = SensorSuite(m, [Encoder("angle", "hinge", 10**9, delay=0.005)], period=0.001)
    out = np.zeros(1)
    suite.reset(d)
    readings = []
    for k in range(1, 20):
        d.qpos[0] = 0.01 * k
        suite.read(d, out)
        readings.append(out[0])
    # The reading at tick k is the angle of tick k - 5 (the initial pose before that).
    assert readings[10] == pytest.approx(0.01 * (11 - 5), abs=1e-8)
    assert readings[2] == pytest.approx(0.0, abs=1e-8)
