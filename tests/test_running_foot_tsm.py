"""running-foot-tsm: the seed's Fig. 3 case on its static plant with the eq. (13) hysteresis."""

import numpy as np
import pytest

from leg_testbench.experiments.running_foot.tsm import StaticPlant, reference, simulate_static_loop, tracking_metrics

# The seed's Fig. 3 shows y on top of y_r "after a few periods"; we read that as an error below 1 %
# of the reference's 0.8 peak in the last 10 s (the seed gives no number).
SEED_LIKE_RMS = 0.008


def run(plant=StaticPlant(), dt=0.001, **kw):
    sol = simulate_static_loop(30.0, dt, plant, **kw)
    assert sol.ok, sol.message
    return sol, tracking_metrics(sol.t, sol.error)


@pytest.fixture(scope="module")
def seed_case():
    return run()


def test_reference_is_the_seeds():
    y, ydot = reference(1.0)
    assert y == pytest.approx(0.4 * np.sin(0.6 * np.pi) + 0.4 * np.sin(0.25 * np.pi * np.sqrt(3)))
    h = 1e-6
    assert ydot == pytest.approx((reference(1 + h)[0] - reference(1 - h)[0]) / (2 * h), rel=1e-6)


def test_tracks_below_seed_like_level_with_bounded_signals(seed_case):
    sol, m = seed_case
    assert m["rms_error_last_10s"] < SEED_LIKE_RMS
    assert m["max_abs_error_last_10s"] < 2 * SEED_LIKE_RMS
    # bounded: u stays near y_r / c, ζ and D̂* settle
    assert np.max(np.abs(sol.u)) < 2.0
    late = sol.t > 20.0
    assert np.ptp(sol.zeta[late]) < 0.1 and np.ptp(sol.dhat[late]) < 0.05
    # the loop actually had to work: the error early on is large
    assert np.max(np.abs(sol.error[sol.t < 2.0])) > 10 * m["max_abs_error_last_10s"]


def test_plant_is_the_seeds_eq_13(seed_case):
    sol, _ = seed_case
    y = sol.u * 1.012 + sol.D
    assert np.allclose(y, sol.y, atol=1e-9)  # the algebraic loop is solved, not delayed
    plant = StaticPlant()
    assert plant.d_rate(0.1, 2.0) == pytest.approx(-0.9162 * 2.0 - 10.1062 * 2.0 * 0.1)


@pytest.mark.parametrize("c,a,b", [(0.5, 0.9162, 10.1062), (3.0, 0.9162, 10.1062), (1.012, 2.0, 5.0),
                                   (-1.0, 0.9162, 10.1062)])
def test_converges_without_knowing_plant(c, a, b):
    """Same controller, other slope (even the other sign) and hysteresis: still below the level."""
    _, m = run(StaticPlant(c, a, b))
    assert m["rms_error_last_10s"] < SEED_LIKE_RMS


def test_halving_the_step_changes_metrics_by_less_than_1_pct(seed_case):
    _, m1 = seed_case
    _, m2 = run(dt=0.0005)
    for key in m1:
        assert m2[key] == pytest.approx(m1[key], rel=0.01), key
