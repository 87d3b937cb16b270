"""Seed 002 §2.1 perturbation generator: calibration to the seed's SDs, no drift, limits, seeds."""

import numpy as np
import pytest

from leg_testbench.errors import BadInput
from leg_testbench.perturbation import (SEED_CUTOFF_HZ, SEED_TARGETS, PerturbationSettings, RandomSpeed,
                                        calibrate, expected_std, generate)


@pytest.mark.parametrize("mean, target", sorted(SEED_TARGETS.items()))
def test_eight_minute_trials_hit_the_seed_sd_without_drift(mean, target):
    s = calibrate(mean, target)
    assert s.cutoff_hz == SEED_CUTOFF_HZ
    assert expected_std(s) == pytest.approx(target, rel=1e-9)
    for seed in (11, 12, 13):  # not the calibration: realisations of 8 minutes (the seed's trials)
        v = generate(s, 480.0, seed)
        assert v.std() == pytest.approx(target, rel=0.10)
        assert abs(v.mean() - mean) < 0.02


def test_expected_std_matches_a_long_realisation():
    s = PerturbationSettings(1.2, 25.0)  # the seed's §2.2 variance at its 0.2069 Hz cut-off
    assert generate(s, 3600.0, 5).std() == pytest.approx(expected_std(s), rel=0.03)
    # that variance gives ~0.26 m/s, not the 0.10 m/s the seed reports for those trials
    assert expected_std(s) == pytest.approx(0.260, abs=0.002)


def test_saturation_is_accounted_for_and_limits_hold():
    s = calibrate(2.0, 0.5)  # needs a variance where the ±15 m/s² clip matters
    assert s.variance > 15.0**2 / 9
    unsaturated = s.variance * (0.5 / expected_std(PerturbationSettings(2.0, s.variance, max_accel=1e9)))**2
    assert s.variance > 1.05 * unsaturated
    v = generate(s, 600.0, 3)
    assert v.std() == pytest.approx(0.5, rel=0.10)
    # the clip acts on the integrator's input (the seed's block order): with a huge variance the
    # input is ±15 m/s² bang-bang, the speed changes by 15 m/s² x 10 ms per sample (plus the slow
    # high-pass correction), and the speed limits hold
    wild = generate(PerturbationSettings(1.8, 1e6, cutoff_hz=0.02), 300.0, 1)
    accel = np.abs(np.diff(wild)) * 100.0
    assert accel.max() < 16.5 and np.median(accel) > 13.5
    assert wild.min() == 0.0 and wild.max() == 3.6
    free = generate(PerturbationSettings(1.8, 1e6, cutoff_hz=0.02, max_accel=1e9), 300.0, 1)
    assert np.abs(np.diff(free)).max() * 100.0 > 100.0


def test_seeded_and_reproducible_profile():
    s = calibrate(1.2, 0.12)
    a, b, c = RandomSpeed(s, 30.0, 7), RandomSpeed(s, 30.0, 7), RandomSpeed(s, 30.0, 8)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)
    assert a(0.0) == pytest.approx(1.2)
    t = np.linspace(0, 31.0, 777)
    np.testing.assert_allclose([a(x) for x in t], a.sample(t), rtol=0, atol=1e-12)
    assert a(0.015) == pytest.approx(0.5 * (a.samples[1] + a.samples[2]))


def test_out_of_reach_and_bad_settings_are_bad_input():
    with pytest.raises(BadInput, match="saturation"):
        calibrate(1.2, 5.0)
    with pytest.raises(BadInput):
        PerturbationSettings(4.0, 1.0)
