"""The rig's MuJoCo model against the seed's analytic dynamics (eq. 1, Table II/III)."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.controllers.int2bot_model import Int2BotDynamics
from leg_testbench.registry import get_rig
from leg_testbench.experiments.int2bot.rig import SEED_SIGN, from_seed, to_seed
from leg_testbench.errors import BadInput
from leg_testbench.rig import Rig

STATES = [(0.0, 0.0, 0.0, 0.0), (0.4, 1.2, 0.7, -1.5), (0.96, 1.92, -0.3, 2.5), (-0.2, 0.3, 1.1, 0.4)]


def mujoco_dynamics(rig, q_nat, qd_nat):
    m, d = rig.model, rig.data
    d.qpos[:] = q_nat
    d.qvel[:] = qd_nat
    mujoco.mj_forward(m, d)
    M = np.zeros((2, 2))
    mujoco.mj_fullM(m, d, M)
    return M, d.qfrc_bias.copy()  # qfrc_bias = C(q, q̇) + G(q), damping excluded


def check_against_analytic(rig):
    dyn = Int2BotDynamics.from_constants(rig.constants)
    T = np.diag(SEED_SIGN)  # natural = T @ seed for velocities; torques likewise
    for qa, qk, va, vk in STATES:
        M_mj, bias_mj = mujoco_dynamics(rig, [qa, qk], [va, vk])
        q = np.array(to_seed(qa, qk))
        qd = T @ np.array([va, vk])
        M = dyn.mass_matrix(q)
        bias = dyn.coriolis(q, qd) + dyn.gravity(q)
        np.testing.assert_allclose(T @ M @ T, M_mj, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(T @ bias, bias_mj, rtol=1e-9, atol=1e-9)


def test_mujoco_model_equals_seed_dynamics_at_table_iii():
    rig = Rig(get_rig("int2bot"))
    assert rig.constants["I_a"] == pytest.approx(0.16939, abs=1e-9)  # Table III's 16.939, read as 0.16939 (card)
    check_against_analytic(rig)
    # and with the figure as printed (the whole excess over the shank's own inertia is ankle armature)
    printed = Rig(get_rig("int2bot"), {"ankle_reduced_inertia": 16.939})
    assert printed.constants["I_a"] == pytest.approx(16.939, abs=1e-9)
    check_against_analytic(printed)


def test_length_overrides_move_bodies_and_inertia_consistently():
    rig = Rig(get_rig("int2bot"), {"shank_length": 0.5, "thigh_length": 0.7})
    m = rig.model
    assert m.body_pos[rig.body_id("thigh")][2] == pytest.approx(0.5)
    # Shank parts keep their distance to the knee: COM-ankle distance shrinks by 0.1 m.
    assert m.body_ipos[rig.body_id("shank")][2] == pytest.approx(0.4557 - 0.1)
    # Thigh parts keep their distance to the hip: COM-knee distance grows by 0.1 m.
    assert m.body_ipos[rig.body_id("thigh")][2] == pytest.approx(0.3411 + 0.1)
    # Parallel-axis theorem on the shank's share of I_a; the drive-train armature is unchanged.
    expected_Ia = 0.16939 - 0.8001 * 0.4557**2 + 0.8001 * 0.3557**2
    assert rig.constants["I_a"] == pytest.approx(expected_Ia, rel=1e-9)
    check_against_analytic(rig)


def test_friction_units_from_eq4():
    m = Rig(get_rig("int2bot"), {"friction_side": "link"}).model
    # 4.02 N cm and 0.16 N cm; 0.45 and 0.016 N mm/rpm -> N m s/rad (x 60 / (2π 1000)).
    np.testing.assert_allclose(m.dof_frictionloss, [0.0402, 0.0016])
    np.testing.assert_allclose(m.dof_damping, [0.45 * 60 / (2 * math.pi * 1000), 0.016 * 60 / (2 * math.pi * 1000)])
    gears = np.array([50.0, 135.0])
    # default reading: motor-shaft torques as functions of the joint speed, reflected once through i
    drive = Rig(get_rig("int2bot")).model
    np.testing.assert_allclose(drive.dof_frictionloss, [0.0402 * 50, 0.0016 * 135])
    np.testing.assert_allclose(drive.dof_damping, m.dof_damping * gears)
    motor = Rig(get_rig("int2bot"), {"friction_side": "motor"}).model
    np.testing.assert_allclose(motor.dof_frictionloss, [0.0402 * 50, 0.0016 * 135])
    np.testing.assert_allclose(motor.dof_damping, m.dof_damping * gears**2)


def test_seed_convention_round_trip_and_upright():
    assert to_seed(0.0, 0.0) == pytest.approx((math.pi, 0.0))  # upright: ψ = 180°, φ = 0
    assert from_seed(*to_seed(0.3, 1.1)) == pytest.approx((0.3, 1.1))
    # Gravity torque vanishes upright (seed G(q) with ψ = 180°, φ = 0).
    rig = Rig(get_rig("int2bot"))
    _, bias = mujoco_dynamics(rig, [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(bias, 0.0, atol=1e-12)


def test_bad_rig_values_are_bad_input():
    with pytest.raises(BadInput, match="shank_length"):
        Rig(get_rig("int2bot"), {"shank_length": "long"})
    with pytest.raises(BadInput, match="out of range"):
        Rig(get_rig("int2bot"), {"shank_length": 5.0})
    with pytest.raises(BadInput, match="ankle_reduced_inertia"):
        Rig(get_rig("int2bot"), {"ankle_reduced_inertia": 0.1})
