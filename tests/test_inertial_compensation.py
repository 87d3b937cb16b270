"""Seed 002 §2.2 inertial compensation: exact ARX recovery, loader, and the packaged unloaded trials."""

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from leg_testbench.errors import BadInput
from leg_testbench.inertial_compensation import (PACKAGED_TRIALS, ArxModel, Trial, calibrate_and_apply, fit_arx,
                                                 load_trial, statistics)

THETA = (1.6, -0.72, 3.2, -5.4, 2.4)  # a stable system shaped like the shared files' fit


def test_fit_reproduces_a_known_arx_system_exactly():
    a = np.random.default_rng(0).normal(0.0, 1.0, 3000)
    m = signal.lfilter(THETA[2:], [1.0, -THETA[0], -THETA[1]], a)
    for method in ("equation_error", "output_error"):
        np.testing.assert_allclose(fit_arx(m, a, method).theta, THETA, atol=1e-8)
    model = ArxModel(THETA)
    np.testing.assert_allclose(model.compensate(m, a), 0.0, atol=1e-9)
    assert model.static_gain == pytest.approx((3.2 - 5.4 + 2.4) / (1 - 1.6 + 0.72))


def test_statistics_follow_the_seeds_definition():
    u = np.array([1.0, -1.0, 3.0, -3.0])
    s = statistics(u, 0.5 * u)
    assert s.rms_before == pytest.approx(np.sqrt(5.0)) and s.reduction_pct == pytest.approx(50.0)
    assert s.r2_pct == pytest.approx(75.0)


@pytest.fixture(scope="module")
def shared():
    return {name: load_trial(path) for name, path in PACKAGED_TRIALS.items()}


# seed Table 2.1: R² 72.08 / 96.75 %, RMS 2.77 -> 1.46 and 11.51 -> 2.07 N·m (trial 2 by trial 1's model);
# here the held-back second half by a model of the first half (measured 72.2 % / 97.0 %)
@pytest.mark.parametrize("name, r2, before, after", [("Slow", 72.08, 2.77, 1.46), ("Fast", 96.75, 11.51, 2.07)])
def test_held_back_halves_of_the_shared_trials(shared, name, r2, before, after):
    trial = shared[name]
    assert trial.rate_hz == 100.0 and trial.moment.size == 35002
    half = trial.duration / 2
    c = calibrate_and_apply(trial.part(0, half), trial.part(half, trial.duration))
    assert c.stats.r2_pct == pytest.approx(r2, abs=3.0)
    assert c.stats.rms_before == pytest.approx(before, rel=0.1)
    assert c.stats.rms_after == pytest.approx(after, rel=0.15)
    assert c.stats.rms_after < 0.6 * c.stats.rms_before
    # not a trivial fit: the artifact of the held-back part is predicted by the model of the other half
    assert 2.5 < c.model.static_gain < 3.0  # kg·m, both speeds: one physical pitch inertia
    shuffled = calibrate_and_apply(trial.part(0, half), Trial(trial.moment[17501:], trial.speed[:17501]))
    assert shuffled.stats.reduction_pct < 5.0  # a wrong acceleration removes (almost) nothing


def test_the_seeds_causal_filter_vs_zero_phase(shared):
    t = shared["Slow"]
    half = t.duration / 2
    zp = calibrate_and_apply(t.part(0, half), t.part(half, t.duration), zero_phase=True)
    assert zp.stats.r2_pct == pytest.approx(73.6, abs=1.0)


def test_loader_reads_jittery_timestamps_and_names_what_is_wrong(tmp_path):
    lines = ["Timestamp (s)\tPitch Moment (Nm)\tBelt Velocity (m/s)"]
    t = 0.0
    for k in range(1200):
        lines.append(f"{t:.6f}\t{np.sin(k / 10):.4f}\t1.2")
        t += 0.01 + (0.001 if k % 2 else -0.001) * (k % 3 != 0)
    good = tmp_path / "good.txt"
    good.write_text("\n".join(lines) + "\n")
    trial = load_trial(good)
    assert trial.moment.size == 1200 and trial.rate_hz == 100.0
    cases = {
        "noheader.txt": ("\n".join(lines[1:]), "header"),
        "cols.txt": ("Timestamp\tForce\tBelt Velocity\n" + "\n".join(lines[1:]), "pitch moment"),
        "text.txt": ("\n".join(lines[:5] + ["0.05\tabc\t1.2"] + lines[5:]), "line 6: not a number"),
        "short.txt": ("\n".join(lines[:100]), "at least 10 s"),
        "rate.txt": ("\n".join([lines[0]] + [f"{k * 0.02}\t0\t1" for k in range(1200)]), "100 Hz"),
        "back.txt": ("\n".join(lines[:50] + ["0.1\t0\t1.2"] + lines[50:]), "timestamp goes back"),
    }
    for name, (text, message) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(BadInput, match=message):
            load_trial(path)
    with pytest.raises(BadInput, match="not found"):
        load_trial(tmp_path / "missing.txt")


def test_simulated_treadmill_experiment_recovers_the_roller_inertia(tmp_path):
    """Rig `treadmill` + perturbation: calibrated unloaded, applied to a trial with a 20 kg box."""
    from leg_testbench.registry import get_experiment
    from leg_testbench.experiment import run_experiment

    summary = run_experiment(get_experiment("treadmill-compensation"), out_dir=tmp_path, seed=0, duration=40.0,
                             overrides={"mode": "sim", "speed": 2.0, "speed_sd": 0.5}, rerun=False, mcap=False)
    m = summary["metrics"]
    assert summary["status"] == "ok"
    assert m["static_gain_kg_m"] == pytest.approx(-2.75, rel=0.03)  # Treadmill: My = -J dv/dt
    assert m["r2_pct"] > 90.0 and m["rms_after_nm"] < 0.3 * m["rms_before_nm"]
    assert m["belt_speed_sd_mps"] == pytest.approx(0.5, rel=0.15)
    assert (tmp_path / "pitch_moment_compensation.png").is_file()


def test_belt_slot_commands_the_drive_and_the_shipped_setpoint_is_the_profile():
    """treadmill-compensation's main slot `belt` writes the drive's speed set-point. The shipped controller
    sends the profile one period ahead, and the drive's ramp gives the belt motor the profile itself,
    linear between the generator's samples (to rounding); a controller that commands 0 stops the belt
    within the drive's 10 ms interpolation interval."""
    import mujoco

    from leg_testbench.experiment import prepare
    from leg_testbench.registry import get_experiment
    from leg_testbench.sim import Runner

    class MotorCommand:
        names = ("motor_speed",)

        def __init__(self, model):
            self.act = model.actuator("belt").id

        def read(self, t, data, out):
            out[0] = -data.ctrl[self.act]  # the speed the drive asks of the belt motor now

    class Stop:
        def __init__(self, ctx):
            self.period = ctx.period

        def reset(self, io):
            pass

        def step(self, t, y):
            return {"belt_speed": 0.0}

        def signals(self):
            return {}

    exp = get_experiment("treadmill-compensation")
    traces = {}
    for name, controllers in (("default", None), ("stop", {"belt": Stop})):
        prepared = prepare(exp, {"mode": "sim"}, 0, 1.0, controllers=controllers)
        assert [s.name for s in prepared.slots] == ["belt"]
        runner = Runner(prepared.rig, prepared.controller, sensors=prepared.sensors,
                        devices=prepared.rig.devices + tuple(prepared.setup.devices),
                        probes=tuple(prepared.setup.probes) + (MotorCommand(prepared.rig.model),),
                        inputs=prepared.setup.inputs)
        result = runner.run(1.0)
        assert result.status == "ok"
        traces[name] = result.trace
    tr = traces["default"]
    profile = prepared.setup.inputs[0].profile
    np.testing.assert_allclose(tr["probes/motor_speed"], profile.sample(tr.t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr["commands/belt_speed"], profile.sample(tr.t + 0.01), rtol=0, atol=1e-12)
    assert np.std(tr["probes/belt_speed"]) > 0.01
    stop = traces["stop"]
    assert stop["probes/motor_speed"][0] == pytest.approx(profile(0.0)) and np.all(stop["probes/motor_speed"][1:] == 0.0)
    assert np.max(np.abs(stop["probes/belt_speed"][stop.t > 0.1])) < 1e-3


def test_the_default_run_reads_the_packaged_trial_whatever_the_working_directory(tmp_path, monkeypatch):
    """The same figures from two working directories, and summary.json names the file it read."""
    import hashlib

    from leg_testbench.experiment import run_experiment
    from leg_testbench.registry import get_experiment

    summaries = []
    for where in ("a", "b/c"):
        (tmp_path / where).mkdir(parents=True)
        monkeypatch.chdir(tmp_path / where)
        summaries.append(run_experiment(get_experiment("treadmill-compensation"), out_dir=None, seed=0, duration=0.5))
    a, b = summaries
    assert a["metrics"] == b["metrics"]
    # seed Table 2.1's slow trial, by its own first half: R² near the seed's 72 %
    assert a["metrics"]["r2_pct"] == pytest.approx(72.08, abs=3.0)
    packaged = PACKAGED_TRIALS["Slow"]
    assert a["input_files"] == [{"path": str(packaged), "sha256": hashlib.sha256(packaged.read_bytes()).hexdigest()}]


def test_a_corrupt_value_in_a_trial_file_is_bad_input_before_the_run(tmp_path, capsys):
    """Seed-format file with one absurd sample: exit 2 at once, naming the line, and nothing written."""
    import gzip

    from leg_testbench.cli import main

    lines = gzip.open(PACKAGED_TRIALS["Slow"], "rt").read().splitlines()
    cells = lines[500].split("\t")
    cells[1] = "1e300"
    lines[500] = "\t".join(cells)
    bad = tmp_path / "corrupt.txt"
    bad.write_text("\n".join(lines) + "\n")
    code = main(["run", "treadmill-compensation", "--set", f"calibration={bad}", "--set", f"trial={bad}",
                 "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "line 501" in err
    assert not (tmp_path / "out").exists()
