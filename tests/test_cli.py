"""The command line: exit codes and messages for bad input, and a full run's outputs."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from leg_testbench.cli import main

EXE = [sys.executable, "-m", "leg_testbench"]


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(EXE + list(args), capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args, needle", [
    (["run", "no-such-experiment"], "int2bot-squat"),
    (["run", "int2bot-squat", "--set", "no_such_key=1"], "valid keys:"),
    (["run", "int2bot-squat", "--set", "frequency_hz=fast"], "not a valid float"),
    (["run", "int2bot-squat", "--set", "frequency_hz=50"], "out of range"),
    (["run", "int2bot-squat", "--set", "shank_length=2"], "out of range"),
    (["run", "int2bot-squat", "--set", "friction_side=somewhere"], "must be one of"),
    (["run", "int2bot-squat", "--set", "frequency_hz"], "KEY=VALUE"),
    (["run", "int2bot-squat", "--duration", "-1"], "--duration"),
    (["run", "int2bot-squat", "--params", "/no/such/file.json"], "file not found"),
    (["bench", "--rig", "no_such_rig"], "int2bot"),
    (["view", "/no/such/recording.rrd"], "not found"),
])
def test_bad_input_exits_2_with_one_clear_line(args, needle, tmp_path, capsys):
    code = main(args + (["--out", str(tmp_path / "out")] if args[0] == "run" else []))
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert needle in err
    assert not (tmp_path / "out").exists()


def test_malformed_and_missing_model_files(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='x'><geom type='sphere'/></body></worldbody>")  # unclosed
    assert main(["run", "int2bot-squat", "--set", f"scene={bad}", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "malformed model file" in err and "XML" in err  # MuJoCo's own message
    wrong = tmp_path / "wrong.xml"
    wrong.write_text("<mujoco><worldbody><body name='x'><geom type='sphere' size='.1'/></body></worldbody></mujoco>")
    assert main(["run", "int2bot-squat", "--set", f"scene={wrong}", "--out", str(tmp_path / "o")]) == 2
    assert "does not compile as this rig" in capsys.readouterr().err
    assert main(["run", "int2bot-squat", "--set", f"scene={tmp_path / 'missing.xml'}"]) == 2
    assert "model file not found" in capsys.readouterr().err


def test_params_file_then_set(tmp_path, capsys):
    params = tmp_path / "best.json"
    params.write_text(json.dumps({"frequency_hz": 0.3, "fc_coulomb_ratio": 0.5}))
    out = tmp_path / "run"
    assert main(["run", "int2bot-squat", "--duration", "0.5", "--no-rerun", "--no-mcap", "--quiet",
                 "--params", str(params), "--set", "frequency_hz=0.4", "--out", str(out)]) == 0
    config = json.loads((out / "summary.json").read_text())["config"]
    assert config["frequency_hz"] == 0.4 and config["fc_coulomb_ratio"] == 0.5


def test_list_names_the_rig_controllers_and_experiments():
    listing = cli("list", "--json")
    assert listing.returncode == 0
    data = json.loads(listing.stdout)
    assert "int2bot" in [r["id"] for r in data["rigs"]]
    assert {"computed_torque", "friction_compensation"} <= {c["id"] for c in data["controllers"]}
    assert "int2bot-squat" in {e["id"] for e in data["experiments"]}


@pytest.fixture(scope="module")
def squat_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "sq"
    done = cli("run", "int2bot-squat", "--out", str(out), "--duration", "3", "--seed", "7", "--quiet")
    assert done.returncode == 0, done.stderr
    return out


def test_run_writes_summary_recordings_and_plot(squat_run):
    summary = json.loads((squat_run / "summary.json").read_text())
    for key in ("experiment", "rig", "controller", "status", "seed", "sim_time_s", "wall_time_s",
                "realtime_factor", "metrics", "config", "versions"):
        assert key in summary
    assert summary["status"] == "ok" and summary["seed"] == 7
    assert summary["sim_time_s"] == pytest.approx(3.0)
    for name in ("mean_abs_error_ankle_deg_before", "mean_abs_error_knee_deg_before",
                 "mean_abs_error_ankle_deg_after", "mean_abs_error_knee_deg_after",
                 "friction_comp_error_reduction_ankle_pct", "friction_comp_error_reduction_knee_pct"):
        assert isinstance(summary["metrics"][name], float), name
    for name in ("recording.rrd", "recording.mcap", "tracking.png", "summary.json"):
        assert (squat_run / name).stat().st_size > 0, name


def test_rrd_verifies_and_holds_the_robot(squat_run):
    rerun = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    assert subprocess.run([rerun, "rrd", "verify", str(squat_run / "recording.rrd")],
                          capture_output=True).returncode == 0
    from rerun.chunk import RrdReader

    chunks = list(RrdReader(str(squat_run / "recording.rrd")).store().stream().collect().stream())
    entities = {c.entity_path for c in chunks}
    for body in ("shank", "thigh"):
        assert any(e.startswith(f"/world/{body}") for e in entities), (body, sorted(entities)[:10])
    lines = {c.entity_path: c.to_record_batch().column("SeriesLines:names").to_pylist()[0]
             for c in chunks if c.is_static and "SeriesLines:names" in c.to_record_batch().schema.names}
    assert "knee_torque" in lines["/plots/commands"]
    assert "knee_reference" in lines["/plots/controller"]


def test_mcap_has_joint_states_at_100_hz(squat_run):
    with open(squat_run / "recording.mcap", "rb") as f:
        reader = make_reader(f)
        counts = reader.get_summary().statistics.channel_message_counts
        topics = {c.id: c.topic for c in reader.get_summary().channels.values()}
    by_topic = {topics[i]: n for i, n in counts.items()}
    # 3.0 s at 100 Hz, sampled from the first step at t = 0.5 ms: 300 samples.
    assert by_topic["/joint_states"] == 300
    assert by_topic["/tf"] == 300
    assert by_topic["/scene"] == 1
    assert by_topic["/commands"] == 300


def test_same_seed_twice_gives_identical_metrics(tmp_path):
    runs = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        assert main(["run", "int2bot-squat", "--duration", "2.5", "--seed", "11", "--no-rerun", "--no-mcap",
                     "--quiet", "--out", str(out)]) == 0
        runs.append(json.loads((out / "summary.json").read_text())["metrics"])
    assert runs[0] == runs[1]


def test_safety_stop_exits_1_with_status_and_readable_recording(tmp_path, capsys):
    out = tmp_path / "fail"
    # A knee drive too weak to hold the thigh against gravity (0.69 N m at 90°): the thigh falls
    # onto its flexion stop and the rig's limit check stops the run (friction at the link, where it
    # is negligible: the default gear friction of eq. (4) would hold the knee at its extension stop).
    code = main(["run", "int2bot-squat", "--duration", "3", "--set", "knee_peak_torque=0.05", "--set", "friction_side=link",
                 "--set", "safety_margin_deg=0.5", "--quiet", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1
    assert summary["status"] == "safety_stop" and "knee" in summary["message"]
    assert summary["sim_time_s"] < 3.0
    assert "safety stop" in capsys.readouterr().err
    with open(out / "recording.mcap", "rb") as f:  # closed and readable up to the stop
        n = sum(1 for _ in make_reader(f).iter_messages(topics=["/joint_states"]))
    assert n == pytest.approx(summary["sim_time_s"] * 100, abs=2)


@pytest.mark.parametrize("command", ["list", "run", "describe", "compare", "optimize", "bench", "view", "render"])
def test_every_subcommand_help_documents_each_option_and_ends_with_examples(command, capsys):
    from leg_testbench.cli import build_parser

    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert "examples:" in text and f"leg-testbench {command}" in text.split("examples:")[1]
    assert "DESIGN.md" not in text
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices[command]
    for action in sub._actions:
        if action.dest != "help":
            assert action.help, f"{command}: {action.option_strings or action.dest} has no help"


def test_version(capsys):
    import leg_testbench

    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"leg-testbench {leg_testbench.__version__}"


def test_list_gives_whole_first_sentences():
    from leg_testbench.controllers import first_sentence

    assert first_sentence("Computed torque (seed 003, eq. 2-3): tau = M q''.\n    More text. And more.") == \
        "Computed torque (seed 003, eq. 2-3): tau = M q''."
    assert first_sentence("Fig. 4 arm\n force. Then") == "Fig. 4 arm force."
