"""Geyer–Herr neural layer (controllers.reflex_geyer_herr): delays, phases, reflex laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from leg_testbench.controllers import reflex_geyer_herr as rg
from leg_testbench.muscles import gh_leg_muscles

PERIOD = 1e-3


@pytest.fixture
def reflex():
    p, _ = gh_leg_muscles(rg.SIDES)
    return rg.GeyerHerrReflex(rg.GHReflexParams(), p.f_max, PERIOD), p.f_max


def base_inputs(fmax, left_stance=True, right_stance=False):
    x = np.zeros(rg.N_INPUTS)
    x[rg.IN_F:rg.IN_F + 14] = 0.2 * fmax
    x[rg.IN_LCE:rg.IN_LCE + 14] = 1.0
    x[rg.IN_CONTACT] = 1.0 if left_stance else 0.0
    x[rg.IN_CONTACT + 1] = 1.0 if right_stance else 0.0
    x[rg.IN_LOAD] = 1.0 if left_stance else 0.0
    x[rg.IN_LOAD + 1] = 1.0 if right_stance else 0.0
    x[rg.IN_KNEE:rg.IN_KNEE + 2] = math.radians(160)
    x[rg.IN_THETA] = math.radians(6.0)
    return x


def run(reflex, xs):
    return np.array([reflex.step(x).copy() for x in xs])


@pytest.mark.parametrize("muscle,delay_ms,stance", [("SOL", 20, True), ("GAS", 20, True), ("VAS", 10, True),
                                                    ("GLU", 5, False), ("HAM", 5, False)])
def test_force_reflex_reacts_exactly_one_delay_later(reflex, muscle, delay_ms, stance):
    r, fmax = reflex
    m = rg.MUSCLES.index(muscle)
    x0 = base_inputs(fmax, left_stance=stance)
    xs = [x0.copy() for _ in range(100)]
    k0 = 40
    for x in xs[k0:]:
        x[rg.IN_F + m] = 0.6 * fmax[m]  # left leg, step in the muscle's own force
    stim = run(r, xs)[:, m]
    before, after = stim[k0 + delay_ms - 1], stim[k0 + delay_ms]
    assert np.all(stim[:k0 + delay_ms] == stim[0])  # nothing until one delay later
    gains = {"SOL": 1.2, "GAS": 1.1, "VAS": 1.2, "GLU": 0.5, "HAM": 0.65}
    assert after - before == pytest.approx(gains[muscle] * 0.4, rel=1e-12)


def test_length_feedback_delay_and_offset(reflex):
    r, fmax = reflex
    xs = [base_inputs(fmax, left_stance=False) for _ in range(60)]
    for x in xs:
        x[rg.IN_LCE + rg.TA] = 0.72  # at the offset: no length feedback
    for x in xs[10:]:
        x[rg.IN_LCE + rg.TA] = 0.92  # 0.2 above l_off,TA = 0.72
    stim = run(r, xs)[:, rg.TA]
    assert stim[29] == pytest.approx(0.01)
    assert stim[30] == pytest.approx(0.01 + 1.1 * 0.2, rel=1e-12)


def test_stance_follows_contact_after_10_ms(reflex):
    r, fmax = reflex
    xs = [base_inputs(fmax, left_stance=False) for _ in range(50)]
    for x in xs[20:]:
        x[rg.IN_CONTACT] = 1.0
    stance = []
    for x in xs:
        r.step(x)
        stance.append(r.signals[0])
    assert stance[29] == 0.0 and stance[30] == 1.0


def test_double_support_swing_initiation_and_reset(reflex):
    """Left in stance; right touches down -> left is the trailing leg: HFL + ΔS, GLU − 0.7 ΔS."""
    r, fmax = reflex
    xs = [base_inputs(fmax, True, False) for _ in range(120)]
    for x in xs[20:]:
        x[rg.IN_CONTACT + 1] = 1.0
        x[rg.IN_LOAD + 1] = 1.0
    for x in xs[70:]:  # left toe-off
        x[rg.IN_CONTACT] = 0.0
        x[rg.IN_LOAD] = 0.0
    ds_l, ds_r, hfl = [], [], []
    for x in xs:
        s = r.step(x)
        ds_l.append(r.signals[2])
        ds_r.append(r.signals[3])
        hfl.append(s[rg.HFL])
    assert ds_l[29] == 0.0 and ds_l[30] == 1.0  # set when the (10 ms delayed) contralateral stance rises
    assert max(ds_r) == 0.0  # the leading leg never
    assert ds_l[80] == 0.0  # reset when double support ends (left stance falls 10 ms after toe-off)
    assert hfl[30] - hfl[29] == pytest.approx(0.25, abs=1e-9)  # + ΔS (balance terms unchanged)


def test_knee_hyperextension_inhibits_vas(reflex):
    r, fmax = reflex
    xs = [base_inputs(fmax) for _ in range(40)]
    for x in xs[5:]:
        x[rg.IN_KNEE] = math.radians(175)
        x[rg.IN_KNEE_RATE] = 1.0  # extending
    vas = run(r, xs)[:, rg.VAS]
    assert vas[15] - vas[14] == pytest.approx(-2.0 * math.radians(5.0), rel=1e-9)  # −k_φ (φ − φ_off), 10 ms later


def test_trunk_balance_directions_and_load_weighting(reflex):
    r, fmax = reflex
    lean = base_inputs(fmax)
    lean[rg.IN_THETA] = math.radians(16.0)  # 10° more forward lean than θ_ref
    s = run(r, [lean] * 200)[-1]
    u = 10.0 / 30.0  # k_p Δθ, θ̇ = 0
    assert s[rg.HAM] == pytest.approx(0.05 + u, rel=1e-6)
    assert s[rg.GLU] == pytest.approx(0.7 * (0.05 + u), rel=1e-6)
    assert s[rg.HFL] == pytest.approx(0.05, rel=1e-6)
    r.reset()
    back = base_inputs(fmax)
    back[rg.IN_THETA] = math.radians(-4.0)
    back[rg.IN_LOAD] = 0.5  # half load: balance stimulation halves
    s = run(r, [back] * 400)[-1]
    assert s[rg.HFL] == pytest.approx((0.05 + u) * 0.5, rel=1e-4)
    assert s[rg.HAM] == pytest.approx(0.05 * 0.5, rel=1e-4)


def test_swing_hfl_uses_lean_held_from_take_off(reflex):
    r, fmax = reflex
    xs = [base_inputs(fmax) for _ in range(100)]
    for x in xs:
        x[rg.IN_LCE + rg.HFL], x[rg.IN_LCE + rg.HAM] = 0.65, 0.85  # at their offsets: no length feedback
        x[rg.IN_THETA] = math.radians(11.0)  # Δθ = 5° at take-off
    for x in xs[50:]:
        x[rg.IN_CONTACT] = 0.0
        x[rg.IN_LOAD] = 0.0
    for x in xs[65:]:  # stance ends at tick 60 (10 ms contact delay): later lean changes must not matter
        x[rg.IN_THETA] = math.radians(0.0)
    hfl = run(r, xs)[:, rg.HFL]
    expected = 0.01 + (2.0 / 100.0 * 180.0 / math.pi) * math.radians(5.0)
    assert hfl[90] == pytest.approx(expected, rel=1e-9)


def test_paper_variant_differs_only_where_the_reference_says():
    code, paper = rg.GHReflexParams.variant("code").to_dict(), rg.GHReflexParams.variant("paper").to_dict()
    differ = {k for k in code if code[k] != paper[k]}
    assert differ == {"S0_VAS", "G_SOLTA", "loff_TA", "G_VAS", "k_d", "G_HFL", "loff_HFL", "G_GLU"}


def test_controller_torques_from_stance_reflexes():
    """A loaded left leg standing: SOL/GAS positive force feedback gives plantarflexing ankle torque."""
    c = rg.GeyerHerrController()
    ang = np.radians([85, 175, 175, 90, 175, 140.0])
    c.reset(ang)
    for _ in range(300):
        tq = c.step(ang, (0.0, 0.0), (700.0, 0.0), math.radians(6.0), 0.0)
    assert tq[0] > 10.0  # left ankle plantarflexion
    assert c.reflex.stim[rg.SOL] > c.reflex.stim[7 + rg.SOL]  # stance leg's SOL above the swing leg's
