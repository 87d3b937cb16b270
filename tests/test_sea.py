"""SEA torque loops (leg_testbench.sea) on the COMAN rig: a step of the torque reference with the link
blocked rises as the linear loop predicts from the gains and the spring/rotor figures; the torque
sensors carry the seed's uniform noise of ±0.4 N m."""

import math

import numpy as np
import pytest

from leg_testbench.registry import get_rig
from leg_testbench.experiments.coman.rig import SEA_JOINTS, STIFF_JOINTS, sea_device, sea_figures
from leg_testbench.rig import Rig
from leg_testbench.sea import SEAFigures, blocked_output_step, rise_time
from leg_testbench.sensing import SensorSuite
from leg_testbench.sim import Runner

STEP_T, STEP = 0.05, 10.0  # [s], [N m]


class StepReference:
    period = 0.001

    def reset(self, io):
        pass

    def step(self, t, y):
        cmd = {f"{j}_torque_ref": (STEP if t >= STEP_T - 1e-9 else 0.0) for j in SEA_JOINTS}
        cmd.update({f"{j}_position": 0.0 for j in STIFF_JOINTS})
        return cmd

    def signals(self):
        return {}


def _run(duration, **over):
    rig = Rig(get_rig("coman"), {"mount": "hanging", **over})
    # block the links: an immense link-side inertia (the blocked-output test of an SEA)
    for j in SEA_JOINTS:
        rig.model.dof_armature[rig.dof_adr(j)] = 1e7
    sensors = SensorSuite(rig.model, rig.sensor_specs, 0.001, seed=3)
    runner = Runner(rig, StepReference(), sensors=sensors, devices=rig.devices)
    return rig, runner.run(duration)


def test_blocked_output_model_matches_its_transfer_function():
    from scipy import signal

    fig = SEAFigures(stiffness=250.0, rotor_inertia=0.08, rotor_damping=2.0, spring_damping=0.3, kp=3.0, ki=40.0, kd=9.0)
    t = np.linspace(0.0, 0.2, 401)
    k = fig.stiffness
    _, y = signal.step(([k * fig.kp, k * fig.ki], fig.characteristic()), T=t)
    assert blocked_output_step(fig, t) == pytest.approx(y, abs=1e-9)
    assert fig.is_stable()
    assert not SEAFigures(300.0, 0.1, kp=5.0, ki=60.0).is_stable()  # pure PI, undamped rotor: unstable


def test_step_torque_rises_as_the_loop_predicts():
    rig, res = _run(0.3, torque_noise=0.0)
    assert res.status == "ok"
    fig = sea_figures(rig.params)
    t_model = np.linspace(0.0, 0.2, 4001)
    expected = rise_time(t_model, blocked_output_step(fig, t_model, STEP), STEP)
    assert 0.010 < expected < 0.025  # 15.6 ms with the default figures
    tr = res.trace
    after = tr.t >= STEP_T - 1e-9
    k = fig.stiffness
    for j in SEA_JOINTS:
        spring = k * (tr[f"true/{j}_rotor"] - tr[f"true/{j}"])
        rt = rise_time(tr.t[after] - STEP_T, spring[after], STEP)
        assert rt == pytest.approx(expected, rel=0.10), j
        assert spring[-1] == pytest.approx(STEP, rel=0.01), j  # integral action: no steady error
        assert np.max(spring) < STEP * 1.10  # the predicted overshoot is 3.9 %


def test_torque_sensor_noise_is_uniform_0_4_nm():
    rig, res = _run(1.0)
    tr = res.trace
    k = sea_figures(rig.params).stiffness
    err = np.concatenate([tr[f"sensors/{j}_torque"] - k * (tr[f"true/{j}_rotor"] - tr[f"true/{j}"])
                          for j in SEA_JOINTS])
    assert np.std(err) == pytest.approx(0.4 / math.sqrt(3.0), rel=0.10)
    assert np.max(np.abs(err)) <= 0.4 + 1e-9
    assert np.max(np.abs(err)) > 0.39  # uniform: the amplitude is reached
    assert abs(np.mean(err)) < 0.02


def test_loop_noise_follows_the_device_seed():
    rig = Rig(get_rig("coman"), {"mount": "hanging"})
    dev = sea_device(rig)
    dev.reset(rig.model, rig.data)
    a = dev.rng.uniform(size=3)
    dev.reset(rig.model, rig.data)
    assert dev.rng.uniform(size=3) == pytest.approx(a)
    dev.seed = 5
    dev.reset(rig.model, rig.data)
    assert not np.allclose(dev.rng.uniform(size=3), a)
