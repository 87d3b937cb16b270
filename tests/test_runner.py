"""The runner: callback installed and restored, zero-order hold at the controller period,
divergence detection, determinism."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.experiment import prepare
from leg_testbench.sim import Runner


class Recording:
    """A minimal controller that counts its calls and commands a known torque."""

    period = 0.004

    def __init__(self, fail_at=None, torque=0.0, alternate=True):
        self.calls, self.fail_at, self.torque, self.alternate = [], fail_at, torque, alternate
        self._cmd = {"ankle_torque": 0.0, "knee_torque": 0.0}

    def reset(self, io):
        self.io = io

    def step(self, t, y):
        self.calls.append(t)
        if self.fail_at is not None and t >= self.fail_at:
            raise RuntimeError("controller failure")
        self._cmd["ankle_torque"] = self.torque if (len(self.calls) % 2 or not self.alternate) else -self.torque
        return self._cmd

    def signals(self):
        return {"calls": float(len(self.calls))}


def make_runner(controller):
    p = prepare(get_experiment("int2bot-squat"), {"drive_limits": False}, seed=0)
    return Runner(p.rig, controller, sensors=type(p.sensors)(p.rig.model, p.rig.sensor_specs, controller.period))


def test_controller_runs_at_its_period_with_zero_order_hold():
    controller = Recording(torque=5.0)
    runner = make_runner(controller)
    seen = []
    original = runner.drives.apply

    def spy(data, command):
        original(data, command)
        seen.append(float(data.ctrl[0]))

    runner.drives.apply = spy
    result = runner.run(0.2)
    assert result.status == "ok"
    # 0.2 s at 4 ms: ticks at 0, 4, ..., 196 ms (the 200 ms tick belongs to the next step)
    np.testing.assert_allclose(np.diff(controller.calls), 0.004, atol=1e-9)
    assert len(controller.calls) == 50
    steps_per_tick = round(0.004 / runner.rig.model.opt.timestep)
    held = np.array(seen).reshape(-1, steps_per_tick)
    assert np.all(held == held[:, :1])  # constant within each control period
    np.testing.assert_allclose(held[:, 0], [5.0 if k % 2 == 0 else -5.0 for k in range(len(held))])


def test_callback_restored_after_run_and_after_exception():
    def sentinel(m, d):
        pass

    mujoco.set_mjcb_control(sentinel)
    try:
        make_runner(Recording()).run(0.05)
        assert mujoco.get_mjcb_control() is sentinel
        failed = make_runner(Recording(fail_at=0.02)).run(0.05)  # the controller raises inside the callback
        assert failed.status == "controller_error" and "controller failure" in failed.message
        assert 0.02 <= failed.sim_time < 0.03
        assert mujoco.get_mjcb_control() is sentinel
    finally:
        mujoco.set_mjcb_control(None)


@pytest.mark.parametrize(("torque", "status"), [(math.nan, "controller_error"), (1e30, "diverged")])
def test_divergence_stops_with_status(torque, status):
    # a NaN command is the controller's fault, caught before MuJoCo sees it; a huge one diverges
    runner = make_runner(Recording(torque=torque, alternate=False))
    runner.rig.model.actuator_ctrllimited[:] = 0  # let the absurd command through
    result = runner.run(0.5)
    assert result.status == status
    assert result.sim_time < 0.01  # caught at the first check, one control period in
    assert mujoco.get_mjcb_control() is None


def test_safety_limit_stops_with_status():
    controller = Recording(torque=30.0, alternate=False)
    runner = make_runner(controller)
    runner.safety = lambda d: "ankle beyond 0.2 rad" if abs(d.qpos[0]) > 0.2 else None
    result = runner.run(2.0)
    assert result.status == "safety_stop"
    assert abs(result.trace["true/ankle"][-1]) <= 0.2 + 0.05


def test_same_seed_same_trace_bit_for_bit():
    exp = get_experiment("int2bot-squat")
    traces = []
    for _ in range(2):
        p = prepare(exp, {}, seed=3)
        traces.append(p.runner().run(1.0, p.setup.initial_qpos).trace.values)
    np.testing.assert_array_equal(traces[0], traces[1])


def test_device_actuators_are_not_controller_commands():
    """A treadmill's belt motor is the device's: the runner neither offers it to the controller
    nor overwrites the ctrl the device wrote."""
    from leg_testbench.rig import Rig, RigDefinition
    from leg_testbench.sensing import SensorSuite
    from leg_testbench.treadmill import Treadmill

    class Still:
        period = 0.002

        def reset(self, io):
            self.actuators = [a.name for a in io.actuators]

        def step(self, t, y):
            return {}

        def signals(self):
            return {}

    rig = Rig(RigDefinition(name="treadmill", scene=Path("common/treadmill.xml"), description="treadmill alone"))
    controller = Still()
    treadmill = Treadmill(1.2)
    runner = Runner(rig, controller, sensors=SensorSuite(rig.model, (), controller.period), devices=[treadmill])
    result = runner.run(0.5)
    assert result.status == "ok"
    assert controller.actuators == []
    assert treadmill.belt_speed(rig.data, "belt") == pytest.approx(1.2, rel=1e-3)


def test_probes_are_traced_at_each_tick_but_not_shown_to_the_controller():
    class TimeAndKnee:
        names = ("time_copy", "knee_qpos")

        def read(self, t, data, out):
            out[0] = t
            out[1] = data.qpos[1]

    controller = Recording(torque=2.0, alternate=False)
    p = prepare(get_experiment("int2bot-squat"), {"drive_limits": False}, seed=0)
    runner = Runner(p.rig, controller, sensors=type(p.sensors)(p.rig.model, p.rig.sensor_specs, controller.period),
                    probes=[TimeAndKnee()])
    trace = runner.run(0.1).trace
    np.testing.assert_array_equal(trace["probes/time_copy"], trace.t)
    np.testing.assert_array_equal(trace["probes/knee_qpos"], trace["true/knee"])
    assert all(not s.name.startswith("probes") for s in controller.io.sensors)


def test_after_step_probes_read_one_consistent_forward_pass():
    """Inside the callback, qacc still belongs to the previous step; after the step it belongs to
    the step that started at the tick, consistent with that step's positions."""

    class Qacc:
        def __init__(self, after):
            self.after_step = after
            self.names = ("qacc_ankle", "qpos_ankle")

        def read(self, t, data, out):
            out[0] = data.qacc[0]
            out[1] = data.qpos[0]

    controller = Recording(torque=20.0, alternate=True)  # a torque that flips every tick
    traces = {}
    for after in (False, True):
        p = prepare(get_experiment("int2bot-squat"), {"drive_limits": False}, seed=0)
        runner = Runner(p.rig, Recording(torque=20.0, alternate=True),
                        sensors=type(p.sensors)(p.rig.model, p.rig.sensor_specs, controller.period),
                        probes=[Qacc(after)])
        traces[after] = runner.run(0.1).trace
    early, late = traces[False]["probes/qacc_ankle"], traces[True]["probes/qacc_ankle"]
    # the commanded ankle torque alternates +-20 N m each tick, so qacc alternates sign with it:
    # read after the step it has the sign of this tick's command, inside the callback the last one's.
    command = traces[True]["commands/ankle_torque"]
    assert np.all(np.sign(late[1:]) == np.sign(command[1:]))
    assert np.all(np.sign(early[2:]) == -np.sign(command[2:]))


def test_post_step_before_tick_runs_only_after_the_step_that_a_tick_follows():
    """A device with ``post_step_before_tick`` sees the state stepped just before each tick (after 0.2 s
    at 4 ms ticks of 1 ms steps: one call per tick, at the tick's time), an ordinary post_step device
    every step; both see the same data there."""

    class Stepped:
        def __init__(self, before_tick):
            self.post_step_before_tick, self.times, self.qvel = before_tick, [], []

        def reset(self, model, data):
            pass

        def control(self, model, data):
            pass

        def post_step(self, model, data):
            self.times.append(float(data.time))
            self.qvel.append(float(data.qvel[0]))

    every, before = Stepped(False), Stepped(True)
    p = prepare(get_experiment("int2bot-squat"), {"drive_limits": False}, seed=0)
    controller = Recording(torque=5.0)
    runner = Runner(p.rig, controller, sensors=type(p.sensors)(p.rig.model, p.rig.sensor_specs, controller.period),
                    devices=[every, before])
    assert runner.run(0.2).status == "ok"
    dt = p.rig.model.opt.timestep
    assert len(every.times) == round(0.2 / dt)
    np.testing.assert_allclose(before.times, np.asarray(controller.calls[1:] + [0.2]), atol=1e-9)
    at_ticks = [every.qvel[i] for i, t in enumerate(every.times) if min(abs(t - c) for c in before.times) < 1e-9]
    assert at_ticks == before.qvel


@pytest.mark.parametrize("order", [[0, 1, 2, 3, 4], [4, 0, 3, 1, 2], [3, 1], [1, 2, 3, 4]])
def test_unlimited_drives_copy_each_command_to_its_actuator(order):
    """DriveLimits.apply_unlimited takes a slice or a fancy index depending on how commands and ctrl
    entries line up; each command lands on its own actuator and nothing else changes."""
    from leg_testbench.actuators import DriveLimits

    joints = "".join(f'<body><joint name="j{i}" axis="0 1 0"/><geom size=".1" mass="1"/></body>' for i in range(5))
    motors = "".join(f'<motor name="m{i}" joint="j{i}"/>' for i in range(5))
    model = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{joints}</worldbody><actuator>{motors}</actuator></mujoco>")
    data = mujoco.MjData(model)
    data.ctrl[:] = -1.0
    drives = DriveLimits.for_actuators(model, [f"m{i}" for i in order], ())
    command = np.arange(1.0, len(order) + 1.0)
    drives.apply_unlimited(data, command)
    expected = np.full(5, -1.0)
    expected[order] = command
    assert data.ctrl.tolist() == expected.tolist()


class WithSignalValues(Recording):
    """Recording, with its signals also as one array (the runner's fast path); ``wrong`` breaks it."""

    def __init__(self, wrong=False, **kw):
        super().__init__(**kw)
        self.wrong = wrong

    def signals(self):
        return {"calls": float(len(self.calls)), "half": 0.5 * len(self.calls)}

    def signal_values(self):
        return np.array([len(self.calls), 0.5 * len(self.calls) + (1.0 if self.wrong else 0.0)])


def test_signal_values_fill_the_trace_as_signals_does():
    """A controller's optional signal_values() (its signals() values as one array, in key order) is what
    the trace holds at each tick, the same as from signals(); one that disagrees with signals() at reset
    is a controller fault, not a wrong trace."""
    fast = make_runner(WithSignalValues(torque=1.0)).run(0.1)
    plain_controller = WithSignalValues(torque=1.0)
    plain_controller.signal_values = None  # the dict path
    plain = make_runner(plain_controller).run(0.1)
    assert fast.status == plain.status == "ok"
    np.testing.assert_array_equal(fast.trace.values, plain.trace.values)
    np.testing.assert_array_equal(fast.trace["controller/calls"], np.arange(1, 26))
    np.testing.assert_array_equal(fast.trace["controller/half"], 0.5 * np.arange(1, 26))
    broken = make_runner(WithSignalValues(wrong=True)).run(0.1)
    assert broken.status == "controller_error" and "signal_values() gives 2 values that differ" in broken.message
