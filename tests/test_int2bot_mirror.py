"""int2bot-mirror: tracker latency, vibrotactile law, fusion, robot tracking, reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from leg_testbench.controllers.vibrotactile import BAND_HZ, VibrotactileFeedback
from leg_testbench.experiments.int2bot.human_squat import HumanSquat, SkeletonTracker, frames_on_grid, motion_interval
from leg_testbench.experiments.int2bot.mirror import EXPERIMENT, pipeline, seed_range
from leg_testbench.registry import get_rig
from leg_testbench.experiment import prepare
from leg_testbench.rig import Rig, resolve_params

DT = 0.001
THETA = math.radians(0.05 * 110.0)  # 5 % of the knee excursion


def params(**over):
    return resolve_params(EXPERIMENT.params, over, what="test")


@pytest.fixture(scope="module")
def joint_range():
    return seed_range(Rig(get_rig("int2bot")))


@pytest.mark.parametrize("latency", [0.0, 0.1, 0.25])
def test_tracker_lags_the_human_by_its_latency_within_one_frame(latency):
    human = HumanSquat(duration=1.4, start=0.5)
    tracker = SkeletonTracker(latency=latency, noise=0.0)
    frame_t, frames = tracker.frames(human, 4.0, np.random.default_rng(0))
    t = np.arange(4001) * DT
    stream = frames[frames_on_grid(frame_t, DT, t.size), 1]
    h0, h1 = motion_interval(t, human.angles(t)[:, 1], THETA)
    s0, s1 = motion_interval(t, stream, THETA)
    frame = 1.0 / tracker.rate
    for lag in (s0 - h0, s1 - h1):
        assert latency - DT <= lag <= latency + frame + DT


def test_tracker_noise_has_the_requested_spread_and_the_seed_fixes_it():
    human = HumanSquat(duration=4.0)
    tracker = SkeletonTracker(latency=0.1, noise=math.radians(3.0))
    frame_t, frames = tracker.frames(human, 60.0, np.random.default_rng(7))
    error = frames - human.angles(frame_t - tracker.latency)
    assert np.degrees(error.std()) == pytest.approx(3.0, rel=0.05)  # 3600 samples: 1.2 % standard error
    _, again = tracker.frames(human, 60.0, np.random.default_rng(7))
    assert np.array_equal(frames, again)


def test_human_duration_measured_by_the_criterion_is_the_seeds():
    for duration in (4.0, 1.4):
        human = HumanSquat(duration=duration, start=1.0)
        t = np.arange(8001) * DT
        start, stop = motion_interval(t, human.angles(t)[:, 1], THETA)
        assert stop - start == pytest.approx(duration, abs=2 * DT)
        assert np.degrees(human.angles(t)[:, 1].max()) == pytest.approx(110.0, abs=1e-3)


def test_vibrotactile_mapping_is_proportional_and_stays_in_band():
    amp = VibrotactileFeedback(load_max=2.0, mode="amplitude", frequency_hz=20.0)
    assert amp.command(0.0) == (0.0, 20.0)
    assert amp.command(1.0) == (0.5, 20.0)
    assert amp.command(-2.0) == (1.0, 20.0)  # |load|: the sign of the knee torque does not matter
    assert amp.command(50.0) == (1.0, 20.0)  # saturates
    assert amp.command(0.5, gain=2.0) == (0.5, 20.0)
    freq = VibrotactileFeedback(load_max=2.0, mode="frequency", amplitude=0.5)
    assert freq.command(0.0) == (0.5, 3.0)
    assert freq.command(1.0) == (0.5, pytest.approx(21.5))
    assert freq.command(2.0) == (0.5, 40.0)
    loads = np.concatenate([np.linspace(-100.0, 100.0, 2001), [math.inf, -math.inf, math.nan, 1e300]])
    f = np.array([freq.command(x)[1] for x in loads])
    assert f.min() >= BAND_HZ[0] and f.max() <= BAND_HZ[1]
    assert f.min() == 3.0 and f.max() == 40.0


@pytest.mark.parametrize("speed", ["slow", "fast"])
def test_fusion_cuts_the_knee_reference_delay_by_more_than_the_tracker_latency(speed, joint_range):
    p = params(speed=speed)
    pipe = pipeline(p, 11, DT, *joint_range)
    human = pipe.human[:, 1]
    h0, h1 = motion_interval(pipe.t, human, THETA)
    k0, k1 = motion_interval(pipe.t, pipe.kinect[0][:, 1], THETA)
    f0, f1 = motion_interval(pipe.t, pipe.fused_knee[0], THETA)
    latency = p["tracker_latency_s"]
    # The encoder has no latency and needs no dead band: fusion removes at least the tracker's latency.
    assert f0 - h0 < (k0 - h0) - latency
    assert f1 - h1 < (k1 - h1) - latency
    assert 0.0 < f0 - h0  # ... but the fused reference is still filtered, so it is not ahead of the human


def test_complementary_filter_removes_an_orthosis_zero_offset(joint_range):
    p = params(speed="fast", rest_before_s=5.0, orthosis_offset_deg=10.0)  # τ = 1 s: 5 τ of rest
    pipe = pipeline(p, 3, DT, *joint_range)
    window = (pipe.t > 4.0) & (pipe.t < 5.0)
    assert np.degrees(np.mean(pipe.encoder[window] - pipe.human[window, 1])) == pytest.approx(-10.0, abs=0.1)
    assert abs(np.degrees(np.mean(pipe.fused[window] - pipe.human[window, 1]))) < 1.0  # bias noise σ ≈ 0.4°


@pytest.fixture(scope="module")
def fast_run():
    prepared = prepare(EXPERIMENT, {"speed": "fast"}, seed=5)
    result = prepared.runner().run(4.0, prepared.setup.initial_qpos)
    return prepared, result


def test_robot_without_friction_tracks_within_the_velocity_lag_bound():
    # Bound: computed torque with a matched model and a frictionless plant leaves the error from the
    # encoder velocity estimate's lag τ_v (the rig's low-pass): the D term then adds k_v τ_v q̈ to the
    # commanded acceleration, so |e| ≈ k_v τ_v |q̈_d| / k_p. Twice its mean over the run bounds the
    # mean error. (With the rig's eq. (4) friction the residual friction adds to it: int2bot-squat.)
    frictionless = dict(ankle_coulomb=0.0, knee_coulomb=0.0, ankle_viscous=0.0, knee_viscous=0.0)
    prepared = prepare(EXPERIMENT, {"speed": "fast", **frictionless}, seed=5)
    result = prepared.runner().run(4.0, prepared.setup.initial_qpos)
    assert result.status == "ok"
    tr, p = result.trace, prepared.params
    m = prepared.metrics(result)
    qdd = prepared.setup.state["reference"].qdd[: tr.t.size, 1]
    tau_v = 1.0 / (2.0 * math.pi * prepared.rig.params["encoder_velocity_cutoff_hz"])
    bound = 2.0 * p["kv"] * tau_v / p["kp"] * np.mean(np.abs(qdd))
    error = np.abs(tr["true/knee"] - tr["reference/knee"])
    assert np.mean(error) < bound
    assert m["mean_abs_error_knee_deg"] < math.degrees(bound) < 0.2
    assert abs(m["start_delay_s"] - m["reference_start_delay_s"]) <= 0.005


def test_robot_tracks_its_reference_and_does_not_stop_before_it(fast_run):
    prepared, result = fast_run
    assert result.status == "ok"
    tr, p = result.trace, prepared.params
    m = prepared.metrics(result)
    assert m["robot_stop_s"] >= m["human_stop_s"] + m["reference_stop_delay_s"]  # causality
    # (the robot's own start lag, within 5 ms of its reference's without friction: the test above;
    # with the rig's Coulomb friction the robot starts later, 11 ms at this seed)
    assert m["start_delay_s"] >= m["reference_start_delay_s"] - 0.005
    # The knee reference lags the human at least by the tracker latency and less than the run allows.
    assert p["tracker_latency_s"] < m["reference_start_delay_s"] < 1.0
    # The vibrotactile command recorded in the trace is the law applied to the low-passed knee load.
    load_max = prepared.setup.state["feedback"].load_max
    expected = np.minimum(np.abs(tr["probes/knee_load_filtered"]) / load_max, 1.0)
    assert np.allclose(tr["probes/vibration_rf_amplitude"], expected, rtol=0, atol=1e-12)
    assert np.all(tr["probes/vibration_rf_frequency_hz"] == p["vibration_frequency_hz"])
    # ... of the load the knee drive's torque sensor reports
    np.testing.assert_array_equal(tr["probes/knee_load"], tr["sensors/knee_motor_torque"])
    assert m["vibration_rf_amplitude_peak"] > 0.5  # a deep squat loads the knee near the thigh's static peak


def test_same_seed_same_metrics_other_seed_other_noise(fast_run):
    prepared, result = fast_run
    again = prepare(EXPERIMENT, {"speed": "fast"}, seed=5)
    m1 = prepared.metrics(result)
    m2 = again.metrics(again.runner().run(4.0, again.setup.initial_qpos))
    assert m1.keys() == m2.keys()
    for key in m1:
        assert m1[key] == m2[key] or (math.isnan(m1[key]) and math.isnan(m2[key])), key
    other = prepare(EXPERIMENT, {"speed": "fast"}, seed=6).setup.state["reference"].q
    assert not np.array_equal(other, prepared.setup.state["reference"].q)


class _Zeros:
    """A user's controller that commands nothing."""

    def __init__(self, ctx):
        self.period = ctx.period

    def reset(self, io):
        pass

    def step(self, t, y):
        return {"ankle_torque": 0.0, "knee_torque": 0.0}

    def signals(self):
        return {}


def test_human_side_and_vibrotactile_feedback_are_the_protocols_whatever_controller_drives():
    traces = {}
    for name, chosen in (("default", None), ("zeros", {"joints": _Zeros})):
        prepared = prepare(EXPERIMENT, {"speed": "fast"}, seed=2, duration=0.4, controllers=chosen)
        traces[name] = prepared.runner().run(0.4, prepared.setup.initial_qpos).trace
        feedback = prepared.setup.state["feedback"]
    default, zeros = traces["default"], traces["zeros"]
    assert not np.array_equal(default["commands/knee_torque"], zeros["commands/knee_torque"])
    for column in ("reference/knee", "reference/ankle_acceleration", "probes/tracker_knee", "probes/knee_reference_fused"):
        np.testing.assert_array_equal(default[column], zeros[column])
    tr = zeros
    np.testing.assert_array_equal(tr["probes/knee_load"], tr["sensors/knee_motor_torque"])
    alpha = math.exp(-2.0 * math.pi * params()["vibration_load_filter_hz"] * DT)
    load, expected = 0.0, []
    for x in tr["sensors/knee_motor_torque"]:
        load = alpha * load + (1.0 - alpha) * x
        expected.append(feedback.command(load)[0])
    np.testing.assert_array_equal(tr["probes/vibration_rf_amplitude"], expected)


class _Delegate:
    """A user's controller that wraps the shipped one."""

    def __init__(self, ctx):
        self.inner = ctx.default()
        self.period = self.inner.period

    def reset(self, io):
        self.inner.reset(io)

    def step(self, t, y):
        return self.inner.step(t, y)

    def signals(self):
        return self.inner.signals()


def test_a_controller_that_delegates_to_the_shipped_one_gives_the_default_metrics():
    import leg_testbench as lt

    default = lt.run("int2bot-mirror", duration=1.2, overrides={"speed": "fast"}, seed=4)
    mine = lt.run("int2bot-mirror", controller=_Delegate, duration=1.2, overrides={"speed": "fast"}, seed=4)
    assert default.status == mine.status == "ok"
    assert default.metrics and mine.metrics == default.metrics
