"""int2bot-squat against the hardware (seed 003 §V-A, Fig. 5; §VI): the model card's reading of
Table III and eq. (4) makes the seed's own protocol behave like the robot.

The rig has no noise source (encoders quantise, nothing is random), so one seed stands for all.
"""

import math

import numpy as np
import pytest

from leg_testbench.controllers.int2bot_model import Int2BotDynamics
from leg_testbench.experiment import run_experiment
from leg_testbench.experiments.int2bot import rig as int2bot
from leg_testbench.experiments.int2bot.squat import SquatReference
from leg_testbench.registry import get_experiment, get_rig
from leg_testbench.rig import Rig

SQUAT = get_experiment("int2bot-squat")
# §V-A: mean errors at 0.5 Hz, computed torque alone, then with friction compensation (ankle, knee) [deg]
SEED_BEFORE = {"ankle": 1.79, "knee": 3.91}
SEED_AFTER = {"ankle": 1.27, "knee": 2.84}


def metrics(**overrides):
    summary = run_experiment(SQUAT, out_dir=None, overrides=overrides, seed=0)
    assert summary["status"] == "ok"
    return summary["metrics"]


@pytest.fixture(scope="module")
def half_hertz():
    return metrics()


@pytest.mark.parametrize("joint", ["ankle", "knee"])
def test_errors_at_half_hertz_are_within_a_factor_two_of_the_hardware(half_hertz, joint):
    error = half_hertz[f"mean_abs_error_{joint}_deg_before"]
    assert SEED_BEFORE[joint] / 2.0 <= error <= 2.0 * SEED_BEFORE[joint]


@pytest.mark.parametrize("joint", ["ankle", "knee"])
def test_friction_compensation_cuts_each_error_by_at_least_15_pct(half_hertz, joint):
    # the hardware: -29 % (ankle) and -27 % (knee)
    assert half_hertz[f"friction_comp_error_reduction_{joint}_pct"] >= 15.0
    assert half_hertz[f"{joint}_drive_saturated_pct"] == 0.0


def test_squats_at_0_8_hz_run_with_no_drive_saturated_over_10_pct():
    """§VI: 'the robot can perform considerably fast squats with 0.8 Hz'."""
    m = metrics(frequency_hz=0.8)
    for joint in ("ankle", "knee"):
        assert m[f"{joint}_drive_saturated_pct"] <= 10.0, joint
        # and the squat is tracked, at the hardware's order of error (factor 2 of its 0.5 Hz figure)
        assert m[f"mean_abs_error_{joint}_deg_before"] <= 2.0 * SEED_BEFORE[joint], joint


def _peak_drive_power(overrides, frequency_hz):
    """Peak |τ q̇| per joint [W] of the seed's squat reference by the seed's inverse dynamics (eq. 1)
    plus eq. (4)'s friction as the rig reads it: what a drive must deliver to follow it exactly."""
    c = Rig(get_rig("int2bot"), overrides).constants
    dyn = Int2BotDynamics.from_constants(c)
    reference = SquatReference(frequency_hz)
    coulomb = np.array([c["ankle_coulomb"], c["knee_coulomb"]])
    viscous = np.array([c["ankle_viscous"], c["knee_viscous"]])
    peak = np.zeros(2)
    for t in np.arange(0.0, 1.0 / frequency_hz, 1e-3):
        q, qd, qdd = (a.copy() for a in reference(t))
        tau = dyn.mass_matrix(q) @ qdd + dyn.coriolis(q, qd) + dyn.gravity(q) + coulomb * np.sign(qd) + viscous * qd
        peak = np.maximum(peak, np.abs(tau * qd))
    return peak


def test_table_iii_as_printed_contradicts_the_seeds_0_8_hz_squats_the_reading_does_not():
    """I_a = 16.939 kg m² would need more than the 150 W ankle motor at 0.8 Hz, where the seed says
    the *knee* is the limit; read as 0.16939 kg m² (≥ the shank's own m_s l_s'², as any inertia
    about the ankle must be) both drives stay within their power."""
    assert int2bot.ANKLE_REDUCED_INERTIA >= int2bot.SHANK_MASS * int2bot.SHANK_COM**2
    printed = _peak_drive_power({"ankle_reduced_inertia": int2bot.ANKLE_REDUCED_INERTIA_AS_PRINTED}, 0.8)
    assert printed[0] > 150.0
    read = _peak_drive_power({}, 0.8)
    assert read[0] < 150.0 and read[1] < 10.0
    # the knee is the drive nearer its limit, as §VI says ('limited by knee actuation')
    assert read[1] / 10.0 > read[0] / 150.0


def test_eq4_as_motor_torque_per_motor_speed_would_stall_the_knee():
    """Viscous x i² (motor-shaft torque per motor rpm) asks the 10 W knee drive for more than it has
    at 0.5 Hz already, against the seed's 0.8 Hz squats; the one-ratio reading leaves it margin."""
    assert _peak_drive_power({"friction_side": "motor"}, 0.5)[1] > 10.0
    assert _peak_drive_power({}, 0.8)[1] < 10.0


def test_encoder_counts_are_one_800_count_encoder_on_each_motor_shaft():
    """§III-B: 108,000 and 40,000 pulses per link revolution at i = 135 and 50: 800 per motor turn on
    both (200 lines, quadrature) — the encoders sit on the motor shafts ('drive shafts')."""
    assert 108_000 / int2bot.KNEE_GEAR == 40_000 / int2bot.ANKLE_GEAR == 800.0
    p = {q.name: q.default for q in int2bot.PARAMS}
    assert p["knee_encoder_counts"] / int2bot.KNEE_GEAR == p["ankle_encoder_counts"] / int2bot.ANKLE_GEAR == 800.0
    assert math.isclose(int2bot.KNEE_GEAR, 135.0) and math.isclose(int2bot.ANKLE_GEAR, 40.0 * 5.0 / 4.0)
