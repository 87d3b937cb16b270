"""The Nussbaum adaptive law (seed 000, eqs. 2–7) as a pure function."""

import math

import pytest

from leg_testbench.controllers.nussbaum import NussbaumAdaptive, NussbaumGains, nussbaum


def test_nussbaum_function_is_zeta_squared_cos_zeta():
    assert nussbaum(1.0) == pytest.approx(math.cos(1.0))
    assert nussbaum(math.pi) == pytest.approx(-math.pi**2)


def test_nussbaum_property_running_mean_takes_both_signs():
    """(1/ζ) ∫0^ζ N reaches ever larger positive and negative values: the defining property."""
    def mean(zeta, n=20000):
        h = zeta / n
        return sum(nussbaum((i + 0.5) * h) for i in range(n)) * h / zeta
    # ∫0^ζ N = (ζ² - 2) sin ζ + 2ζ cos ζ: at ζ = (k + 1/2)π the mean is ±(ζ - 2/ζ)
    assert mean(2.5 * math.pi) == pytest.approx(2.5 * math.pi - 2 / (2.5 * math.pi), rel=1e-6)
    assert mean(3.5 * math.pi) < -10.0
    assert mean(4.5 * math.pi) > 13.0


def test_seed_defaults():
    g = NussbaumGains()
    assert (g.m, g.epsilon, g.beta, g.delta1, g.delta2, g.alpha, g.zeta0, g.dhat0) == (30, 1, 0.01, 100, 10, 5, 1, 0)


def test_virtual_input_and_rates_follow_eqs_5_to_7():
    law = NussbaumAdaptive()
    t, z, dhat, yr, edot = 2.0, 0.1, 0.3, 0.25, -0.5
    a = math.exp(-0.01 * t)  # ε e^(-βt), ε = 1
    ubar = law.virtual_input(t, z, dhat, yr, edot)
    assert ubar == pytest.approx(30 * z + z / (abs(z) + a) * dhat - yr + edot / 5)
    zeta_dot, dhat_dot = law.rates(t, z, ubar)
    assert zeta_dot == pytest.approx(100 * ubar * z)
    assert dhat_dot == pytest.approx(10 * z * z / (abs(z) + a))


def test_sampled_step_integrates_its_states():
    law = NussbaumAdaptive()
    u = law.step(0.0, error=0.2, edot=0.0, y_ref=0.0, dt=0.01)
    assert u == pytest.approx(nussbaum(1.0) * (30 * 0.2 + 0.2 / 1.2 * 0.0))
    assert law.integral == pytest.approx(0.002)
    assert law.zeta == pytest.approx(1.0 + 0.01 * 100 * (6.0) * 0.2)
    law.reset()
    assert (law.integral, law.zeta, law.dhat) == (0.0, 1.0, 0.0)
