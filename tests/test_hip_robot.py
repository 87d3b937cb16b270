"""Hip robot rig (seed 004 Tables I-V), its walking run, safety stops, user references, BBO smoke."""

import json
import math

import numpy as np
import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.experiments.hip_robot.reference import vertical_reference_m
from leg_testbench.experiments.hip_robot.reference import ReferenceInput, build_reference
from leg_testbench.experiments.hip_robot.tracking import (contact_phase, grf_metrics, initial_pose, protocol_duration,
                                                          roll_over_events, run_once, stride_windows)
from leg_testbench.controllers.hip_robot_tracking import HipRobotController
from leg_testbench.experiments.hip_robot.rig import safety_check
from leg_testbench.sensing import SensorSuite
from leg_testbench.sim import Runner
from leg_testbench.registry import get_rig
from leg_testbench.experiments.hip_robot.rig import SoleContactProbe, from_seed_vertical, linear_reflected_mass, to_seed_vertical
from leg_testbench.cli import main
from leg_testbench.experiment import prepare, run_experiment
from leg_testbench.rig import Rig

CENTRE = 0.187  # carriage drop that the calibration finds for the default rig (0.18703 m, seed 0)
SEED_STANCE_KNEE = 0.74  # rad, the robot's stance knee flexion on hardware (seed §3.5, Fig. 13)


def test_rig_figures_follow_the_tables():
    rig = Rig(get_rig("hip_robot"))
    m = rig.model
    vertical, thigh = m.joint("vertical"), m.joint("thigh")
    # eq. 2.5: the carriage sees η J (2π/l)² of motor and screw, about 308 kg with Table IV's J
    assert m.dof_armature[vertical.dofadr[0]] == pytest.approx(0.84 * 0.0015 * (2 * math.pi / 0.0127) ** 2)
    assert linear_reflected_mass() == pytest.approx(308.4, abs=0.1)
    assert m.dof_armature[thigh.dofadr[0]] == pytest.approx(0.3352 + 80**2 * 1.82e-4)  # J0 + n² Jm
    assert m.dof_damping[thigh.dofadr[0]] == pytest.approx(9.75)
    assert m.actuator("vertical_amp").gear[0] == 375.0 and m.actuator("rotary_amp").gear[0] == 15.0
    assert list(m.actuator("vertical_amp").ctrlrange) == [-10.0, 10.0]
    assert m.jnt_range[vertical.id][0] == pytest.approx(-12 * 0.0254)
    # Table IX's 4.817 rad vertical bias is the seed's 9.73 mm (§4.5.1): ballscrew radians
    assert -from_seed_vertical(4.817) * 1000 == pytest.approx(9.73, abs=0.01)
    assert to_seed_vertical(from_seed_vertical(3.0)) == pytest.approx(3.0)


@pytest.fixture(scope="module")
def walk():
    experiment = get_experiment("hip-robot-tracking")
    prepared = prepare(experiment, {"calibrate_centre": False, "centre_drop": CENTRE}, 0, 3.0)
    cycle = prepared.setup.state["table"].cycle
    duration = protocol_duration(cycle, prepared.params, 2)
    result, table = run_once(prepared.rig, prepared.params, cycle, duration, 0,
                             probes=(SoleContactProbe(prepared.rig.model),))
    return result, table, prepared


def test_walks_the_prosthesis_with_stance_and_swing(walk):
    result, table, _ = walk
    assert result.status == "ok"
    tr = result.trace
    stride = stride_windows(table, tr.t)[2]
    load = tr["sensors/load_cell"][stride]
    assert 500 < load.max() < 1100  # near the reference peak of 763 N at the calibrated centre
    # with the S-N-S stance control and the contact-and-peak centre the stance lasts as long as the
    # reference's (0.64 of the stride) to within 0.1
    assert abs(np.mean(load > 20) - table.cycle.stance_fraction) < 0.1
    # late swing, up to 5 % before the reference heel strike (the prosthesis' heel lands ~3 % early)
    phase = np.mod(np.interp(tr.t, table.t, table.tau), table.cycle.period) / table.cycle.period
    swing = (phase > 0.85) & (phase < 0.95)
    assert abs(np.mean(tr["sensors/load_cell"][stride & swing])) < 20  # foot in the air: only its own weight
    error_mm = 1000 * (tr["true/vertical"] - vertical_reference_m(tr["reference/vertical"]))[stride]
    assert np.sqrt(np.mean(error_mm**2)) < 2.0
    # the forefoot keel carries the late-stance load and springs back at toe-off
    assert tr["true/forefoot_keel"][stride].min() < -0.05
    assert abs(tr["true/forefoot_keel"][stride & swing]).max() < 0.02


def test_sole_contact_probe_carries_the_load(walk):
    # the probe's heel + forefoot normal force is the belt's load on the foot: in mid-stance it
    # matches the load cell's axial force to within the foot's weight and the shank's inclination
    result, table, _ = walk
    tr = result.trace
    stride = stride_windows(table, tr.t)[2]
    total = (tr["probes/heel_contact"] + tr["probes/forefoot_contact"])[stride]
    load = tr["sensors/load_cell"][stride]
    i = int(np.argmax(load))
    assert total[i] == pytest.approx(load[i], rel=0.15)


def test_heel_strikes_first_and_toe_leaves_last(walk):
    # every stance of the default walk: the heel keel loads before the forefoot (heel strike) and
    # unloads before it (toe-off from the forefoot), contact starting near the reference heel strike
    result, table, _ = walk
    tr = result.trace
    full = np.any(list(stride_windows(table, tr.t).values()), axis=0)
    stances = [s for s in roll_over_events(tr["probes/heel_contact"][full], tr["probes/forefoot_contact"][full],
                                           tr.t[full]) if s["end"] - s["start"] > 0.1]
    assert len(stances) >= 2
    for s in stances:
        assert s["heel_on"] < s["fore_on"] - 0.005  # heel first, by more than 5 ms
        assert s["heel_off"] < s["fore_off"] - 0.02  # the forefoot carries the last 20 ms or more
        phase = np.mod(np.interp(s["start"], table.t, table.tau) / table.cycle.period + 0.5, 1.0) - 0.5
        assert abs(phase) < 0.08  # initial contact within 8 % of the cycle of the reference heel strike


def _walk_metrics(perturb: float) -> dict:
    # the experiment's metrics over four analysed strides (two settling strides, as the default run),
    # the thigh's initial angle perturbed by `perturb` rad
    experiment = get_experiment("hip-robot-tracking")
    prepared = prepare(experiment, {"calibrate_centre": False, "centre_drop": CENTRE}, 0, 3.0)
    rig, p = prepared.rig, prepared.params
    cycle = prepared.setup.state["table"].cycle
    duration = protocol_duration(cycle, p, 6)
    table = build_reference(cycle, p, duration, rig.definition.control_period)
    runner = Runner(rig, HipRobotController.from_params({**rig.params, **p}, rig.constants, rig.definition.control_period),
                    sensors=SensorSuite(rig.model, rig.sensor_specs, rig.definition.control_period, seed=0),
                    devices=rig.devices, safety=safety_check(rig.model, rig.params),
                    probes=(SoleContactProbe(rig.model),), inputs=(ReferenceInput(table),))
    q0 = initial_pose(table)
    q0["thigh"] += perturb
    result = runner.run(duration, q0)
    assert result.status == "ok"
    return grf_metrics(result, table, p)


@pytest.mark.parametrize("perturb", [0.0, 1e-9])
def test_calibrated_walk_meets_the_seed_figures(perturb):
    # issue 17 targets at the calibrated centre, also with the initial state perturbed by 1e-9:
    # heel-first loading in >= 80 % of stances, stance fraction within 0.1 of the reference's,
    # stance knee flexion within 0.15 rad of the seed's 0.74 rad
    m = _walk_metrics(perturb)
    assert m["strides_analysed"] == 4 and m["stances"] >= 4
    assert m["heel_strike_first_pct"] >= 80.0
    assert abs(m["stance_fraction"] - m["reference_stance_fraction"]) <= 0.1
    assert abs(m["stance_knee_flexion_rad"] - SEED_STANCE_KNEE) <= 0.15


def test_contact_phase_is_the_start_of_the_stance_that_carries_the_peak():
    # the calibration's contact timing: a heel tap at -3 % of the cycle that lifts off again does not
    # count; the stance carrying the peak starts at +10 %
    period = 1.0
    t = np.arange(-0.2, 1.0, 0.001)
    load = np.where((t > -0.03) & (t < 0.05), 100.0, 0.0) + np.where((t > 0.10) & (t < 0.60), 700.0, 0.0)
    window = t >= 0.0
    assert contact_phase(load, t, window, period) == pytest.approx(0.10, abs=0.002)
    load[(t >= 0.05) & (t <= 0.10)] = 300.0  # a continuous stance from the heel tap
    assert contact_phase(load, t, window, period) == pytest.approx(-0.03, abs=0.002)


@pytest.mark.parametrize("override, reason", [({"max_load": 100.0}, "excessive load"),
                                              ({"vertical_speed_limit": 0.05}, "vertical velocity limit")])
def test_safety_limits_stop_the_run(walk, override, reason):
    _, _, prepared = walk
    rig = Rig(get_rig("hip_robot"), override)
    result, _ = run_once(rig, prepared.params, prepared.setup.state["table"].cycle, 2.0, 0)
    assert result.status == "safety_stop"
    assert reason in result.message


def test_bad_reference_files_exit_2(tmp_path, capsys):
    assert main(["run", "hip-robot-tracking", "--out", str(tmp_path / "a"), "--set", "reference=/no/such.mot"]) == 2
    bad = tmp_path / "ik.csv"
    bad.write_text("time,pelvis_ty\n0,1\n0.1,1\n")
    assert main(["run", "hip-robot-tracking", "--out", str(tmp_path / "b"), "--set", f"reference={bad}"]) == 2
    assert "hip_flexion_r" in capsys.readouterr().err


def test_bbo_smoke_keeps_or_lowers_the_cost_and_plots(tmp_path):
    overrides = {"calibrate_centre": False, "centre_drop": CENTRE, "population": 2, "generations": 2, "elites": 1,
                 "settle_strides": 1, "cost_strides": 1, "workers": 2}
    summary = run_experiment(get_experiment("hip-robot-bbo"), out_dir=tmp_path, overrides=overrides, duration=3.0,
                             rerun=False, mcap=False)
    assert summary["status"] == "ok"
    m = summary["metrics"]
    assert m["grf_cost_final"] <= m["grf_cost_after_bias"] <= m["grf_cost_initial"]
    assert m["grf_cost_final_replay"] == pytest.approx(m["grf_cost_final"], rel=1e-9)  # deterministic replay
    assert 100 < m["grf_cost_initial"] < 1000
    for name in ("convergence_phase1_1.png", "convergence_phase1_2.png", "convergence_phase2.png",
                 "reference_and_grf.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert json.loads((tmp_path / "summary.json").read_text())["metrics"]["evaluations"] >= 6
