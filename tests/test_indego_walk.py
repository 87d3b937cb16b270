"""indego-walk: the phase PD law (analytic), the exported walking trial (OpenSim signs of the shipped
.mot), the VMR controller's output through the 40 N m drive."""

import math

import numpy as np
import pytest

from leg_testbench.controllers.indego_phase_pd import Phase, PhasePDParams, phase_of, phase_pd_torque
from leg_testbench.registry import get_experiment
from leg_testbench.experiments.indego_leg.walk import walking_trial
from leg_testbench.experiment import prepare
from leg_testbench.gait import load_table
from leg_testbench.gait.reference import BUILTIN_KINEMATICS


def test_phase_pd_switches_on_foot_loads_and_is_a_clipped_pd():
    p = PhasePDParams()
    assert phase_of(10.0, 500.0, 50.0) == Phase.SWING
    assert phase_of(400.0, 500.0, 50.0) == Phase.DOUBLE_SUPPORT
    assert phase_of(400.0, 0.0, 50.0) == Phase.SINGLE_SUPPORT
    hip, knee = phase_pd_torque(p, Phase.SWING, (0.0, 0.5), (1.0, -2.0))
    assert hip == pytest.approx(60.0 * math.radians(25.0) - 3.0)
    assert knee == pytest.approx(40.0 * (math.radians(45.0) - 0.5) + 4.0)
    assert phase_pd_torque(p, Phase.SWING, (-1.0, 0.0), (0.0, 0.0))[0] == 40.0  # drive limit


@pytest.fixture(scope="module")
def trial():
    return walking_trial(duration_s=3.0, seed=0, speed=1.2)


def test_walking_trial_has_opensim_names_units_and_signs(trial):
    t = trial["time"]
    assert np.allclose(np.diff(t), 0.01)
    mot = load_table(BUILTIN_KINEMATICS)
    late = t > 1.0
    # the shipped .mot writes knee flexion negative: the export follows it, range within 5 degrees
    assert trial["knee_angle_r"][late].min() == pytest.approx(mot.column("knee_angle_r").min(), abs=5.0)
    assert trial["hip_flexion_r"][late].max() == pytest.approx(mot.column("hip_flexion_r").max(), abs=3.0)
    stance = late & (trial["ground_force_vy"] > 200.0)
    swing = late & (trial["ground_force_vy"] < 1.0)
    assert stance.any() and swing.any()
    # stance ankle moment plantarflexes: negative in OpenSim's sign
    assert np.mean(trial["ankle_angle_r_moment"][stance]) < -20.0


def test_passive_wearer_loads_the_belt_like_a_walking_person(trial):
    # Winter (2009, Biomechanics and Motor Control of Human Movement, ch. 5): at natural cadence the
    # vertical GRF peaks at 1.0-1.3 body weights and the ankle's plantarflexor moment at about
    # 1.2-1.8 N m/kg. The wearer (carrying the exo) is not tuned to either; its joints are an impedance
    # of the literature's quasi-stiffness around the reference plus the motion's inverse dynamics.
    from leg_testbench.experiments.indego_leg.rig import BODY_MASS, EXO_TOTAL

    late = trial["time"] > 1.0
    mass = BODY_MASS + EXO_TOTAL
    assert 1.0 < trial["ground_force_vy"][late].max() / (mass * 9.81) < 1.5
    assert -2.0 < trial["ankle_angle_r_moment"][late].min() / mass < -1.0


def test_vmr_torque_reaches_the_leg_through_the_40nm_drive():
    experiment = get_experiment("indego-walk")
    prepared = prepare(experiment, {"controller": "vmr"}, 0, 1.5)
    result = prepared.runner().run(1.5, prepared.setup.initial_qpos)
    assert result.status == "ok"
    tr = result.trace
    share = prepared.params["assist_share"]
    for j in ("hip", "knee"):
        wanted = np.clip(share * tr[f"controller/muscle_{j}_torque"], -40.0, 40.0)
        # the motor's force (after the step) is the held command, clipped by the drive
        assert np.max(np.abs(tr[f"probes/exo_{j}_torque"] - wanted)) < 1e-6


def test_vertical_momentum_balance_over_whole_strides():
    """Newton over whole (periodic) strides: the mean of the right-belt plate Fz, the other leg's load
    and the harness force equals the weight of the walking body (pelvis subtree) — the plate reads the
    physical contact load. (Which of the three carries how much is the design question of the model
    card's Known limits; this law holds for any of them.)"""
    from leg_testbench.sim import Runner

    prepared = prepare(get_experiment("indego-walk"), {"controller": "passive"}, 0, 3.2)
    rig = prepared.rig
    ref = prepared.setup.devices[1].reference
    acts = [rig.model.actuator(n).id for n in ("harness_z", "contra_leg")]

    class Support:
        names = ("harness_z", "contra_leg")
        after_step = True

        def read(self, t, data, out):
            out[:] = data.actuator_force[acts]

    runner = Runner(rig, prepared.controller, sensors=prepared.sensors,
                    devices=rig.devices + tuple(prepared.setup.devices), probes=tuple(prepared.setup.probes) + (Support(),))
    result = runner.run(3 * ref.period + 0.01, prepared.setup.initial_qpos)
    assert result.status == "ok"
    tr = result.trace
    w = (tr.t >= ref.period) & (tr.t < 3 * ref.period)  # two whole strides after the first
    total = tr["probes/grf_fz"][w] + tr["probes/contra_leg"][w] + tr["probes/harness_z"][w]
    weight = rig.model.body_subtreemass[rig.body_id("pelvis")] * 9.81
    assert np.mean(total) == pytest.approx(weight, rel=0.01)


def test_belt_pulse_response_is_causal_and_absent_without_the_pulse():
    """A discrete belt pulse (+0.24 m/s at 12 m/s^2, within the seed's 15 m/s^2): against the same run
    without it (deterministic), nothing differs before the onset (causality), the belt runs dv faster
    after it, and the exo's hip torque responds; without the pulse the runs are identical. The phase PD
    is used: its torque follows the joint state directly (the VMR's reaches it through the muscles' and
    reflexes' delays)."""
    from leg_testbench.experiments.indego_leg.walk import pulse_time

    experiment = get_experiment("indego-walk")
    over = {"controller": "phase_pd", "perturbation_sd": 0.0, "settle_s": 1.0, "pulse_stride": 1}
    runs = {}
    for dv in (0.24, 0.0):
        prepared = prepare(experiment, {**over, "pulse_dv": dv}, 0, 3.0)
        ref = prepared.setup.devices[1].reference
        t0 = pulse_time(ref.period, prepared.params)
        result = prepared.runner().run(t0 + 0.5, prepared.setup.initial_qpos)
        assert result.status == "ok"
        runs[dv] = result.trace
    on, off = runs[0.24], runs[0.0]
    before, after = on.t < t0, on.t >= t0
    for name in ("probes/exo_hip_torque", "probes/exo_knee_torque", "probes/belt_speed", "probes/grf_fz"):
        assert np.array_equal(on[name][before], off[name][before])
    dv = on["probes/belt_speed"][after] - off["probes/belt_speed"][after]
    assert np.max(dv) == pytest.approx(0.24, rel=0.1)
    accel = np.diff(on["probes/belt_speed"]) / np.diff(on.t)
    assert np.max(np.abs(accel[after[1:]])) < 15.0
    assert np.max(np.abs(on["probes/exo_hip_torque"][after] - off["probes/exo_hip_torque"][after])) > 1.0


def test_the_motors_off_reference_run_is_motors_off_whatever_fills_the_exo_slot():
    """The human reference (the baseline run) switches the rig's exo_motors off: a user's controller in the
    exo slot, which the baseline runs too, commands torque but the motors deliver none."""

    class Push:
        def __init__(self, ctx):
            self.period = ctx.period

        def reset(self, io):
            pass

        def step(self, t, y):
            return {"exo_hip": 10.0, "exo_knee": -10.0}

        def signals(self):
            return {}

    experiment = get_experiment("indego-walk")
    assert experiment.baseline({"controller": "vmr"}) == {"controller": "passive", "exo_motors": "off"}
    for motors, delivered in (("off", 0.0), ("on", 10.0)):
        prepared = prepare(experiment, {"controller": "passive", "exo_motors": motors}, 0, 0.05,
                           controllers={"exo": Push})
        result = prepared.runner().run(0.05, prepared.setup.initial_qpos)
        assert result.status == "ok"
        tr = result.trace
        assert np.all(tr["commands/exo_hip"] == 10.0)
        assert np.all(tr["probes/exo_hip_torque"] == delivered)
        assert np.all(tr["probes/exo_knee_torque"] == -delivered)


def test_the_exo_slot_reads_what_the_chosen_shipped_controller_reads():
    from leg_testbench.controllers import indego_exo, indego_phase_pd

    experiment = get_experiment("indego-walk")
    for choice, sensors in (("vmr", indego_exo.VMR_SENSORS), ("phase_pd", indego_phase_pd.SENSORS), ("passive", ())):
        prepared = prepare(experiment, {"controller": choice}, 0, 0.01)
        (slot,) = prepared.slots
        assert slot.name == "exo" and slot.sensors == sensors and slot.actuators == ("exo_hip", "exo_knee")
        shipped = {"vmr": indego_exo.IndegoVMRKneeHip, "phase_pd": indego_phase_pd.IndegoPhasePD,
                   "passive": indego_exo.PassiveExo}[choice]
        assert type(prepared.controllers["exo"]) is shipped


def _vmr_walk(seed: int, perturb: float = 0.0, duration: float = 6.2):
    from leg_testbench.experiments.indego_leg.walk import walk_metrics

    prepared = prepare(get_experiment("indego-walk"), {"controller": "vmr"}, seed, duration)
    q0 = dict(prepared.setup.initial_qpos)
    q0["hip"] += perturb
    result = prepared.runner().run(duration, q0)
    assert result.status == "ok"
    return walk_metrics(result, prepared.rig, prepared.params, None)


@pytest.mark.parametrize("seed, perturb", [(0, 0.0), (1, 0.0), (0, 1e-9)])
def test_vmr_exo_assists_within_its_motors_and_the_wearer_walks(seed, perturb):
    """Issue 17, with the GH-referenced virtual muscles: the VMR exo's commands stay inside the Indego's
    40 N m motors (saturated < 5 % of the time, hip and knee), the exo's own stance detection (FSR sum)
    finds stance in 50-70 % of every whole stride (human walking ~60 %, Winter 2009 / Perry), the two
    legs together carry the body (mean vertical ground support over whole strides 1 BW within 5 %: the
    harness rope carries nothing) and this leg half of it (symmetric gait: each leg ~0.5 BW over a
    stride). Over seeds (random belt) and with the start perturbed by 1e-9 rad. 3 whole strides after 2 s."""
    m = _vmr_walk(seed, perturb)
    assert m["exo_hip_saturated_pct"] < 5.0 and m["exo_knee_saturated_pct"] < 5.0
    assert 0.5 <= m["stance_fraction_min"] and m["stance_fraction_max"] <= 0.7
    assert m["grf_total_mean_bw"] == pytest.approx(1.0, abs=0.05)
    assert m["grf_mean_bw"] == pytest.approx(0.5, abs=0.05)
