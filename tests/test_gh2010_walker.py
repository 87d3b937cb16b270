"""GH2010 walker rig and experiment: the reference §4.2 ground model (its numba kernel against the
plain form, the contact switch that gives stance), §4.4 soft limits, the §4.5 start, the staged cost,
the default walking over seeds and its convergence in the physics step and the reflex period, the
gain routes, the muscle experiments' hanging mount (Experiment.rig_defaults), the controller slots
(``reflex``; the kinematic protocols' ``servo`` and muscle probe) and per-run state."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.controllers.reflex_geyer_herr import GHReflexParams
from leg_testbench.experiments.gh2010_walker.walker import EXPERIMENT as WALKER
from leg_testbench.experiments.gh2010_walker.walker import FOUND_FILE, TUNABLE_GAINS, reflex_params, staged_cost
from leg_testbench.experiments.gh2010_walker.rig import GH_SIGN, GHGroundContact, SoftJointLimits
from leg_testbench.experiment import prepare


@pytest.fixture(scope="module")
def walker():
    return prepare(WALKER, {}, 0, 1.0)


@pytest.mark.parametrize("name", ["muscle-isometric", "muscle-isokinetic", "vmr-step-size-study"])
def test_muscle_experiments_hang_the_walker_by_default(name):
    from leg_testbench.registry import get_experiment

    exp = get_experiment(name)
    assert prepare(exp, {}, 0, 0.01).rig.params["mount"] == "hanging"
    assert prepare(exp, {"mount": "free"}, 0, 0.01).rig.params["mount"] == "free"  # the user's --set wins


def _place(walker, z_point: float, vx: float = 0.0, vz: float = 0.0):
    """Walker in its initial pose, lowered so the left heel point is at z_point, moving at (vx, vz)."""
    rig = walker.rig
    m, d = rig.model, rig.data
    rig.reset(walker.setup.initial_qpos)
    heel = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "l_heel_pt")
    d.qpos[rig.qpos_adr("root_z")] += z_point - d.site_xpos[heel, 2]
    d.qvel[:] = 0.0
    d.qvel[m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root_x")]] = vx
    d.qvel[m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root_z")]] = vz
    mujoco.mj_forward(m, d)
    c = GHGroundContact()
    c.reset(m, d)
    return c, m, d


def test_gh_contact_normal_force_is_the_reference_spring_damper(walker):
    k_y = 80 * 9.81 / 0.01
    c, m, d = _place(walker, -0.004)
    c.point_forces(d, m)
    assert c.force[0, 1] == pytest.approx(k_y * 0.004, rel=1e-9)  # at rest: -k_y Δz
    c, m, d = _place(walker, -0.004, vz=-0.015)
    c.point_forces(d, m)
    assert c.force[0, 1] == pytest.approx(k_y * 0.004 * 1.5, rel=1e-6)  # (1 - ż/v_max), v_max = 0.03
    c, m, d = _place(walker, -0.004, vz=0.04)  # leaving faster than v_max: no force
    c.point_forces(d, m)
    assert c.force[0, 1] == 0.0
    c, m, d = _place(walker, 0.001)
    c.point_forces(d, m)
    assert not c.contact[0] and c.force[0, 1] == 0.0


def test_gh_contact_touchdown_slides_then_sticks_and_slips_past_mu_stick(walker):
    c, m, d = _place(walker, -0.004, vx=0.5)
    c.point_forces(d, m)  # touch-down step slides: F_x = -sgn(ẋ) μ_slide F_z
    assert not c.stick[0]
    assert c.force[0, 0] == pytest.approx(-0.8 * c.force[0, 1], rel=1e-6)
    c, m, d = _place(walker, -0.004, vx=0.005)  # |ẋ| < 1 cm/s: sticks, anchored here
    c.point_forces(d, m)
    assert c.stick[0]
    heel = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "l_heel_pt")
    assert c.anchor[0] == pytest.approx(d.site_xpos[heel, 0])
    c.anchor[0] -= 0.002  # 2 mm from the anchor, at rest: F_x = -k_x Δx (k_x = m g / 0.1 m)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    c.point_forces(d, m)
    assert c.stick[0] and c.force[0, 0] == pytest.approx(-80 * 9.81 / 0.1 * 0.002, rel=1e-6)
    c.anchor[0] -= 0.05  # |F_x| would exceed μ_stick F_z: this step slides (force μ_slide F_z, not
    c.point_forces(d, m)  # k_x Δx), and at rest it re-sticks at once, anchored where it is
    assert abs(c.force[0, 0]) <= 0.8 * c.force[0, 1] + 1e-9
    assert c.anchor[0] == pytest.approx(d.site_xpos[heel, 0])


def test_soft_limit_damping_enters_implicitly_with_the_reference_torque(walker):
    m, d = walker.rig.model, walker.rig.data
    walker.rig.reset(walker.setup.initial_qpos)
    lim = SoftJointLimits()
    lim.reset(m, d)
    knee = walker.rig.qpos_adr("l_knee")
    d.qpos[knee] = -math.radians(10)  # GH knee 190°: 15° past the 175° stop
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "l_knee")]
    d.qvel[dof] = -0.3  # still hyperextending
    lim.control(m, d)
    total = d.qfrc_applied[dof] - m.dof_damping[dof] * d.qvel[dof]
    phi = np.array([math.pi / 2, math.pi + math.radians(10), math.pi] * 2)
    dphi = np.zeros(6)
    dphi[1] = 0.3
    expected = GH_SIGN * lim.torque_gh(phi, dphi)[1]
    assert total == pytest.approx(expected, rel=1e-9)
    assert expected > 0  # pushes the knee back into flexion (natural convention: flexion > 0)
    m.dof_damping[:] = 0.0


def test_staged_cost_ranks_any_fall_behind_any_walker():
    falls = [staged_cost(w, 15.0, False, 1.3, 0.5) for w in (0.5, 5.0, 14.9)]
    assert falls[0] > falls[1] > falls[2] > 100.0
    walkers = [staged_cost(15.0, 15.0, True, v, e) for v, e in ((1.3, 0.5), (0.2, 14.0), (5.0, 14.0))]
    assert max(walkers) < 100.0 and walkers[0] == pytest.approx(0.5)


def test_gain_routes():
    code = GHReflexParams()
    p = {"gains": "paper", **{k: getattr(code, k) for k in TUNABLE_GAINS}}
    assert reflex_params(p) == GHReflexParams.variant("paper")
    assert reflex_params({**p, "G_VAS": 1.5}).G_VAS == 1.5  # an explicitly set gain wins over the base set
    assert set(WALKER.tunable) == set(TUNABLE_GAINS) and WALKER.cost_metric == "gh_cost"
    for k, (lo, hi) in TUNABLE_GAINS.items():
        assert lo <= getattr(code, k) <= hi, k  # bounds around the nominal set
    if FOUND_FILE.exists():
        found = reflex_params({"gains": "found", **{k: getattr(code, k) for k in TUNABLE_GAINS}})
        assert found != code


@pytest.mark.parametrize("switch", [False, True])
def test_fused_sensor_tick_equals_the_python_step(switch):
    """GeyerHerrController.step_sensors (one numba call from the sensor vector) = step(), bit for bit,
    with stance from the GRF threshold or from the contact switches (point heights)."""
    from leg_testbench.controllers.reflex_geyer_herr import GeyerHerrController

    rng = np.random.default_rng(3)
    a, b = GeyerHerrController(), GeyerHerrController()
    offset = np.array([math.pi / 2, math.pi, math.pi] * 2)
    q0 = np.radians([5.0, 5.0, 5.0, 0.0, 5.0, 40.0])
    a.reset(offset - q0)
    b.reset(offset - q0)
    # sensor vector: 6 angles, 6 rates, pitch, pitch rate, l heel, l ball, r heel, r ball GRF, then the
    # four point heights
    heights = [18, 19, 20, 21] if switch else [-1, -1, -1, -1]
    layout = np.array([0, 1, 2, 3, 4, 5, 7, 10, 12, 13, 14, 15, 16, 17, *heights], dtype=np.int64)
    phi, cmd = np.zeros(6), np.zeros(6)
    stances = set()
    for k in range(300):
        v = np.concatenate([q0 + 0.2 * np.sin(0.01 * k + np.arange(6)), rng.normal(0, 1, 6), [0.1, -0.2],
                            np.maximum(rng.normal(300, 300, 4), 0.0), 0.004 * np.sin(0.05 * k + np.arange(4))])
        b.step_sensors(layout, -1.0, offset, v, phi, cmd)
        ang = (v[:6] * -1.0) + offset
        contact = (min(v[18], v[19]) <= 0.0, min(v[20], v[21]) <= 0.0) if switch else None
        tq = a.step(ang, (-1.0 * v[7], -1.0 * v[10]), (0 + v[14] + v[15], 0 + v[16] + v[17]), v[12], v[13],
                    contact=contact)
        assert np.array_equal(phi, ang)
        assert np.array_equal(cmd, -1.0 * tq)
        stances.add(tuple(b.reflex.signals[:2]))
    assert np.array_equal(a.reflex.stim, b.reflex.stim) and np.array_equal(a.muscles.lce, b.muscles.lce)
    assert len(stances) > 1  # the stance signals did switch


def test_stance_is_the_contact_switch_not_the_grf():
    """[MDL]'s stance signal is "ball or heel at or below the ground" (reference §4.2), delayed 10 ms:
    a foot point in the ground with no force (the GH law gives none while it rises at >= v_y,max) is in
    stance; a point above it is not, whatever a GRF reading says."""
    from leg_testbench.controllers.reflex_geyer_herr import GeyerHerrController

    offset = np.array([math.pi / 2, math.pi, math.pi] * 2)
    layout = np.array([0, 1, 2, 3, 4, 5, 7, 10, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21], dtype=np.int64)
    c = GeyerHerrController()
    c.reset(offset.copy())
    phi, cmd = np.zeros(6), np.zeros(6)
    v = np.zeros(22)
    v[14:18] = [0.0, 0.0, 400.0, 400.0]  # left: no force; right: loaded
    v[18:22] = [-0.002, 0.01, 0.01, 0.01]  # left heel 2 mm in the ground; right foot above it
    for _ in range(15):  # past the 10 ms stance delay at 1 ms ticks
        c.step_sensors(layout, -1.0, offset, v, phi, cmd)
    assert tuple(c.reflex.signals[:2]) == (1.0, 0.0)


def test_the_walker_has_contact_switches_and_uses_them():
    """contact=gh: each foot point's height over the ground is a sensor (a framepos sensor of the
    point's site), the reflex slot reads them (stance_signal 'contact', the default); 'grf' keeps the
    GRF threshold."""
    pr = prepare(WALKER, {}, 0, 0.02)
    (slot,) = pr.slots
    assert {"l_heel_height", "l_ball_height", "r_heel_height", "r_ball_height"} <= set(slot.sensors)
    assert pr.controllers["reflex"].contact_switch
    assert not prepare(WALKER, {"stance_signal": "grf"}, 0, 0.02).controllers["reflex"].contact_switch
    m, d = pr.rig.model, pr.rig.data
    pr.rig.reset(pr.setup.initial_qpos)
    d.qpos[pr.rig.qpos_adr("root_z")] -= 0.003
    mujoco.mj_forward(m, d)
    for c in ("l_heel", "r_ball"):
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{c}_pt")
        adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{c}_pos")]
        assert d.sensordata[adr + 2] == d.site_xpos[site, 2]
    assert d.sensordata[m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "l_heel_pos")] + 2] < 0


def test_the_stance_foot_starts_flat_with_the_trunk_leaning_5_degrees():
    """Reference §4.5 / [MDL] "Left Ball IC": the chain is rooted at the left ball with no initial
    rotation (segments drawn along x), so the stance foot starts horizontal on the ground and, with
    ankle 85°, knee 175°, hip 175°, the HAT leans 5° forward."""
    pr = prepare(WALKER, {}, 0, 0.01)
    pose = pr.setup.initial_qpos
    assert math.degrees(pose["root_pitch"]) == pytest.approx(5.0, abs=1e-9)
    m, d = pr.rig.model, pr.rig.data
    pr.rig.reset(pose)
    mujoco.mj_kinematics(m, d)
    z = [d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"l_{c}_pt"), 2] for c in ("heel", "ball")]
    assert z == pytest.approx([0.0, 0.0], abs=1e-12)


def test_the_seed_moves_the_start_only_with_initial_perturbation():
    """The rig has no noise: a seed changes nothing unless initial_perturbation is set; then each seed
    draws its own perturbation of that size."""
    base = prepare(WALKER, {}, 0, 0.01).setup.initial_qpos
    assert prepare(WALKER, {}, 1, 0.01).setup.initial_qpos == base
    a = prepare(WALKER, {"initial_perturbation": 1e-9}, 1, 0.01).setup.initial_qpos
    b = prepare(WALKER, {"initial_perturbation": 1e-9}, 2, 0.01).setup.initial_qpos
    da, db = (np.array([q[k] - base[k] for k in base]) for q in (a, b))
    assert 0 < np.max(np.abs(da)) < 1e-8 and not np.array_equal(da, db)


def _random_contact_state(walker, rng):
    rig = walker.rig
    m, d = rig.model, rig.data
    rig.reset(walker.setup.initial_qpos)
    d.qpos[:] += rng.normal(0.0, 0.05, m.nq)
    d.qpos[rig.qpos_adr("root_z")] += rng.uniform(-0.03, 0.01)  # some points in the ground, some above
    d.qvel[:] = rng.normal(0.0, 0.5, m.nv)
    mujoco.mj_forward(m, d)


@pytest.mark.parametrize("ground", ["floor", "treadmill"])
def test_point_forces_kernel_equals_the_reference(ground):
    """GHGroundContact.point_forces (numba, over preallocated arrays) = point_forces_reference (plain
    Python with mj_objectVelocity) within 1e-12 on random states and friction states; and control()
    writes F − b ẋ and b for every point actuator."""
    pr = prepare(WALKER, {"ground": ground}, 0, 0.01)
    m, d = pr.rig.model, pr.rig.data
    tm = next((x for x in pr.rig.devices if type(x).__name__ == "Treadmill"), None)
    rng = np.random.default_rng(11)
    for _ in range(200):
        _random_contact_state(pr, rng)
        if tm is not None:  # belt at speed, moved on by up to 0.5 m
            tm.reset(m, d)
            d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "belt")]] += rng.uniform(-0.5, 0.5)
            mujoco.mj_forward(m, d)
        a, b = GHGroundContact(treadmill=tm), GHGroundContact(treadmill=tm)
        a.reset(m, d)
        b.reset(m, d)
        st = rng.random((4, 3))
        for c in (a, b):
            c.contact[:] = st[:, 0] > 0.5
            c.stick[:] = st[:, 1] > 0.5
            c.anchor[:] = d.site_xpos[c._pts, 0] + 0.01 * (st[:, 2] - 0.5)
            c.xd_prev[:] = np.where(st[:, 2] > 0.3, 0.02 * (st[:, 2] - 0.6), 0.0)
        a.point_forces(d, m)
        b.point_forces_reference(d, m)
        for k in ("force", "vel", "dfdv", "anchor", "xd_prev"):
            assert np.allclose(getattr(a, k), getattr(b, k), rtol=0.0, atol=1e-12), k
        assert np.array_equal(a.contact, b.contact) and np.array_equal(a.stick, b.stick)
    # control(): the same forces (state from the start), then ctrl = F − b ẋ, bias b
    c = GHGroundContact(treadmill=tm)
    c.reset(m, d)
    c.control(m, d)
    acts = c.owned_actuators(m)
    for i in range(4):
        for ax in range(2):
            aid = acts[2 * i + ax]
            assert m.actuator_biasprm[aid, 2] == c.dfdv[i, ax]
            assert d.ctrl[aid] + c.dfdv[i, ax] * c.vel[i, ax] == pytest.approx(c.force[i, ax], abs=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_default_walks_10_s_over_seeds(seed):
    """The default gh2010-walker (Geyer's nominal gains, reference §4.2 contact switch, 0.05 ms physics
    step and reflex period) walks 10 s without falling from starts perturbed by 1e-9 (walking is
    chaotic: one trajectory's outcome is not a claim), at the ≈ 1.3 m/s of Geyer & Herr (2010) and
    its §4.5 start (it settles at 1.35 m/s, stride 1.07 s; see the model card). Under the former
    1 ms reflex period and 0.25 ms step it walked at 1.08 m/s, stride 1.38 s."""
    import leg_testbench as lt

    run = lt.run("gh2010-walker", duration=10.0, seed=seed, overrides={"initial_perturbation": 1e-9})
    mt = run.metrics
    assert run.status == "ok" and mt["fell"] is False
    assert mt["walk_time_s"] == pytest.approx(10.0, abs=2e-3)
    assert 1.25 < mt["mean_speed_m_s"] < 1.45
    assert 1.0 < mt["stride_time_s"] < 1.15


def _walk_10_s(**overrides):
    import leg_testbench as lt

    run = lt.run("gh2010-walker", duration=10.0, seed=0, overrides={"initial_perturbation": 1e-9, **overrides})
    assert run.status == "ok" and run.metrics["fell"] is False
    return run.metrics["mean_speed_m_s"], run.metrics["stride_time_s"]


def test_the_default_gait_is_converged_in_the_step_and_the_reflex_period():
    """[MDL] integrates the muscles with the body (ode15s); the port holds the muscles' joint angles and
    torques over the reflex period. The default (0.05 ms both) walks as at half the step and period
    (speed within 0.01 m/s, stride within 0.01 s), where COMAN's 1 ms period with 4 muscle substeps
    on the former 0.25 ms step walks more than 0.15 m/s slower (1.08 against 1.35 m/s, 30 s)."""
    v, stride = _walk_10_s()
    v_half, stride_half = _walk_10_s(timestep=2.5e-5, control_period=2.5e-5)
    v_coarse, _ = _walk_10_s(timestep=2.5e-4, control_period=1e-3, substeps=4)
    assert abs(v - v_half) < 0.01 and abs(stride - stride_half) < 0.01
    assert v - v_coarse > 0.15


def test_the_reflex_period_is_a_whole_number_of_physics_steps():
    from leg_testbench.errors import BadInput
    from leg_testbench.experiments.gh2010_walker.walker import reflex_period

    assert reflex_period(5e-5, 5e-5) == 5e-5
    assert reflex_period(1e-3, 2.5e-4) == pytest.approx(1e-3, rel=1e-12)
    assert reflex_period(5e-5, 5e-4) == 5e-4  # below the step (the hanging mount's 0.5 ms): the step
    with pytest.raises(BadInput, match="multiple"):
        reflex_period(1.2e-4, 5e-5)
    (slot,) = prepare(WALKER, {}, 0, 0.01).slots
    assert slot.period == pytest.approx(5e-5)
    (slot,) = prepare(WALKER, {"control_period": 1e-3, "timestep": 2.5e-4}, 0, 0.01).slots
    assert slot.period == pytest.approx(1e-3)


def test_touchdowns_ignore_contact_chatter():
    from leg_testbench.experiments.gh2010_walker.walker import touchdowns

    t = np.arange(0, 3.0, 0.001)
    grf = np.zeros_like(t)
    for t0 in (0.2, 1.4):  # stances of 0.7 s with chatter at both ends, swing 0.5 s
        w = (t >= t0) & (t < t0 + 0.7)
        grf[w] = 600.0
        for c in (t0 + 0.003, t0 + 0.006, t0 + 0.69, t0 + 0.705):  # 1 ms drop-outs / a tap after lift-off
            grf[np.abs(t - c) < 0.0005] = 0.0 if c < t0 + 0.7 else 50.0
    td = touchdowns(t, grf, 10.0)
    assert np.allclose(td, [0.2, 1.4], atol=1.5e-3)


def test_gh_contact_on_the_treadmill_is_relative_to_the_belt():
    """A foot at rest in the world on a belt running at 1.3 m/s slips forward relative to the belt:
    the belt drags it towards −x (F_x = −μ_slide F_z), and the reaction loads the belt."""
    pr = prepare(WALKER, {"ground": "treadmill"}, 0, 0.01)
    m, d = pr.rig.model, pr.rig.data
    devices = {type(x).__name__: x for x in pr.rig.devices}
    tm, c = devices["Treadmill"], devices["GHGroundContact"]
    pr.rig.reset(pr.setup.initial_qpos)
    heel = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "l_heel_pt")
    d.qpos[pr.rig.qpos_adr("root_z")] -= d.site_xpos[heel, 2] + 0.004
    mujoco.mj_forward(m, d)
    tm.reset(m, d)  # belt at speed
    mujoco.mj_forward(m, d)
    c.reset(m, d)
    c.control(m, d)
    assert c.vel[0, 0] == pytest.approx(1.3, rel=1e-6)  # relative slip speed
    assert c.force[0, 1] == pytest.approx(80 * 9.81 / 0.01 * 0.004, rel=1e-6)
    assert c.force[0, 0] == pytest.approx(-0.8 * c.force[0, 1], rel=1e-9)
    mujoco.mj_forward(m, d)
    belt_dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "belt")]
    ax = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "l_heel_fx")
    moment = np.zeros(m.nv)
    mujoco.mju_sparse2dense(moment.reshape(1, -1), d.actuator_moment[d.moment_rowadr[ax]:][:d.moment_rownnz[ax]],
                            d.moment_rownnz[ax:ax + 1], d.moment_rowadr[ax:ax + 1] * 0,
                            d.moment_colind[d.moment_rowadr[ax]:][:d.moment_rownnz[ax]])
    assert moment[belt_dof] == pytest.approx(-1.0)  # the x force acts on the belt with the opposite sign


def test_the_controller_module_uses_the_rig_conventions():
    """controllers/gh2010_walker.py carries its own copy of the GH convention: it must be the rig's."""
    from leg_testbench.controllers import gh2010_walker as ctl
    from leg_testbench.experiments.gh2010_walker import rig

    assert ctl.JOINTS == rig.JOINTS and ctl.GH_SIGN == rig.GH_SIGN
    assert np.array_equal(ctl.GH_OFFSET, rig.to_gh(np.zeros(6)))


@pytest.mark.parametrize("overrides, grf, trunk", [({}, ("l_heel_grf", "l_ball_grf", "r_heel_grf", "r_ball_grf"), True),
                                                   ({"contact": "mujoco"}, ("l_grf", "r_grf"), True),
                                                   ({"mount": "hanging"}, ("l_heel_grf", "r_ball_grf"), False)])
def test_the_reflex_slot_follows_the_contact_model_and_the_mount(overrides, grf, trunk):
    pr = prepare(WALKER, overrides, 0, 0.02)
    (slot,) = pr.slots
    assert slot.name == "reflex" and slot.actuators == ("l_ankle", "l_knee", "l_hip", "r_ankle", "r_knee", "r_hip")
    assert set(grf) <= set(slot.sensors) and ("trunk_pitch" in slot.sensors) == trunk
    assert "l_hip_velocity" not in slot.sensors  # the law reads the knee rates only
    result = pr.runner().run(0.02, pr.setup.initial_qpos)
    assert result.status == "ok" and np.all(np.isfinite(result.trace["commands/l_knee"]))


def test_two_runs_in_one_process_keep_their_own_fall_time():
    """metrics() reads the fall time of its own run (Setup.state), not the last setup()'s."""
    weak_vasti = {"G_VAS": 0.6, "S0_VAS": 0.0}  # the stance knee buckles in the first step (0.39 s)
    falls = prepare(WALKER, weak_vasti, 0, 1.0)
    short = prepare(WALKER, {}, 0, 0.3)
    a = falls.runner().run(1.0, falls.setup.initial_qpos)
    b = short.runner().run(0.3, short.setup.initial_qpos)
    ma, mb = falls.metrics(a), short.metrics(b)
    assert ma["fell"] and 0.2 < ma["walk_time_s"] < 0.6
    # its own walk: the trace's last tick, one reflex period before the 0.3 s end
    assert not mb["fell"] and mb["walk_time_s"] == pytest.approx(0.3 - short.controller.period, abs=1e-6)


def test_effort_comes_from_the_stimulations_a_controller_reports():
    """A controller that reports no stimulations (zero torques here) has no effort; its fall is still
    scored; the shipped controller's effort is the mean of Σ S² over its 14 stimulations."""
    import leg_testbench as lt

    class Limp:
        def __init__(self, ctx):
            self.period, self.names = ctx.period, [a.name for a in ctx.io.actuators]

        def reset(self, io):
            pass

        def step(self, t, y):
            return {n: 0.0 for n in self.names}

        def signals(self):
            return {}

    limp = lt.run("gh2010-walker", controller=Limp, duration=1.0)
    assert limp.status == "safety_stop" and limp.metrics["effort"] is None
    assert limp.metrics["gh_cost"] == pytest.approx(100.0 + 10.0 * (1.0 - limp.metrics["walk_time_s"]))
    shipped = lt.run("gh2010-walker", duration=0.3)
    stim = np.column_stack([shipped.trace[f"controller/stim_{s}_{m}"] for s in "lr"
                            for m in ("SOL", "TA", "GAS", "VAS", "HAM", "GLU", "HFL")])
    assert shipped.metrics["effort"] == pytest.approx(float(np.mean(np.sum(stim ** 2, axis=1))), rel=1e-12)


def test_the_kinematic_muscle_probe_is_the_muscle_set_on_the_prescribed_inputs():
    """muscle-isometric's figures (probes/...) are the VMR set stepped on q(t), u(t) at the control
    rate, whatever the servo slot does; the servo reads the prescribed angles as inputs."""
    import leg_testbench as lt
    from leg_testbench.experiments.gh2010_walker.muscle_isometric import isometric_inputs
    from leg_testbench.muscles import VMRMuscles, vmr_leg_muscles

    run = lt.run("muscle-isometric", duration=0.75)
    tr = run.trace
    params = vmr_leg_muscles()
    q_fun, u_fun = isometric_inputs(params.names)
    muscles = VMRMuscles(params)
    for k, t in enumerate(tr["time"]):
        q, u = q_fun(t), u_fun(t)
        if k == 0:
            muscles.reset(q, activation=float(u.min()))
        torque = muscles.step(q, u, 1e-3, 5)
        assert tr["probes/torque_knee"][k] == torque[1] and tr["probes/force_VAS"][k] == muscles.force[0]
    assert run.metrics["VAS_knee_torque_nm"] < -100.0
    info = lt.describe("muscle-isometric")
    (servo,) = info["slots"]
    assert {"reference/l_hip", "reference/l_knee", "reference/l_ankle"} <= {s["name"] for s in servo["sensors"]}
    assert sorted(a["name"] for a in servo["actuators"]) == ["l_ankle", "l_hip", "l_knee"]


def test_the_step_size_study_belongs_to_its_run():
    """vmr-step-size-study keeps the offline study of a run in that run's Setup.state (plots reuse it)."""
    from leg_testbench.registry import get_experiment

    exp = get_experiment("vmr-step-size-study")
    a = prepare(exp, {"study_duration_s": 1.0, "stride_s": 1.0}, 0, 0.01)
    b = prepare(exp, {"study_duration_s": 1.0, "stride_s": 1.3}, 0, 0.01)
    ma = a.metrics(a.runner().run(0.01))
    mb = b.metrics(b.runner().run(0.01))
    assert ma["peak_knee_torque_nm"] != mb["peak_knee_torque_nm"]
    assert a.setup.state["study"]["peak_torque_nm"][1] == ma["peak_knee_torque_nm"]
