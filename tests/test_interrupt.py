"""A run stopped by SIGTERM or SIGINT ends as a failure does: recordings closed and verifying,
summary.json with status "interrupted", exit 128 + the signal, no traceback. Bad run inputs are
bad input (exit 2, one line), and default output directories are never shared."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from leg_testbench.cli import main
from leg_testbench.experiment import claim_out_dir
from test_record import rrd_verify


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_ends_the_run_with_readable_recordings_and_a_summary(signum, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "leg_testbench", "run", "int2bot-squat", "--duration", "600",
                             "--out", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "recording.mcap").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.5)  # well inside the simulation loop
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and signal.Signals(signum).name in summary["message"]
    assert 0 < summary["sim_time_s"] < 600
    assert rrd_verify(out / "recording.rrd") == 0
    with open(out / "recording.mcap", "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages()]
    # the recording reaches to within a recorder batch of where the run stopped
    assert max(times) / 1e9 > summary["sim_time_s"] - 1.0


def test_a_signal_ends_an_unrecorded_compiled_run_at_once(tmp_path):
    """Without recording or a progress bar nothing made the compiled loop hand back to Python, which
    handles signals: a 3000 s squat ran to its end (~25 s) before a SIGINT took effect. Its chunks now
    last ~50 ms of wall time."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "leg_testbench", "run", "int2bot-squat", "--duration", "3000",
                             "--out", str(out), "--quiet", "--no-rerun", "--no-mcap"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not out.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(4.0)  # past the setup, inside the simulation loop
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    proc.communicate(timeout=30)
    assert proc.returncode == 130 and time.monotonic() - sent < 5.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["sim_time_s"] < 3000


def test_default_directories_are_claimed_exclusively(tmp_path):
    base = tmp_path / "runs" / "int2bot-squat-20261217-120000"
    first, second = claim_out_dir(base, unique=True), claim_out_dir(base, unique=True)
    assert first == base and second == base.with_name(base.name + "-2")
    assert first.is_dir() and second.is_dir()


def test_two_runs_without_out_started_together_get_two_directories(tmp_path):
    cmd = [sys.executable, "-m", "leg_testbench", "run", "int2bot-squat", "--duration", "0.3", "--quiet"]
    procs = [subprocess.Popen(cmd, cwd=tmp_path) for _ in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    dirs = sorted((tmp_path / "runs").iterdir())
    assert len(dirs) == 2
    for d in dirs:
        assert rrd_verify(d / "recording.rrd") == 0
        assert json.loads((d / "summary.json").read_text())["status"] == "ok"


@pytest.mark.parametrize("args, needle", [
    (["--duration", "inf"], "finite number of seconds"),
    (["--duration", "1e9"], "GiB for the control-rate trace"),
    (["--seed", "-1"], "non-negative integer"),
    (["--params", "{tmp}"], "is a directory"),
    (["--params", "{binary}"], "not a text (JSON) file"),
    (["--out", "{file}"], "exists and is not a directory"),
])
def test_bad_run_inputs_exit_2_with_one_line(args, needle, tmp_path, capsys):
    binary = tmp_path / "blob.bin"
    binary.write_bytes(bytes(range(256)))
    file = tmp_path / "a_file"
    file.write_text("x")
    args = [a.format(tmp=tmp_path, binary=binary, file=file) for a in args]
    out = ["--out", str(tmp_path / "out")] if "--out" not in args else []
    code = main(["run", "int2bot-squat", *args, *out, "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "out").exists()


def test_a_file_size_limit_stops_the_run_at_once_with_readable_recordings(tmp_path):
    """As a full disk would: one message, exit 1, status write_failed, both files readable."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20))  # ulimit -f 1024

    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "leg_testbench", "run", "int2bot-squat", "--duration", "60",
                           "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=300, preexec_fn=limit)
    assert proc.returncode == 1
    assert len(proc.stderr.strip().splitlines()) == 1 and "file-size limit" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "write_failed" and summary["sim_time_s"] < 60
    for path in (out / "recording.rrd", out / "recording.mcap"):
        assert path.stat().st_size < 1 << 20
    assert rrd_verify(out / "recording.rrd") == 0
    with open(out / "recording.mcap", "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) > 100


KILLER = '''
import os
import signal


def killer(ctx):
    """The shipped controller, but the process SIGKILLs itself at t = 3 s, as the OOM killer would."""
    inner = ctx.default()

    class Killer:
        period = inner.period

        def reset(self, io):
            inner.reset(io)

        def step(self, t, y):
            if t >= 3.0:
                os.kill(os.getpid(), signal.SIGKILL)
            return inner.step(t, y)

        def signals(self):
            return inner.signals()

    return Killer()
'''


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # expected: the process never closed it
def test_after_sigkill_both_recordings_read_back_to_within_a_second(tmp_path):
    """The recorder flushes both files every second of simulated time: killed at t = 3 s, the
    standard readers (mcap's stream reader, Rerun's RrdReader) return data up to t >= 2 s."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    from rerun.chunk import RrdReader

    (tmp_path / "killer.py").write_text(KILLER)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "leg_testbench", "run", "int2bot-squat", "--duration", "20",
                           "--out", str(out), "--quiet", "--controller", f"{tmp_path / 'killer.py'}:killer"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()
    # (the .rrd has no footer, so `rerun rrd verify` refuses it; RrdReader reads it)
    mcap_times = []
    with open(out / "recording.mcap", "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Message):
                    mcap_times.append(record.log_time / 1e9)
        except Exception:  # noqa: BLE001 - the file ends where the process was killed
            pass
    assert 2.0 <= max(mcap_times) < 3.0
    rrd_times = [t for chunk in RrdReader(str(out / "recording.rrd")).stream().collect().stream()
                 if not chunk.is_static and "sim_time" in chunk.timeline_names
                 for t in chunk.to_record_batch().column("sim_time").to_pylist()]
    assert 2.0 <= max(rrd_times).total_seconds() < 3.0  # sim_time is a duration timeline
