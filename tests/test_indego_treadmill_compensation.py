"""indego-treadmill-compensation: eq. 2.1 calibrated on the unloaded simulated treadmill removes the
roller artifact from the plate under the walking leg."""

import numpy as np
import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.experiment import prepare


@pytest.fixture(scope="module")
def noiseless():
    exp = get_experiment("indego-treadmill-compensation")
    overrides = {"moment_noise_nm": 0.0, "settle_s": 1.0}
    trial = prepare(exp, overrides, seed=0, duration=8.0)
    result = trial.runner().run(8.0, trial.setup.initial_qpos)
    cal = prepare(exp, {**overrides, **exp.baseline(trial.params)}, seed=0, duration=8.0)
    baseline = cal.runner().run(8.0, cal.setup.initial_qpos)
    assert result.status == "ok" and baseline.status == "ok"
    return trial.metrics(result, baseline), trial, baseline


def test_unloaded_plate_reads_only_the_roller_inertia(noiseless):
    # The calibration trial: the wearer hangs clear of the belt, so the plate's pitch moment is the
    # rollers' -J dv/dt alone (raw 1 kHz samples regressed on the belt's acceleration, no filter, no model).
    metrics, trial, baseline = noiseless
    inertia = trial.rig.params["pitch_inertia"]
    tr = baseline.trace
    belt_accel = -tr["probes/pitch_artifact"] / inertia  # dv/dt of the belt surface speed
    moment = tr["probes/pitch_moment"]
    slope = float(np.dot(moment, belt_accel) / np.dot(belt_accel, belt_accel))
    assert slope == pytest.approx(-inertia, rel=0.01)
    assert np.std(belt_accel) > 0.3  # the belt was perturbed: there was an artifact to calibrate on
    assert metrics["calibration_r2_pct"] > 99.0  # eq. 2.1 describes it (noise-free)


def test_compensation_removes_most_of_the_artifact_under_the_walking_leg(noiseless):
    metrics, _, _ = noiseless
    assert metrics["grf_peak_bw"] > 0.8  # the leg walks on the plate: the truth is not zero
    assert metrics["rms_after_nm"] < 0.25 * metrics["rms_before_nm"]
    assert metrics["r2_pct"] > 90.0
