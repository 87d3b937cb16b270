"""Seed 001 eq. (5) arm impedance: the Cartesian force it exerts, and the lateral-vs-sagittal force ratio
(seed §IV-B, Fig. 4: "two orders of magnitude") on COMAN's own arm kinematics under a prescribed wrist
motion."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.controllers.arm_impedance import DAMPING, STIFFNESS, ArmImpedance
from leg_testbench.registry import get_rig
from leg_testbench.rig import Rig


def test_static_wrist_force_is_the_cartesian_stiffness_times_the_error():
    rng = np.random.default_rng(3)
    jac = rng.normal(0.0, 0.2, (3, 3))  # any non-singular arm
    imp = ArmImpedance()
    err = np.array([0.03, -0.02, 0.05])
    tau = imp.torque(jac, np.zeros(3), err, np.zeros(3))
    # at rest the arm pushes exactly K_C (x_des - x): k_x = k_z = 0, k_y = 500 N/m (seed §III-C)
    force = imp.wrist_force(jac, np.zeros(3), err, np.zeros(3))
    assert force == pytest.approx([0.0, -10.0, 0.0], abs=1e-9)
    assert jac.T @ force == pytest.approx(tau)  # the force whose joint-torque image is eq. (5)'s torque
    # moving, the only other term is the joint damping 0.1 N m s/rad, J^T F = -D q̇ where J has leverage
    qd = np.array([0.5, -0.2, 0.3])
    assert imp.torque(jac, np.zeros(3), err, qd) - tau == pytest.approx(-DAMPING * qd)
    if np.linalg.svd(jac, compute_uv=False).min() > 0.02:
        moving = imp.wrist_force(jac, np.zeros(3), err, qd)
        assert jac.T @ moving == pytest.approx(imp.torque(jac, np.zeros(3), err, qd))


def test_wrist_force_leaves_out_directions_without_leverage():
    """A stretched elbow: no lever along the arm. The damping torque cannot say what force the structure
    carries along it, so that direction is left out (not amplified to kN); the spring term stays exact."""
    imp = ArmImpedance()
    jac = np.diag([0.3, 0.25, 0.001])  # 1 mm of lever along z
    qd = np.array([0.0, 0.0, 2.0])  # moving only in the lever-less direction
    force = imp.wrist_force(jac, np.zeros(3), np.array([0.0, 0.01, 0.0]), qd)
    assert force == pytest.approx([0.0, 5.0, 0.0])
    assert STIFFNESS == (0.0, 500.0, 0.0)


def _arm(rig, side):
    joints = [f"{side}{j}" for j in ("ShSag", "ShLat", "Elbj")]
    return [rig.qpos_adr(j) for j in joints], [rig.dof_adr(j) for j in joints], rig.site_id(f"{side.lower()}_wrist")


def test_impedance_arm_forces_are_lateral_under_a_prescribed_wrist_motion():
    """Arm posture of the seed's Fig. 3 (elbow bent 90°, hands forward). The operator moves the left wrist
    ±2 cm laterally (1.3 Hz) while the gait sways it ±5 mm forward and vertically relative to the pelvis
    at the seed's stride frequency (1 / 1.46 s, Fig. 5; the sway amplitude is an ESTIMATE); the wrist
    follows by inverse kinematics on the COMAN arm. Lateral force RMS ≥ 50 × the sagittal ones.

    The sagittal force is damping only, F = J^-T D J^-1 v ≈ D v / σ² (σ the arm Jacobian's sagittal
    singular values, ≥ 0.105 m here), so the ratio falls with the sagittal wrist speed: with a ±2 cm
    sway it is ≈ 7, not 50 (reported in models/coman/README.md)."""
    rig = Rig(get_rig("coman"), {"mount": "hanging"})
    m, d = rig.model, rig.data
    qa, da, site = _arm(rig, "L")
    d.qpos[rig.qpos_adr("LElbj")] = math.radians(-90.0)
    d.qpos[rig.qpos_adr("LShSag")] = math.radians(-20.0)
    mujoco.mj_kinematics(m, d)
    x0 = d.site_xpos[site].copy()  # the hanging waist is the world frame here
    imp = ArmImpedance()
    jp = np.zeros((3, m.nv))
    dt, f = 0.005, 1.0 / 1.46
    forces, q_prev = [], d.qpos[qa].copy()
    for k in range(int(2 * 1.46 / dt)):
        t = k * dt
        w = 2 * math.pi * f * t
        target = x0 + np.array([0.005 * math.sin(w), 0.02 * math.sin(2 * math.pi * 1.3 * t), 0.005 * (math.cos(w) - 1)])
        for _ in range(20):  # damped least-squares IK to the prescribed wrist position
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jp, None, site)
            J = jp[:, da]
            e = target - d.site_xpos[site]
            d.qpos[qa] += J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(3), e)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jp, None, site)
        J = jp[:, da]
        assert np.linalg.norm(target - d.site_xpos[site]) < 1e-5
        qd = (d.qpos[qa] - q_prev) / dt
        q_prev = d.qpos[qa].copy()
        if k == 0:
            continue
        forces.append(imp.wrist_force(J, d.site_xpos[site], x0, qd))
    rms = np.sqrt(np.mean(np.square(forces), axis=0))
    assert rms[1] == pytest.approx(500.0 * 0.02 / math.sqrt(2), rel=0.1)  # the spring: 500 N/m × 2 cm
    assert rms[1] >= 50.0 * max(rms[0], rms[2])


def _measured(rig, d):
    """What the arm controller's onboard model is fed: waist and arm joint angles and the IMU's
    orientation (the plant's framequat sensor; here exact, without encoder quantisation)."""
    from leg_testbench.controllers.coman_walk import ARM_JOINTS, WAIST_JOINTS

    adr, _ = rig.sensor_adr("imu_quat")
    return ([d.qpos[rig.qpos_adr(j)] for j in WAIST_JOINTS], [d.qpos[rig.qpos_adr(j)] for j in ARM_JOINTS],
            d.sensordata[adr:adr + 4].copy())


def test_arm_kinematics_are_in_the_pelvis_origin_world_axes_frame_of_eq_5():
    """Seed §III-C: x and J of eq. (5) are taken in a frame "with the origin at the pelvis of the robot and
    oriented as the inertial base". With the floating base rolled 10° and yawed 30° (and the waist joints
    bent), the arm controller's own model, fed the joint angles and the IMU's orientation, gives the
    wrist's world offset from the pelvis, and J q̇ predicts its change (finite difference) in those axes."""
    from leg_testbench.controllers.coman_walk import ArmKinematics
    from leg_testbench.experiments.coman.rig import onboard_model

    rig = Rig(get_rig("coman"), {"mode": "3d", "arm_control": "torque"})
    m, d = rig.model, rig.data
    adr = m.jnt_qposadr[rig.joint_id("root")]
    d.qpos[adr:adr + 3] = [0.1, -0.05, 0.5]
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.radians([10.0, 0.0, 30.0]), "xyz")
    d.qpos[adr + 3:adr + 7] = quat
    for j, v in (("WaistLat", 0.05), ("WaistSag", 0.1), ("WaistYaw", -0.08)):
        d.qpos[rig.qpos_adr(j)] = v
    qadr, dadr, site = _arm(rig, "L")
    d.qpos[qadr] = np.radians([-30.0, 20.0, -90.0])
    mujoco.mj_forward(m, d)
    arms = ArmKinematics(onboard_model(rig.params))
    assert arms.model is not m and arms.data is not d  # its own model, not the plant's
    arms.update(*_measured(rig, d))
    x, jac = arms.wrist(0)
    waist = rig.body_id("Waist")
    assert x == pytest.approx(d.site_xpos[site] - d.xpos[waist], abs=1e-12)
    dq = np.radians([0.05, -0.04, 0.03])
    d.qpos[qadr] += dq
    mujoco.mj_kinematics(m, d)
    moved = d.site_xpos[site] - d.xpos[waist]
    assert moved - x == pytest.approx(jac @ dq, rel=0.01, abs=1e-6)


def test_arm_gravity_torque_is_mujocos_bias_force_at_rest():
    """The gravity compensation added to eq. (5) holds each arm's own weight: at rest it equals the
    joint-space gravity force MuJoCo's inverse dynamics gives (qfrc_bias with q̇ = 0) on the three
    controlled arm joints, in any posture, and with the trunk tilted."""
    from leg_testbench.controllers.coman_walk import ArmKinematics
    from leg_testbench.experiments.coman.rig import onboard_model

    rig = Rig(get_rig("coman"), {"mode": "3d", "arm_control": "torque"})
    m, d = rig.model, rig.data
    arms = ArmKinematics(onboard_model(rig.params))
    rng = np.random.default_rng(5)
    adr = m.jnt_qposadr[rig.joint_id("root")]
    for k in range(3):
        for side in "LR":
            qadr, _, _ = _arm(rig, side)
            d.qpos[qadr] = rng.uniform(-0.8, 0.8, 3)
        if k == 2:  # the base pitched 20° and rolled -10°
            mujoco.mju_euler2Quat(d.qpos[adr + 3:adr + 7], np.radians([-10.0, 20.0, 0.0]), "xyz")
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        arms.update(*_measured(rig, d))
        for i, side in enumerate("LR"):
            _, dadr, _ = _arm(rig, side)
            assert arms.gravity_torque(i) == pytest.approx(d.qfrc_bias[dadr], abs=1e-9)
            assert np.linalg.norm(d.qfrc_bias[dadr]) > 0.5  # the arm has weight to hold


def test_torque_driven_arm_joints_carry_the_motors_reflected_inertia():
    """arm_control=torque: ShSag, ShLat, Elbj are motors behind gears, so their joint-space inertia is the
    links' plus arm_rotor_inertia (reflected rotor inertia); ShYaw (a servo) gains nothing."""
    inertia = {}
    for rotor in (0.0, 0.1):
        rig = Rig(get_rig("coman"), {"mode": "3d", "arm_control": "torque", "arm_rotor_inertia": rotor})
        m, d = rig.model, rig.data
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        dofs = [rig.dof_adr(f"L{j}") for j in ("ShSag", "ShLat", "Elbj", "ShYaw")]
        inertia[rotor] = full[dofs, dofs]
    assert inertia[0.1][:3] - inertia[0.0][:3] == pytest.approx([0.1] * 3, abs=1e-12)
    assert inertia[0.1][3] == pytest.approx(inertia[0.0][3], abs=1e-12)
    assert inertia[0.0][2] < 0.05  # the forearm alone: the rotor more than triples the elbow's inertia
