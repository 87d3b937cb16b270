"""Computed torque and friction compensation on the simulated Int²Bot."""

import math

import numpy as np
import pytest

from leg_testbench.controllers.computed_torque import critically_damped_gains
from leg_testbench.controllers.friction_compensation import FuzzyFrictionCompensation
from leg_testbench.registry import get_experiment
from leg_testbench.experiment import prepare

SQUAT = get_experiment("int2bot-squat")
NO_FRICTION = dict(ankle_coulomb=0.0, knee_coulomb=0.0, ankle_viscous=0.0, knee_viscous=0.0)
# The encoders' difference velocity without its low-pass: the law, not the filter, is under test.
RAW_VELOCITY = dict(encoder_velocity_cutoff_hz=1e5)


def run(overrides, duration, initial=None, seed=0):
    p = prepare(SQUAT, overrides, seed=seed)
    result = p.runner().run(duration, initial if initial is not None else p.setup.initial_qpos)
    assert result.status == "ok", result.message
    return result


def errors(trace):
    return {j: trace[f"true/{j}"] - trace[f"reference/{j}"] for j in ("ankle", "knee")}


def test_gains_of_table_iii_are_critically_damped_at_omega_13():
    assert critically_damped_gains(13.0) == (169.0, 26.0)


def test_perfect_model_tracks_squat_within_005_deg_after_1s():
    result = run(dict(**NO_FRICTION, **RAW_VELOCITY, drive_limits=False, friction_compensation=False), 4.0)
    tr = result.trace
    late = tr.t >= 1.0
    for joint, err in errors(tr).items():
        assert np.degrees(np.max(np.abs(err[late]))) < 0.05, joint
    # and the drives' limits were not reached with the default limits either
    assert np.max(np.abs(tr["commands/knee_torque"])) < 4.0


def test_error_decays_as_critically_damped_second_order():
    """Eq. (3): q̃̈ + k_v q̃̇ + k_p q̃ = 0, so an initial error e0 decays as e0 (1 + ω t) e^(-ω t)."""
    e0 = math.radians(2.0)
    result = run(dict(**NO_FRICTION, **RAW_VELOCITY, drive_limits=False, friction_compensation=False,
                      frequency_hz=0.01), 0.6, initial={"ankle": e0, "knee": e0})
    tr = result.trace
    omega = 13.0
    for t_check in (0.1, 0.2, 0.4):
        i = int(np.searchsorted(tr.t, t_check))
        expected = e0 * (1 + omega * tr.t[i]) * math.exp(-omega * tr.t[i])
        for joint, err in errors(tr).items():
            # natural-convention error = measured - reference; both joints start e0 ahead
            assert err[i] == pytest.approx(expected, abs=0.03 * e0), (joint, t_check)


def test_friction_compensation_branches():
    fc = FuzzyFrictionCompensation(coulomb=[1.0], viscous=[2.0], ramp_torque=[0.5], speed_low=[0.1], speed_high=[0.3])
    # At rest: Coulomb only, direction and ramp from the intended torque tau_m.
    assert fc.torque(np.array([0.0]), np.array([0.25]))[0] == pytest.approx(0.5)
    assert fc.torque(np.array([0.0]), np.array([-2.0]))[0] == pytest.approx(-1.0)
    # Fast: the full characteristic at the measured speed, whatever tau_m says.
    assert fc.torque(np.array([-1.0]), np.array([5.0]))[0] == pytest.approx(-1.0 - 2.0)
    # Half way through the membership ramp: the mean of both branches.
    low, high = 1.0 * 0.4, 1.0 + 2.0 * 0.2
    assert fc.torque(np.array([0.2]), np.array([0.2]))[0] == pytest.approx(0.5 * low + 0.5 * high)


def test_friction_compensation_lowers_mean_error_in_simulated_plant():
    """Same run with and without compensation, over the same window; friction at the motor side
    (the seed's coefficients reflected through the gears) is large enough to matter."""
    base = dict(friction_side="motor", drive_limits=False, fc_switch_time=0.0)
    mean = {}
    for on in (False, True):
        tr = run(dict(base, friction_compensation=on), 4.0).trace
        window = tr.t >= 2.0
        mean[on] = {j: np.mean(np.abs(e[window])) for j, e in errors(tr).items()}
    for joint in ("ankle", "knee"):
        assert mean[True][joint] < 0.7 * mean[False][joint], joint


def test_knee_drive_power_limits_tracking_at_high_frequency():
    slow = run({"frequency_hz": 0.5}, 4.0)
    assert slow.drive_saturation["knee_torque"] == 0.0
    # With the seed's 10 W knee peak power and motor-side friction, the knee saturates.
    hard = run({"frequency_hz": 0.5, "friction_side": "motor"}, 4.0)
    assert hard.drive_saturation["knee_torque"] > 0.1


def test_reference_inputs_give_the_controller_the_seed_reference_bit_for_bit():
    """reference/* are natural (ankle = π - ψ); the controller's π - ankle is ψ again, exactly."""
    from leg_testbench.experiments.int2bot.control import FrictionSwitch, ReferenceInput
    from leg_testbench.experiments.int2bot.squat import SquatReference

    reference = SquatReference(0.7)
    source = ReferenceInput(reference)
    out = np.zeros(len(source.infos))
    for t in np.arange(0.0, 3.0, 0.00137):
        q, qd, qdd = (a.copy() for a in reference(t))
        source.read(t, None, out)
        assert (math.pi - out[0], out[1]) == (q[0], q[1])
        assert (-out[2], out[3], -out[4], out[5]) == (qd[0], qd[1], qdd[0], qdd[1])
    switch = np.zeros(1)
    for at, t, on in ((2.25, 2.2499, 0.0), (2.25, 2.25, 1.0), (math.inf, 1e6, 0.0)):
        FrictionSwitch(at).read(t, None, switch)
        assert switch[0] == on


def test_the_controller_adds_compensation_only_while_the_protocol_switch_is_on():
    from leg_testbench.control import RigIO, SignalFrame, SignalInfo
    from leg_testbench.controllers.int2bot_tracking import READS, Int2BotTrackingController
    from leg_testbench.registry import get_rig
    from leg_testbench.rig import Rig

    rig = Rig(get_rig("int2bot"))
    p = {q.name: q.default for q in SQUAT.params}
    controller = Int2BotTrackingController(p, rig.constants, 0.001)
    controller.reset(RigIO("int2bot", tuple(SignalInfo(n, "") for n in READS), ()))
    y = SignalFrame(READS)
    y.values[:] = [0.3, 0.5, 0.2, -0.4, 0.31, 0.52, 0.25, -0.3, 1.0, 2.0, 0.0]
    off = dict(controller.step(0.0, y))
    assert controller.signals()["friction_comp_on"] == 0.0
    y.values[-1] = 1.0
    on = dict(controller.step(0.0, y))
    s = controller.signals()
    assert s["friction_comp_on"] == 1.0 and s["knee_friction_comp"] != 0.0
    for joint in ("ankle", "knee"):
        assert on[f"{joint}_torque"] == pytest.approx(off[f"{joint}_torque"] + s[f"{joint}_friction_comp"], abs=1e-12)
    assert s["ankle_reference"] == 0.31 and s["knee_error"] == pytest.approx(0.5 - 0.52)
