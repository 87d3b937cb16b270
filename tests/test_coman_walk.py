"""coman-walk: the scaled Geyer–Herr controller's conventions on COMAN, the extra TA stimulation, the
trunk signal from the IMU, the staged objective, the metabolic model, the bump schedule, and the
smoke test of the shipped parameter set (issue 8)."""

import json
import math

import mujoco
import numpy as np
import pytest

from leg_testbench.controllers.coman_reflex import (FAST_TWITCH_PCT, TA, ComanReflex, coman_scale, muscle_masses, to_gh,
                                      trunk_pitch, umberger_power)
from leg_testbench.controllers.reflex_geyer_herr import GHReflexParams
from leg_testbench.experiments.coman.walk import EXPERIMENT as WALK
from leg_testbench.experiments.coman.walk import LEG_LENGTH, SHIPPED_FILE, staged_cost
from leg_testbench.control import SignalFrame
from leg_testbench.experiment import prepare
from leg_testbench.muscles.gh import gh_control_step
from leg_testbench.slots import slot_io


def test_gh_initial_posture_maps_to_the_reference_inner_angles():
    # reference §4.5 (GH inner angles): stance 85/175/175 deg, swing 90/175/140 deg; COMAN signs of
    # seed Fig. 1: ankle dorsiflexion < 0, knee flexion > 0, hip flexion < 0
    q = np.radians([-5.0, 5.0, -5.0, 0.0, 5.0, -40.0])
    assert np.degrees(to_gh(q)) == pytest.approx([85, 175, 175, 90, 175, 140])


@pytest.mark.parametrize("muscle, joint, sign", [("SOL", 0, +1), ("VAS", 1, -1), ("GLU", 2, +1), ("TA", 0, -1),
                                                 ("HFL", 2, -1)])
def test_each_muscle_pulls_the_coman_joint_its_way(muscle, joint, sign):
    """SOL plantarflexes (COMAN ankle torque > 0), VAS extends the knee (< 0), GLU extends the hip (> 0),
    TA dorsiflexes, HFL flexes the hip, through the SIGN/OFFSET conversion of ComanReflex."""
    s = coman_scale(LEG_LENGTH, 30.86)
    law = ComanReflex(GHReflexParams(), s, 177.0)
    q = np.radians([-5.0, 20.0, -20.0] * 2)
    law.reset(q)
    m = law.law.muscles
    stim = np.full(14, 0.01)
    stim[m.params.index(f"l_{muscle}")] = 1.0
    phi = to_gh(q)
    for _ in range(200):  # 0.2 s of full stimulation, angles held
        gh_control_step(m.P, m.C, m.G, phi, stim, m.lce, m.act, 0.00025, 4, m.force, m.lmtu, m.arms, m.torque)
    tau = np.array([1, -1, 1, 1, -1, 1]) * m.torque
    assert sign * tau[joint] > 0.5  # [N m]


def test_scaling_factors_of_coman():
    s = coman_scale(LEG_LENGTH, 30.86)
    assert s.length == pytest.approx(0.5168)
    assert s.time == pytest.approx(math.sqrt(0.5168))
    assert s.torque == pytest.approx(30.86 / 80.0 * 0.5168)
    law = ComanReflex(GHReflexParams(), s, 177.0)
    # neural delays 20/10/5 ms x lambda_T = 14.4/7.2/3.6 ms -> 14, 7, 4 ticks of 1 ms
    assert sorted(set(law.law.reflex.delays.tolist())) == [4, 7, 14]
    assert law.law.muscles.P[0, 0] == pytest.approx(4000.0 * 30.86 / 80.0)  # SOL F_max x lambda_M


def _prepared(**over):
    return prepare(WALK, over, 0, 1.0)


def _frame(pr, qpos: dict, qvel: dict):
    """The legs slot's controller, reset, and its frame of y (its sensors and the posture inputs) in
    this state."""
    rig = pr.rig
    rig.reset(qpos)
    for j, v in qvel.items():
        rig.data.qvel[rig.dof_adr(j)] = v
    mujoco.mj_forward(rig.model, rig.data)
    runner = pr.runner()
    pr.sensors.reset(rig.data)
    f = SignalFrame(runner.frame.names)
    start = len(pr.sensors.names)
    pr.sensors.read(rig.data, f.values[:start])
    for source in pr.setup.inputs:
        source.read(0.0, rig.data, f.values[start:start + len(source.infos)])
        start += len(source.infos)
    legs = pr.slots[0]
    assert legs.name == "legs"
    io = slot_io(runner.io, legs)
    ctl = pr.controllers["legs"]
    ctl.reset(io)
    return ctl, f.values[[runner.frame.index[s.name] for s in io.sensors]]


def test_trunk_pitch_is_the_imu_waist_pitch_plus_the_waist_joint():
    pr = _prepared()
    ctl, v = _frame(pr, {"root_pitch": 0.3, "WaistSag": 0.1}, {"root_pitch": 0.5})
    L = ctl.layout
    theta, rate = trunk_pitch(v, L[10], L[11], ctl.law.r_rel, L[12], L[13])
    assert theta == pytest.approx(0.4, abs=2e-4)  # encoder quantisation of WaistSag
    assert rate == pytest.approx(0.5, abs=1e-9)  # the gyro about the waist's y axis


def test_extra_ta_stimulation_on_a_swing_leg():
    """S_TA+ = 4 (phi_a + 0.1) on a swing leg (seed §III-B): both legs unloaded, ankles plantarflexed 0.1 rad."""
    out = {}
    for extra in (False, True):
        pr = prepare(WALK, {"ta_extra": extra}, 0, 1.0)
        ctl, v = _frame(pr, {"LAnkSag": 0.1, "RAnkSag": 0.1}, {})
        ctl.law.reset(v[ctl._iq])
        ctl.law.step(ctl.layout, v)
        out[extra] = ctl.law.law.reflex.stim.copy()
    assert out[True][TA] == pytest.approx(min(out[False][TA] + 4.0 * (0.1 + 0.1), 1.0), abs=2e-3)
    assert out[True][7 + TA] == pytest.approx(min(out[False][7 + TA] + 0.8, 1.0), abs=2e-3)


@pytest.mark.parametrize("q_knee, qd_knee, active", [(-0.15, -0.5, True), (0.35, -0.5, False)])
def test_gh_soft_limit_of_the_knee_in_the_virtual_model(q_knee, qd_knee, active):
    """Beyond GH's 175 deg knee (COMAN 5 deg flexion) and moving into hyperextension, the controller adds
    M = -c (phi - 175 deg)(1 + dphi/w_max) (reference geyer_herr_2010.md §4.4), c = 0.3 N m/deg x
    lambda_M lambda_L, w_max = 1 deg/s / lambda_T; inside the range it adds nothing."""
    cmd = {}
    for soft in (False, True):
        pr = prepare(WALK, {"soft_limits": soft}, 0, 1.0)
        ctl, v = _frame(pr, {"LKneeSag": q_knee, "RKneeSag": 0.35}, {"LKneeSag": qd_knee})
        ctl.law.reset(v[ctl._iq])
        cmd[soft] = ctl.law.step(ctl.layout, v).copy()
    s = ctl.law.scale
    c, w = 0.3 / math.radians(1.0) * s.mass * s.length, math.radians(1.0) / s.time
    phi, dphi = math.pi - v[ctl._iq[1]], -v[ctl._iv[1]]
    expected = c * (phi - math.radians(175.0)) * (1.0 + dphi / w) if active else 0.0  # COMAN sign: flexion > 0
    assert cmd[True][1] - cmd[False][1] == pytest.approx(expected, rel=1e-6, abs=1e-9)
    if active:
        assert expected > 0.5  # [N m], a flexing torque against the hyperextension
    assert cmd[True][[0, 2, 3, 4, 5]] == pytest.approx(cmd[False][[0, 2, 3, 4, 5]])


def test_staged_cost_orders_the_stages_and_follows_eq_6():
    fall_late = staged_cost(59.0, 60.0, False, 0.5, 0.0)
    walker_slow = staged_cost(60.0, 60.0, True, 0.1, 0.0)
    walker_on = staged_cost(60.0, 60.0, True, 0.52, 50.0)
    assert staged_cost(10.0, 60.0, False, 0.0, 0.0) > fall_late > walker_slow > walker_on
    assert walker_slow == pytest.approx(2.0 - math.exp(-20.0 * 0.4 ** 2))  # f = exp(-beta (x - x_des)^2)
    assert walker_on == pytest.approx(1.0 - math.exp(-1e-4 * 50.0 ** 2))
    assert staged_cost(60.0, 60.0, True, 0.5, 150.0) > staged_cost(60.0, 60.0, True, 0.5, 100.0)  # energy has a gradient
    assert staged_cost(60.0, 60.0, True, 0.56, 0.0) > 1.0  # outside the 0.05 m/s band: speed stage
    # the knee term (issue 18, not in the seed): off by default; within the band it changes nothing;
    # outside it raises the cost, and a knee on the stop never reaches the speed stage's costs
    assert staged_cost(60.0, 60.0, True, 0.5, 100.0, knee_deg=-11.6) == staged_cost(60.0, 60.0, True, 0.5, 100.0)
    on = dict(beta_knee=0.05, knee_band_deg=5.0)
    assert staged_cost(60.0, 60.0, True, 0.5, 100.0, knee_deg=-4.0, **on) == staged_cost(60.0, 60.0, True, 0.5, 100.0)
    assert staged_cost(60.0, 60.0, True, 0.5, 100.0, knee_deg=-11.6, **on) == pytest.approx(
        1.0 - math.exp(-1e-4 * 100.0 ** 2) * math.exp(-0.05 * 6.6 ** 2))
    assert staged_cost(60.0, 60.0, True, 0.5, 100.0, knee_deg=-8.0, **on) < staged_cost(
        60.0, 60.0, True, 0.5, 100.0, knee_deg=-11.6, **on) < 1.0


def test_umberger_isometric_full_activation_is_the_maintenance_heat():
    """Isometric at l_opt, u = a = 1: Ė = (1.28 FT + 25) · 1.5 W/kg per muscle (Umberger 2003), no work."""
    s = coman_scale(LEG_LENGTH, 30.86)
    law = ComanReflex(GHReflexParams(), s, 177.0)
    m = law.law.muscles
    lce = m.P[:, 2].copy()
    ones = np.ones(14)
    mass = muscle_masses(m.P)
    p = umberger_power(m.P, m.C, lce, lce, ones, ones, np.zeros(14), 1e-3, FAST_TWITCH_PCT, mass)
    assert p == pytest.approx(float(np.sum((1.28 * FAST_TWITCH_PCT + 25.0) * 1.5 * mass)))


def test_bumps_rise_from_zero_to_two_cm_over_a_campaign():
    assert WALK.campaign_overrides(0, 40, {})["bump_height_m"] == 0.0
    assert WALK.campaign_overrides(39, 40, {})["bump_height_m"] == pytest.approx(0.02)
    assert "bump_height_m" not in WALK.campaign_overrides(5, 40, {"bump_height_m": 0.01})


def test_each_generation_draws_a_new_torque_noise_realisation():
    assert [WALK.campaign_overrides(g, 40, {})["noise_seed_offset"] for g in (0, 1, 7)] == [0, 1, 7]
    assert "noise_seed_offset" not in WALK.campaign_overrides(3, 40, {"noise_seed_offset": 0})
    seeds = [prepare(WALK, {"noise_seed_offset": k}, 2, 1.0) for k in (0, 5)]
    from leg_testbench.experiments.coman.rig import sea_device
    assert [sea_device(pr.rig).seed for pr in seeds] == [2, 7]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shipped_parameters_walk_10_s_planar_forward_on_the_belt(seed):
    """Smoke test (issue 8): the shipped set (models/coman/coman_walk_params.json), 10 s planar, on each
    of seeds 0-2 (measured: 13 steps, 5.6-5.8 m; the same with the start perturbed by 1e-9)."""
    pr = prepare(WALK, {}, seed, 10.0)
    shipped = json.loads(SHIPPED_FILE.read_text())["params"]
    assert {k: pr.params[k] for k in shipped} == pytest.approx(shipped)  # the defaults are the shipped set
    result = pr.runner().run(10.0, pr.setup.initial_qpos)
    m = pr.metrics(result)
    assert not m["fell"]
    assert m["distance_m"] > 0.5  # forward in the belt frame
    # the mean over whole stances lies between the stances' least flexion and the swing's most
    assert m["knee_stance_min_deg"] <= m["knee_stance_mean_deg"] < m["swing_knee_max_deg"]


@pytest.mark.parametrize("seed, perturbation", [(0, 0.0), (1, 0.0), (2, 1e-9)])
def test_shipped_planar_set_walks_at_the_seeds_speed_with_its_stance_knee_near_straight(seed, perturbation):
    """Issue 18: the default set walks at 0.5 +- 0.05 m/s over the belt (seed 001's target) with the mean
    stance knee within 5 deg of 0 (measured over 60 s on noise seeds 0-9, also perturbed: 0.497-0.540 m/s,
    -4.6 to -4.8 deg; models/coman/coman_walk_params.json's validation). 20 s here, 3 seeds."""
    pr = prepare(WALK, {"initial_perturbation": perturbation}, seed, 20.0)
    m = pr.metrics(pr.runner().run(20.0, pr.setup.initial_qpos))
    assert not m["fell"] and m["steps"] >= 15
    assert 0.45 <= m["mean_speed_m_s"] <= 0.55, m["mean_speed_m_s"]
    assert abs(m["knee_stance_mean_deg"]) <= 5.0, m["knee_stance_mean_deg"]


def test_mode_3d_brings_the_shipped_3d_set_the_operator_and_torque_arms():
    """``--set mode=3d`` alone runs the shipped 3d set (models/coman/coman_walk_params_3d.json) with the
    operator at the wrists and torque-driven arms (a planar set does not walk in 3d); what the user sets
    still wins; planar runs keep the planar set."""
    from leg_testbench.experiment import experiment_params
    from leg_testbench.experiments.coman.walk import MODELS

    shipped_3d = json.loads((MODELS / "coman" / "coman_walk_params_3d.json").read_text())["params"]
    p = experiment_params(WALK, {"mode": "3d"})
    assert {k: p[k] for k in shipped_3d} == shipped_3d
    assert p["operator"] and p["arm_control"] == "torque" and p["operator_model"] == "active"
    mine = experiment_params(WALK, {"mode": "3d", "G_VAS": 1.0, "operator": False})
    assert mine["G_VAS"] == 1.0 and not mine["operator"] and mine["G_SOL"] == shipped_3d["G_SOL"]
    planar = experiment_params(WALK, {})
    shipped = json.loads(SHIPPED_FILE.read_text())["params"]
    assert {k: planar[k] for k in shipped} == pytest.approx(shipped) and not planar["operator"]
    pr = prepare(WALK, {"mode": "3d"}, 0, 0.1)  # the rig and the arms' slot follow (eq. 5 impedance)
    assert pr.rig.params["arm_control"] == "torque" and pr.params["G_GLU"] == shipped_3d["G_GLU"]
    from leg_testbench.optimize.campaign import campaign_config

    config = campaign_config(WALK, optimizer="pso", population=4, generations=1, fixed={"mode": "3d"})
    assert config.initial == {k: v for k, v in shipped_3d.items() if k in WALK.tunable}  # a 3d campaign starts there


@pytest.mark.parametrize("balance", [0.0, 1.5])
def test_operator_springs_pull_the_wrists_back_and_the_hands_follow_the_waist_drift(balance):
    """Operator (seed §IV-A): a spring k in world y at each wrist to the hand. The hands rest at the
    wrists' initial y; with balance g they move by −g δ when the waist drifts δ sideways, so a rigid
    drift δ of the whole robot is pulled back by k δ (1 + g) at each wrist."""
    from leg_testbench.experiments.coman.walk import Operator

    pr = prepare(WALK, {"mode": "3d", "operator": True, "arm_control": "torque"}, 0, 1.0)
    rig = pr.rig
    m, d = rig.model, rig.data
    mujoco.mj_resetData(m, d)
    adr = m.jnt_qposadr[rig.joint_id("root")]
    d.qpos[adr + 2] = 0.6
    op = Operator(rig, stiffness=400.0, damping=30.0, balance=balance)
    op.reset(m, d)
    drift = 0.02
    d.qpos[adr + 1] += drift
    mujoco.mj_forward(m, d)
    op.control(m, d)
    assert op.force == pytest.approx([-400.0 * drift * (1 + balance)] * 2, rel=1e-9)
    for b in op.bodies:  # applied in world y only
        assert d.xfrc_applied[b, 1] == pytest.approx(-400.0 * drift * (1 + balance))
        assert d.xfrc_applied[b, 0] == d.xfrc_applied[b, 2] == 0.0


def test_flat_foot_slip_counts_only_flat_loaded_feet():
    """The slip metric: |sole speed over the belt| while a foot is flat and loaded. A foot rolling over its
    toes (pitch changing) or unloaded moves over the belt without slipping and must not count."""
    from leg_testbench.experiments.coman.walk import flat_foot_slip

    t = np.arange(0.0, 2.0, 0.001)
    flat = t < 1.0
    tr = {"probes/l_foot_pitch": np.where(flat, 0.0, 0.8 * (t - 1.0)),  # flat, then rolling at 0.8 rad/s
          "probes/r_foot_pitch": np.zeros_like(t),
          "sensors/l_ft_fz": np.full_like(t, 200.0),
          "sensors/r_ft_fz": np.where(flat, 0.0, 200.0),  # swinging, then loaded
          "probes/l_sole_over_belt": np.where(flat, 0.004, 0.3),  # creeps 4 mm/s flat; rolls fast
          "probes/r_sole_over_belt": np.where(flat, 0.5, -0.004)}  # swings fast; creeps back 4 mm/s loaded
    assert flat_foot_slip(t, tr, np.ones_like(t, dtype=bool), 100.0) == pytest.approx(0.004)
    assert math.isnan(flat_foot_slip(t, tr, np.zeros_like(t, dtype=bool), 100.0))


def test_bumps_can_grow_during_a_run():
    """The other reading of seed §III-D ("their height linearly increases from 0 cm to 2 cm"): with
    bump_ramp_s the bumps placed at time t protrude bump_height_m × t / ramp, up to bump_height_m."""
    from leg_testbench.experiments.coman.walk import BumpPlacer

    pr = prepare(WALK, {"bump_height_m": 0.02, "bump_ramp_s": 60.0}, 0, 1.0)
    bumps = next(d for d in pr.setup.devices if isinstance(d, BumpPlacer))
    assert [bumps.height_at(t) for t in (0.0, 15.0, 30.0, 60.0, 90.0)] == pytest.approx([0.0, 0.005, 0.01, 0.02, 0.02])
    flat = next(d for d in prepare(WALK, {"bump_height_m": 0.02}, 0, 1.0).setup.devices if isinstance(d, BumpPlacer))
    assert flat.height_at(0.0) == flat.height_at(50.0) == 0.02


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_3d_set_walks_with_the_operator_and_the_arm_force_is_lateral(seed):
    """The passive operator's 3d set (models/coman/coman_walk_params_3d_passive.json: mode=3d, operator, arm
    impedance; optimised under the passive operator) takes steps for 8 s on the belt without falling on
    each of seeds 0-2 (it falls after 11-14 s), and the left
    arm's impedance force is mostly lateral (seed Fig. 4: "two orders of magnitude"; here 53-60 over
    these 8 s, also with the start perturbed by 1e-9). The sagittal part is the joint damping's, so it
    grows when the arms swing about their joints: without the motors' reflected inertia
    (arm_rotor_inertia=0, free links) the ratio falls below half (seed 0: 12)."""
    from leg_testbench.experiments.coman.walk import MODELS

    params = json.loads((MODELS / "coman" / "coman_walk_params_3d_passive.json").read_text())["params"]
    ratio = {}
    for rotor in ((0.1, 0.0) if seed == 0 else (0.1,)):
        # the operator the set was optimised with: the passive one (the active one: test below)
        pr = prepare(WALK, {**params, "arm_rotor_inertia": rotor, "operator_model": "passive"}, seed, 8.0)
        assert pr.rig.params["mode"] == "3d" and pr.params["operator"]
        result = pr.runner().run(8.0, pr.setup.initial_qpos)
        m = pr.metrics(result)
        assert not m["fell"] and m["steps"] >= 8
        assert m["distance_m"] > 2.0  # forward in the belt frame
        assert m["arm_force_rms_l_n"]["y"] > 10.0  # the operator balances through the arms
        ratio[rotor] = m["arm_lateral_to_sagittal"]
    assert ratio[0.1] >= 20.0
    if 0.0 in ratio:
        assert ratio[0.0] < 0.5 * ratio[0.1]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_3d_set_outwalks_the_passive_operators_set_under_the_active_operator(seed):
    """Issue 18: `--set mode=3d` (the shipped 3d set, optimised under the active operator) walks 8 s
    without falling on each of seeds 0-2 (measured 40 s runs, seeds 0-4, also with the start perturbed
    by 1e-9: 9-14 steps, falls after 9.4-14.0 s; the seed's robot: 50 steps), while the set optimised
    under the passive operator falls within 8 s under the active one (at 6.3 s on seeds 0-2)."""
    from leg_testbench.experiments.coman.walk import MODELS

    pr = prepare(WALK, {"mode": "3d"}, seed, 8.0)
    assert pr.params["operator"] and pr.params["operator_model"] == "active"
    m = pr.metrics(pr.runner().run(8.0, pr.setup.initial_qpos))
    assert not m["fell"] and m["steps"] >= 5  # walking, not standing (measured: 6 on each seed, also perturbed)
    passive_set = json.loads((MODELS / "coman" / "coman_walk_params_3d_passive.json").read_text())["params"]
    old = prepare(WALK, passive_set, seed, 8.0)
    assert old.params["operator_model"] == "active"
    assert old.metrics(old.runner().run(8.0, old.setup.initial_qpos))["fell"]


def test_bump_set_clears_bumps_that_stop_the_shipped_set():
    """Seed §III-D: bumps under the swing foot force foot clearance. With bumps growing 0 -> 2 cm over
    20 s (1 mm/s), the shipped set trips before they reach 1.8 cm on every seed (mujoco 4.1, seeds 0-2:
    3.1, 3.1, 3.0 mm, at about 3 s; with the start perturbed by 1e-9: 3.1, 3.2, 3.1 mm; the former default,
    coman_walk_params_fast.json, reached 15.2, 16.4, 10.6 mm), while the set from the bump campaign (models/coman/coman_walk_params_bumps.json)
    walks the whole 20 s on every seed, onto 2 cm bumps. Stated over seeds: one trajectory's fall time
    moves with floating-point order."""
    from leg_testbench.experiments.coman.walk import MODELS

    reached = {}
    for name in ("coman_walk_params.json", "coman_walk_params_bumps.json"):
        params = json.loads((MODELS / "coman" / name).read_text())["params"]
        for seed in (0, 1, 2):
            pr = prepare(WALK, {**params, "bump_height_m": 0.02, "bump_ramp_s": 20.0}, seed, 20.0)
            m = pr.metrics(pr.runner().run(20.0, pr.setup.initial_qpos))
            reached[name, seed] = (m["fell"], m["bump_height_reached_m"])
    for seed in (0, 1, 2):
        fell, height = reached["coman_walk_params.json", seed]
        assert fell and height < 0.018, (seed, height)
        assert reached["coman_walk_params_bumps.json", seed] == (False, pytest.approx(0.02, abs=1e-4)), seed


class _ZeroLegs:
    """A user's legs controller: zero torque references and zero positions, no signals."""

    def __init__(self, ctx):
        self.period = ctx.period
        self.names = [a.name for a in ctx.io.actuators]

    def reset(self, io):
        pass

    def step(self, t, y):
        return {n: 0.0 for n in self.names}

    def signals(self):
        return {}


def test_a_fall_is_read_from_the_result_and_a_controller_without_muscles_has_no_metabolic_cost():
    """The metrics take the fall time from the run's result (the FallCheck stops the run at it), not from
    the setup's objects, so that a baseline run (coman-friction) gets it too; a legs controller without
    virtual muscles (no metabolic_power_w signal) gets NaN metabolic metrics and its walk_cost by the
    walking time alone."""
    from leg_testbench.experiments.coman.walk import fell_at

    pr = prepare(WALK, {}, 0, 1.5, controllers={"legs": _ZeroLegs})
    result = pr.runner().run(1.5, pr.setup.initial_qpos)
    assert result.status == "safety_stop" and "fell" in result.message
    assert fell_at(result) == pr.setup.safety.fell_at is not None
    m = pr.metrics(result)
    assert m["fell"] and m["walk_time_s"] == pr.setup.safety.fell_at
    assert math.isnan(m["metabolic_j_per_m"]) and math.isnan(m["metabolic_cot"])
    assert m["walk_cost"] == pytest.approx(3.0 - m["walk_time_s"] / 1.5)


def test_two_runs_in_one_process_keep_their_own_metrics():
    """Nothing of a run lives on the experiment object: a second run prepared and run in between does not
    change the first one's metrics."""
    first = prepare(WALK, {"settle_s": 0.2}, 0, 1.2)
    r1 = first.runner().run(1.2, first.setup.initial_qpos)
    alone = first.metrics(r1)
    second = prepare(WALK, {"settle_s": 0.2}, 0, 1.5, controllers={"legs": _ZeroLegs})
    r2 = second.runner().run(1.5, second.setup.initial_qpos)
    assert second.metrics(r2)["fell"] and not alone["fell"]
    assert json.dumps(first.metrics(r1), default=str) == json.dumps(alone, default=str)


# --- the active operator (issue 18): a person's delayed lateral balance reaction at the wrists ---

def _operator_rig(**over):
    """A 3d rig at rest in the walk's start posture, upright 0.6 m up, with an Operator built from the
    experiment's defaults."""
    from leg_testbench.experiments.coman.walk import Operator

    pr = prepare(WALK, {"mode": "3d", "operator": True, "arm_control": "torque", **over}, 0, 1.0)
    p, rig = pr.params, pr.rig
    m, d = rig.model, rig.data
    mujoco.mj_resetData(m, d)
    for j, q in pr.setup.initial_qpos.items():
        d.qpos[m.jnt_qposadr[rig.joint_id(j)]] = q
    adr = m.jnt_qposadr[rig.joint_id("root")]
    d.qpos[adr + 2] = 0.6
    mujoco.mj_forward(m, d)
    op = Operator(rig, p["operator_stiffness"], p["operator_damping"], active=p["operator_model"] == "active",
                  roll_stiffness=p["operator_roll_stiffness"], roll_damping=p["operator_roll_damping"],
                  delay=p["operator_delay_s"], force_limit=p["operator_force_limit"])
    op.reset(m, d)
    return pr, op, adr


def _roll(rig, adr, phi):
    """Turn the free base by phi about world x (about the waist; leaning to -y for phi > 0), at rest."""
    d = rig.data
    d.qpos[adr + 3:adr + 7] = [math.cos(phi / 2), math.sin(phi / 2), 0.0, 0.0]
    mujoco.mj_forward(rig.model, d)


def test_delay_line_delays_by_the_set_amount():
    """The reaction delay is a pure delay line at the physics rate: n = τ / timestep samples exactly, the
    output is the input n pushes before; the active operator's hand shift (K_a φ / (2 h_w k_s) at each hand,
    so k × shift more force at each wrist) starts exactly τ = 0.15 s after the trunk rolls, the grip's own
    spring at once."""
    from leg_testbench.experiments.coman.walk import DelayLine

    line = DelayLine(7, (-1.0,))
    out = [line.push((float(i),))[0] for i in range(30)]
    assert out == [-1.0] * 7 + [float(i) for i in range(23)]
    assert DelayLine(0).push((3.0,)) == (3.0,)

    pr, op, adr = _operator_rig()
    rig = pr.rig
    dt = rig.model.opt.timestep
    assert op.line.n == round(0.15 / dt) and op.delay == pytest.approx(0.15)
    phi = 0.02
    _roll(rig, adr, phi)
    f = []
    for _ in range(op.line.n + 2):
        op.control(rig.model, rig.data)
        f.append(op.force.copy())
    assert np.all(np.abs(f[0]) > 0.1)  # the grips act on the turned robot at once
    for k in range(1, op.line.n):
        assert f[k] == pytest.approx(f[0], abs=1e-12)  # nothing of the reaction before τ
    shift = op.roll_k * phi / (2.0 * op.wrist_height * op.series_stiffness)
    assert f[op.line.n] - f[0] == pytest.approx([op.k[1] * shift] * 2, rel=1e-9)


def test_active_operator_force_limit_holds():
    """A person applies at most operator_force_limit sideways at each wrist: a large roll gives exactly the
    limit, on the wrists' bodies; a force below the limit is not touched (test above)."""
    pr, op, adr = _operator_rig(operator_force_limit=25.0)
    rig = pr.rig
    _roll(rig, adr, 0.3)
    for _ in range(op.line.n + 1):
        op.control(rig.model, rig.data)
    assert op.force == pytest.approx([25.0, 25.0], rel=1e-12)
    for b in op.bodies:
        assert rig.data.xfrc_applied[b, 1] == pytest.approx(25.0, rel=1e-12)
    _roll(rig, adr, -0.3)
    for _ in range(op.line.n + 1):
        op.control(rig.model, rig.data)
    assert op.force == pytest.approx([-25.0, -25.0], rel=1e-12)


def _rightmost_root(I, c, k0, ka, da, tau, n=30):
    """Rightmost root of I s² + c s + k0 + (ka + da s) e^{−sτ} = 0 (the delayed PD roll mode): Chebyshev
    collocation of x' = A0 x(t) + A1 x(t − τ) on n + 1 nodes over [−τ, 0] (Breda, Maset & Vermiglio)."""
    a0 = np.array([[0.0, 1.0], [-k0 / I, -c / I]])
    a1 = np.array([[0.0, 0.0], [-ka / I, -da / I]])
    k = np.arange(n + 1)
    x = np.cos(np.pi * k / n)
    w = np.where((k == 0) | (k == n), 2.0, 1.0) * (-1.0) ** k
    dx = x[:, None] - x[None, :] + np.eye(n + 1)
    D = np.outer(w, 1.0 / w) / dx
    D -= np.diag(D.sum(axis=1))
    D *= 2.0 / tau
    M = np.kron(D, np.eye(2))
    M[:2, :] = 0.0
    M[:2, :2], M[:2, -2:] = a0, a1
    ev = np.linalg.eigvals(M)
    return ev[np.argmax(ev.real)]


def test_active_operator_roll_stiffness_exceeds_mgh_and_keeps_the_delayed_roll_mode_stable():
    """The physics check: COMAN toppling sideways about its soles is an inverted pendulum, I φ̈ = m g h φ − τ_op.
    The grips in series with the arms (2 k_s h_w², instantaneous) stay below m g h; with the delayed
    reaction (K_a, D_a, τ = 0.15 s) the operator's roll stiffness exceeds m g h and the linear roll mode
    I s² + C_i s + K_i − m g h + (K_a + D_a s) e^{−sτ} = 0 has all its roots left of −3 s⁻¹ (the gains
    are the ones that move the rightmost root furthest left at 0.15 s; model card), while without it the
    mode is unstable."""
    pr, op, adr = _operator_rig()
    rig = pr.rig
    m, d = rig.model, rig.data
    w = rig.body_id("Waist")
    mass = float(m.body_subtreemass[w])
    sole = float(d.xpos[w, 2]) - 0.5168  # STAND_HEIGHT below the waist
    h = float(d.subtree_com[w, 2]) - sole
    mgh = mass * 9.81 * h
    ground = np.array([d.subtree_com[w, 0], d.subtree_com[w, 1], sole])
    I = 0.0
    for b in range(1, m.nbody):  # roll inertia about the world x axis through the soles below the COM
        if m.body_rootid[b] != m.body_rootid[w]:
            continue
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - ground
        I += (R @ np.diag(m.body_inertia[b]) @ R.T)[0, 0] + m.body_mass[b] * (r[1] ** 2 + r[2] ** 2)
    k_i = 2.0 * op.series_stiffness * op.wrist_height ** 2
    c_i = 2.0 * op.c[1] * (500.0 / (op.k[1] + 500.0)) ** 2 * op.wrist_height ** 2  # grip damping through the arm
    assert 140.0 < mgh < 190.0 and 9.0 < I < 13.0
    assert k_i < mgh < op.roll_stiffness() == pytest.approx(k_i + op.roll_k)
    assert _rightmost_root(I, c_i, k_i - mgh, 0.0, 0.0, op.delay).real > 0.5  # the grips alone: it topples
    assert _rightmost_root(I, c_i, k_i - mgh, op.roll_k, op.roll_d, op.delay).real < -3.0


def test_3d_set_with_the_active_operator_records_its_lateral_forces():
    """mode=3d with the operator uses the active one by default. Its lateral wrist forces are the probes
    operator_fy_l/r (seed Fig. 4's lateral forces), within the force limit, and the Fig. 4 metric is computed
    (the shipped 3d set, optimised under the active operator; 5 s, seed 0)."""
    from leg_testbench.experiments.coman.walk import MODELS

    params = json.loads((MODELS / "coman" / "coman_walk_params_3d.json").read_text())["params"]
    pr = prepare(WALK, params, 0, 5.0)
    assert pr.params["operator_model"] == "active"
    result = pr.runner().run(5.0, pr.setup.initial_qpos)
    m = pr.metrics(result)
    assert not m["fell"] and m["steps"] >= 3
    fy = np.column_stack([result.trace["probes/operator_fy_l"], result.trace["probes/operator_fy_r"]])
    assert np.max(np.abs(fy)) <= pr.params["operator_force_limit"] + 1e-9
    assert m["operator_fy_rms_n"] > 5.0 and m["operator_fy_max_n"] <= pr.params["operator_force_limit"] + 1e-9
    assert m["arm_force_rms_l_n"]["y"] > 5.0 and m["arm_lateral_to_sagittal"] > 5.0


@pytest.mark.parametrize("name", ["coman-walk", "gh2010-walker", "running-foot-shoe-test"])
def test_initial_perturbation_moves_every_start_position_by_draws_of_its_size(name):
    """--set initial_perturbation=s: each start position moves by an N(0, s²) draw of the run's seed
    (the same seed, the same draws; 0 leaves the start as it is), the DESIGN's 1e-9 check from the
    command line."""
    from leg_testbench.experiment import prepare
    from leg_testbench.registry import get_experiment

    experiment = get_experiment(name)
    start = lambda over, seed=0: dict(prepare(experiment, over, seed, 0.1).setup.initial_qpos)
    plain = start({})
    assert start({"initial_perturbation": 0.0}) == plain
    moved = [start({"initial_perturbation": 1e-9}, seed) for seed in (0, 0, 1)]
    assert moved[0] == moved[1] and moved[0] != moved[2]
    offsets = np.array([[m[k] - plain[k] for k in plain] for m in moved])
    assert set(moved[0]) == set(plain) and np.all(offsets != 0.0)
    assert np.max(np.abs(offsets)) < 6e-9  # 6 standard deviations
